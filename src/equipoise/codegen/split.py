"""A long generated source as two translation units, compiled at once on two cores.

gcc compiles one translation unit on one core, and its time on the long
straight-line functions CasADi generates grows faster than their length.  A
step that calls its ODE per stage (an ``MXFunction`` over ``SXFunction``s)
holds its work in a few large functions; the largest one moves to a unit of
its own:

* the second unit is CasADi's own code for that function alone (its file
  name, hence the prefix of its internal symbols, is the function's name, so
  nothing clashes with the first unit);
* in the first unit, the function's body becomes a call to the exported
  symbol of the second.

Both units hold the same generated code as the single source: the numbers are
the same bit for bit.  :mod:`equipoise.codegen.cache` compiles the units in
parallel and links them into one library.
"""

from __future__ import annotations

import re

import casadi as ca

from equipoise.codegen.cache import generate_source

# Below this many operations in the called functions, one gcc takes under about a second: no split
SPLIT_MIN_INSTRUCTIONS = 4000

_SIGNATURE = "(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)"
_HEADER = re.compile(r"^static int (casadi_f\d+)" + re.escape(_SIGNATURE) + r" \{\n", re.M)


def split_source(f: ca.Function, source: str | None = None) -> str | tuple[str, str]:
    """``source`` (by default :func:`generate_source` of ``f``), or ``(first unit, second unit)`` when ``f``
    calls SX functions of at least :data:`SPLIT_MIN_INSTRUCTIONS` operations in all.

    The second unit is the largest called function; code appended to ``source``
    by the caller (a loop over ``f``) stays in the first.
    """
    source = generate_source(f) if source is None else source
    if not f.is_a("MXFunction"):
        return source
    called = [g for g in f.find_functions() if g.is_a("SXFunction")]
    if len(called) < 2 or sum(g.n_instructions() for g in called) < SPLIT_MIN_INSTRUCTIONS:
        return source
    g = max(called, key=lambda c: c.n_instructions())
    comment = source.find(f"/* {g.name()}:")
    header = _HEADER.search(source, comment) if comment >= 0 else None
    end = source.find("\n}\n", header.end()) if header else -1
    if header is None or end < 0 or source.find("/* ", comment + 3, header.start()) >= 0:
        return source  # not the layout this was written for (another CasADi): one unit, as always
    forward = (f"int {g.name()}{_SIGNATURE};\n"
               f"static int {header.group(1)}{_SIGNATURE} {{\n  return {g.name()}(arg, res, iw, w, mem);")
    return source[:header.start()] + forward + source[end:], generate_source(g)
