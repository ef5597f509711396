"""The FMI 3 co-simulation glue of an exported item: C around the CasADi-generated step and outputs.

The generated functions (:mod:`.export`) are

* ``@P@_step(xa [nx + 1], u [24 (1 + D)], h) -> xa``: one communication step of the item's own
  fixed-step integrator, its input the Taylor polynomial ``u`` (values and ``D`` derivatives) in the
  time since the step's start;
* ``@P@_out(xa, K) -> y``: the outputs (wrench, energy), and ``@P@_jac(xa, K) -> dy/dK``.

Every FMI 3 function this file does not implement is generated from ``fmi3FunctionTypes.h`` as a
stub that reports an error (:func:`stubs`), so the library exports the whole API.
"""

from __future__ import annotations

import re

GLUE = r"""
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

#define NX @NX@          /* item state, then its dissipated work */
#define NK 24
#define NU @NU@          /* inputs: values and their derivatives */
#define NY @NY@          /* computed outputs: wrench (6), energy */
#define VR_U0 1
#define VR_Y0 (VR_U0 + NU)
#define VR_WD (VR_Y0 + NY)   /* dissipated work */
#define VR_X0 (VR_WD + 1)    /* the item's state, read-only outputs */
#define NVR (VR_X0 + NX - 1)

typedef struct {
    double time;
    double xa[NX];
    double u[NU];
} Data;

typedef struct {
    Data d;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Model;

static const double XA0[NX] = {@X0@};

static void reset(Model* m) {
    memset(&m->d, 0, sizeof(Data));
    memcpy(m->d.xa, XA0, sizeof(XA0));
    @U0@
}

static void fail(Model* m, const char* what) {
    if (m && m->log) m->log(m->env, fmi3Error, "logStatusError", what);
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

static int outputs(Model* m, double* y) {
    const double* a[2] = {m->d.xa, m->d.u};
    return call(@P@_out, @P@_out_work, a, 2, y);
}

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Model* m;
    (void)instanceName; (void)resourcePath; (void)visible; (void)loggingOn; (void)eventModeUsed;
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, "@TOKEN@")) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "wrong instantiationToken");
        return NULL;
    }
    m = (Model*) calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->env = instanceEnvironment;
    m->log = logMessage;
    reset(m);
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
    fmi3Float64 tolerance, fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!instance) return fmi3Error;
    ((Model*)instance)->d.time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { return instance ? fmi3OK : fmi3Error; }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return instance ? fmi3OK : fmi3Error; }
fmi3Status fmi3Terminate(fmi3Instance instance) { return instance ? fmi3OK : fmi3Error; }

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    reset((Model*)instance);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Model* m = (Model*)instance;
    double y[NY];
    int have_y = 0;
    size_t i;
    if (!m || nvr != nValues) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        fmi3ValueReference r = vr[i];
        if (r == 0) values[i] = m->d.time;
        else if (r >= VR_U0 && r < VR_Y0) values[i] = m->d.u[r - VR_U0];
        else if (r >= VR_Y0 && r < VR_WD) {
            if (!have_y) {
                if (outputs(m, y)) { fail(m, "output evaluation failed"); return fmi3Error; }
                have_y = 1;
            }
            values[i] = y[r - VR_Y0];
        }
        else if (r == VR_WD) values[i] = m->d.xa[NX - 1];
        else if (r >= VR_X0 && r <= NVR) values[i] = m->d.xa[r - VR_X0];
        else { fail(m, "unknown value reference"); return fmi3Error; }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Model* m = (Model*)instance;
    size_t i;
    if (!m || nvr != nValues) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] >= VR_U0 && vr[i] < VR_Y0) m->d.u[vr[i] - VR_U0] = values[i];
        else { fail(m, "only inputs can be set"); return fmi3Error; }
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
    fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
    fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
    fmi3Float64* lastSuccessfulTime) {
    Model* m = (Model*)instance;
    double xn[NX], h = communicationStepSize;
    const double* a[3];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    a[0] = m->d.xa; a[1] = m->d.u; a[2] = &h;
    if (!(h > 0) || call(@P@_step, @P@_step_work, a, 3, xn)) {
        fail(m, "step failed");
        if (lastSuccessfulTime) *lastSuccessfulTime = m->d.time;
        return fmi3Error;
    }
    memcpy(m->d.xa, xn, sizeof(xn));
    m->d.time = currentCommunicationPoint + h;
    if (lastSuccessfulTime) *lastSuccessfulTime = m->d.time;
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    Model* m = (Model*)instance;
    Data* s;
    if (!m || !FMUState) return fmi3Error;
    s = (Data*)(*FMUState ? *FMUState : malloc(sizeof(Data)));
    if (!s) return fmi3Error;
    memcpy(s, &m->d, sizeof(Data));
    *FMUState = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Model* m = (Model*)instance;
    if (!m || !FMUState) return fmi3Error;
    memcpy(&m->d, FMUState, sizeof(Data));
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState) {
    (void)instance;
    if (!FMUState) return fmi3Error;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size) {
    (void)instance; (void)FMUState;
    *size = sizeof(Data);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    (void)instance;
    if (size != sizeof(Data)) return fmi3Error;
    memcpy(serializedState, FMUState, sizeof(Data));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState* FMUState) {
    Data* s;
    (void)instance;
    if (size != sizeof(Data)) return fmi3Error;
    s = (Data*) malloc(sizeof(Data));
    if (!s) return fmi3Error;
    memcpy(s, serializedState, sizeof(Data));
    *FMUState = s;
    return fmi3OK;
}

/* Only the outputs depend on the inputs within an instant, and only on the 24 values (not their
   derivatives): dy/dK from the generated Jacobian, zero elsewhere. */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    Model* m = (Model*)instance;
    double J[NY * NK];
    const double* a[2];
    size_t i, j;
    if (!m || nKnowns != nSeed || nUnknowns != nSensitivity) return fmi3Error;
    a[0] = m->d.xa; a[1] = m->d.u;
    if (call(@P@_jac, @P@_jac_work, a, 2, J)) { fail(m, "Jacobian evaluation failed"); return fmi3Error; }
    for (i = 0; i < nUnknowns; ++i) {
        double s = 0.0;
        fmi3ValueReference r = unknowns[i];
        for (j = 0; j < nKnowns; ++j) {
            fmi3ValueReference k = knowns[j];
            if (r >= VR_Y0 && r < VR_WD && k >= VR_U0 && k < VR_U0 + NK)
                s += J[(r - VR_Y0) + NY * (k - VR_U0)] * seed[j];  /* column-major */
        }
        sensitivity[i] = s;
    }
    return fmi3OK;
}
"""

