"""Generated C: the hash-verified compile cache and the generated loops.

* :mod:`.compiler`: the C compiler, its flags, compiling one or several translation units;
* :mod:`.cache`: ``compiled(f)``, ``load_library``; a private, verified cache of shared libraries;
* :mod:`.split`: a long step as two translation units, compiled at once;
* :mod:`.fastrun`: ``make_run(step)``, a whole fixed-step run as one generated C loop;
* :mod:`.fastmap`: ``make_map(f)``, a Function over many input columns as one generated C loop;
* :mod:`.fast`: ``FastFunction(f)`` and ``Dynamics(model)``, one evaluation from Python at the cost of
  the generated code (preallocated buffers, one ctypes call), for users' own loops.

Without a C compiler every caller falls back to CasADi's virtual machine, with the same numbers.
"""

from equipoise.codegen.cache import CacheSecurityError, CompilationError, compiled, find_compiler, load_library
from equipoise.codegen.fastmap import make_map
from equipoise.codegen.fastrun import make_run

__all__ = ["CacheSecurityError", "CompilationError", "compiled", "find_compiler", "load_library", "make_map",
           "make_run"]
