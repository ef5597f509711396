"""The FMI 3 and FMI 2 co-simulation glue of an exported item: C around the CasADi-generated step and outputs.

The generated functions (:mod:`.export`) are

* ``@P@_step(xa [nx + 1], u [24 (1 + D)], h) -> xa``: one communication step of the item's own
  fixed-step integrator, its input the Taylor polynomial ``u`` (values and ``D`` derivatives) in the
  time since the step's start;
* ``@P@_out(xa, K) -> y``: the outputs (wrench, energy), and ``@P@_jac(xa, K) -> dy/dK``.

Every FMI function this file does not implement (model exchange, clocks, other variable types) is
generated from ``fmi3FunctionTypes.h`` / ``fmi2FunctionTypes.h`` as a stub that reports an error
(:func:`stubs`), so the library exports the whole API.  FMI 2 takes the input derivatives through
``fmi2SetRealInputDerivatives`` (``canInterpolateInputs``), FMI 3 as ``der<k>_*`` input variables.
"""

from __future__ import annotations

import re

CORE = r"""
#include <stdlib.h>
#include <string.h>

#define NX @NX@          /* item state, then its dissipated work */
#define NK 24
#define NU @NU@          /* inputs: values and their derivatives */
#define NY @NY@          /* computed outputs: wrench (6), energy */
#define VR_U0 1
#define VR_Y0 (VR_U0 + NU)
#define VR_WD (VR_Y0 + NY)   /* dissipated work */
#define NS (NX - 1)          /* the item's state [q; v] */
#define VR_X0 (VR_WD + 1)    /* the item's state, read-only outputs */
#define VR_P0 (VR_X0 + NS)   /* its initial state, parameters fixed at initialization */
#define NP (NS > 0 ? NS : 1)

typedef struct {
    double time;
    double xa[NX];
    double u[NU];
    double x0[NP];
} Data;

static const double XA0[NX] = {@X0@};

static void reset(Data* d) {
    memset(d, 0, sizeof(Data));
    memcpy(d->xa, XA0, sizeof(XA0));
    memcpy(d->x0, XA0, sizeof(double) * NS);
    d->u[3] = 1.0; d->u[7] = 1.0; d->u[11] = 1.0;  /* R_WS = I until set */
}

static int call(int (*f)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int),
                int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                const double** arg_in, int n_in, double* out) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
    const casadi_real* arg[64]; casadi_real* res[8];
    casadi_int* iw; casadi_real* w; int rc;
    if (work(&sz_arg, &sz_res, &sz_iw, &sz_w) || sz_arg > 64 || sz_res > 8) return 1;
    for (i = 0; i < n_in; ++i) arg[i] = arg_in[i];
    res[0] = out;
    iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
    w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
    rc = (iw && w) ? f(arg, res, iw, w, 0) : 1;
    free(iw); free(w);
    return rc;
}

static int outputs(Data* d, double* y) {
    const double* a[2] = {d->xa, d->u};
    return call(@P@_out, @P@_out_work, a, 2, y);
}

/* One value by reference; y caches the computed outputs of this call (have_y). 0 on success. */
static int get_value(Data* d, unsigned int r, double* value, double* y, int* have_y) {
    if (r == 0) *value = d->time;
    else if (r >= VR_U0 && r < VR_Y0) *value = d->u[r - VR_U0];
    else if (r >= VR_Y0 && r < VR_WD) {
        if (!*have_y) {
            if (outputs(d, y)) return 2;
            *have_y = 1;
        }
        *value = y[r - VR_Y0];
    }
    else if (r == VR_WD) *value = d->xa[NX - 1];
    else if (r >= VR_X0 && r < VR_X0 + NS) *value = d->xa[r - VR_X0];
    else if (r >= VR_P0 && r < VR_P0 + NS) *value = d->x0[r - VR_P0];
    else return 1;
    return 0;
}

/* Inputs at any time; the initial-state parameters only before initialization ends. 0 on success. */
static int set_value(Data* d, unsigned int r, double value, int initialized) {
    if (r >= VR_U0 && r < VR_Y0) d->u[r - VR_U0] = value;
    else if (r >= VR_P0 && r < VR_P0 + NS) {
        if (initialized) return 2;
        d->x0[r - VR_P0] = value;
        d->xa[r - VR_P0] = value;
    }
    else return 1;
    return 0;
}

"""

_TYPEDEF = re.compile(r"typedef\s+([\w\s\*]+?)\s*(fmi[23]\w+)TYPE\s*\(([^;]*?)\);", re.S)
_PARAM_NAME = re.compile(r"(\w+)\s*(\[\s*\])?\s*$")


def stubs(header_text: str, implemented: set[str], *, version: int = 3) -> str:
    """Every ``fmi<version>*`` function of its ``FunctionTypes.h`` not in ``implemented``, returning an error."""
    out = []
    for ret, name, params in _TYPEDEF.findall(header_text):
        if name in implemented:
            continue
        params = " ".join(params.split())
        names = [] if params in ("", "void") else [_PARAM_NAME.search(p.strip()).group(1)
                                                   for p in params.split(",")]
        unused = " ".join(f"(void){n};" for n in names)
        ret = " ".join(ret.split())
        value = ("NULL" if "*" in ret or ret in ("fmi3Instance", "fmi2Component")
                 else f"fmi{version}Error" if ret == f"fmi{version}Status" else "")
        body = f"{unused} return {value};" if value else f"{unused}"
        out.append(f"{ret} {name}({params or 'void'}) {{ {body} }}")
    return "\n".join(out) + "\n"


def implemented(glue: str) -> set[str]:
    """The ``fmi3*`` functions that ``glue`` defines."""
    return set(re.findall(r"^(?:[\w\*]+\s+)+\**(fmi[23]\w+)\s*\(", glue, re.M))