_TYPEDEF = re.compile(r"typedef\s+([\w\s\*]+?)\s*(fmi3\w+)TYPE\s*\(([^;]*?)\);", re.S)
_PARAM_NAME = re.compile(r"(\w+)\s*(\[\s*\])?\s*$")


def stubs(header_text: str, implemented: set[str]) -> str:
    """Every ``fmi3*`` function of ``fmi3FunctionTypes.h`` not in ``implemented``, returning ``fmi3Error``."""
    out = []
    for ret, name, params in _TYPEDEF.findall(header_text):
        if name in implemented:
            continue
        params = " ".join(params.split())
        names = [] if params in ("", "void") else [_PARAM_NAME.search(p.strip()).group(1)
                                                   for p in params.split(",")]
        unused = " ".join(f"(void){n};" for n in names)
        ret = " ".join(ret.split())
        value = "NULL" if "*" in ret or ret == "fmi3Instance" else "fmi3Error" if ret == "fmi3Status" else ""
        body = f"{unused} return {value};" if value else f"{unused}"
        out.append(f"{ret} {name}({params or 'void'}) {{ {body} }}")
    return "\n".join(out) + "\n"


def implemented(glue: str) -> set[str]:
    """The ``fmi3*`` functions that ``glue`` defines."""
    return set(re.findall(r"^(?:[\w\*]+\s+)+\**(fmi3\w+)\s*\(", glue, re.M))
