"""Scheme labels: ``zoh-gauss-seidel``, ``extrapolate1``, ``iterate2-aitken``, ``implicit2-c1``, ... to schemes.

:func:`parse_scheme` reads a label (``parse_scheme(s.label).label == s.label``);
:func:`resolve_scheme` takes a label or a :class:`~.schemes.CouplingScheme`, as
every ``scheme=`` argument does.
"""

from __future__ import annotations

import re

from equipoise.coupling.schemes import ORDERINGS, SCHEMES, CouplingScheme, make_scheme
from equipoise.errors import InputError

_LABEL = re.compile(r"^(zoh|extrapolate|iterate|implicit)(\d)?(?:-(.+))?$")


def parse_scheme(label: str, *, degree: int | None = None, ordering: str | None = None) -> CouplingScheme:
    """A scheme from a label such as ``zoh``, ``zoh-gauss-seidel``, ``extrapolate1``, ``iterate2-aitken``,
    ``iterate2-w0.5`` or ``implicit2-c1`` (``parse_scheme(s.label).label == s.label``).

    ``degree`` and ``ordering`` are the defaults where the label leaves them out.
    """
    m = _LABEL.match(label.strip().lower())
    if not m:
        raise InputError(f"unknown scheme '{label}'; use zoh, extrapolate, iterate or implicit, optionally with a "
                         "degree and a suffix (zoh-gauss-seidel, extrapolate1, iterate2-aitken, implicit2-c1)")
    name, deg, suffix = m.group(1), m.group(2), m.group(3)
    opts: dict = {}
    if name != "zoh" and (deg is not None or degree is not None):
        opts["degree"] = int(deg) if deg is not None else int(degree)
    elif name == "zoh" and deg is not None:
        raise InputError(f"'{label}': zoh has no degree")
    if name in ("zoh", "extrapolate"):
        o = {"gs": "gauss-seidel"}.get(suffix, suffix) if suffix else ordering
        if o is not None:
            if o not in ORDERINGS:
                raise InputError(f"'{label}': ordering must be one of {', '.join(ORDERINGS)}")
            opts["ordering"] = o
    elif suffix and name == "iterate":
        if suffix == "aitken":
            opts["relaxation"] = "aitken"
        elif suffix.startswith("w"):
            try:
                opts["relaxation"] = float(suffix[1:])
            except ValueError:
                raise InputError(f"'{label}': iterate's suffix is 'aitken' or 'w<relaxation>'") from None
        else:
            raise InputError(f"'{label}': iterate's suffix is 'aitken' or 'w<relaxation>'")
    elif suffix and name == "implicit":
        if not (suffix.startswith("c") and suffix[1:].isdigit()):
            raise InputError(f"'{label}': implicit's suffix is 'c<corrections>'")
        opts["corrections"] = int(suffix[1:])
    return make_scheme(name, **opts)


def resolve_scheme(scheme) -> CouplingScheme:
    """A scheme given as an object, or by label (``"implicit"``, ``"zoh-gauss-seidel"``, ``"implicit2-c1"``, ...)."""
    if isinstance(scheme, CouplingScheme):
        return scheme
    if isinstance(scheme, str):
        return parse_scheme(scheme)
    raise InputError(f"scheme must be a scheme name ({', '.join(SCHEMES)}) or a CouplingScheme, got {scheme!r}")
