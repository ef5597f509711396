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
#define VR_X0 (VR_WD + 1)    /* the item's state, read-only outputs */
#define NVR (VR_X0 + NX - 1)

typedef struct {
    double time;
    double xa[NX];
    double u[NU];
} Data;

static const double XA0[NX] = {@X0@};

static void reset(Data* d) {
    memset(d, 0, sizeof(Data));
    memcpy(d->xa, XA0, sizeof(XA0));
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

"""

FMI3 = r"""#include "fmi3Functions.h"

typedef struct {
    Data d;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Model;

static void fail(Model* m, const char* what) {
    if (m && m->log) m->log(m->env, fmi3Error, "logStatusError", what);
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
    reset(&m->d);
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
    reset(&((Model*)instance)->d);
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
                if (outputs(&m->d, y)) { fail(m, "output evaluation failed"); return fmi3Error; }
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

FMI2 = r"""
#include "fmi2Functions.h"

typedef struct {
    Data d;
    fmi2CallbackFunctions cb;
    fmi2String name;
} Model;

static void fail(Model* m, const char* what) {
    if (m && m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError", what);
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)c; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Model* m;
    (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions) return NULL;
    if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, "@TOKEN@")) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "wrong GUID or not co-simulation");
        return NULL;
    }
    m = (Model*) calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = *functions;
    m->name = "@P@";
    reset(&m->d);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!c) return fmi2Error;
    ((Model*)c)->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2Reset(fmi2Component c) {
    if (!c) return fmi2Error;
    reset(&((Model*)c)->d);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Model* m = (Model*)c;
    double y[NY];
    int have_y = 0;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        if (r == 0) value[i] = m->d.time;
        else if (r >= VR_U0 && r < VR_U0 + NK) value[i] = m->d.u[r - VR_U0];
        else if (r >= VR_Y0 && r < VR_WD) {
            if (!have_y) {
                if (outputs(&m->d, y)) { fail(m, "output evaluation failed"); return fmi2Error; }
                have_y = 1;
            }
            value[i] = y[r - VR_Y0];
        }
        else if (r == VR_WD) value[i] = m->d.xa[NX - 1];
        else if (r >= VR_X0 && r <= NVR) value[i] = m->d.xa[r - VR_X0];
        else { fail(m, "unknown value reference"); return fmi2Error; }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Model* m = (Model*)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] >= VR_U0 && vr[i] < VR_U0 + NK) m->d.u[vr[i] - VR_U0] = value[i];
        else { fail(m, "only inputs can be set"); return fmi2Error; }
    }
    return fmi2OK;
}

/* The input's time derivatives over the coming step: the Taylor coefficients the step integrates with. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Model* m = (Model*)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] < VR_U0 || vr[i] >= VR_U0 + NK || order[i] < 1 || order[i] > NU / NK - 1) {
            fail(m, "input derivatives: an input of order 1 to 3");
            return fmi2Error;
        }
        m->d.u[order[i] * NK + (vr[i] - VR_U0)] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Model* m = (Model*)c;
    double xn[NX], h = communicationStepSize;
    const double* a[3];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi2Error;
    a[0] = m->d.xa; a[1] = m->d.u; a[2] = &h;
    if (!(h > 0) || call(@P@_step, @P@_step_work, a, 3, xn)) { fail(m, "step failed"); return fmi2Error; }
    memcpy(m->d.xa, xn, sizeof(xn));
    m->d.time = currentCommunicationPoint + h;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    Model* m = (Model*)c;
    Data* s;
    if (!m || !FMUstate) return fmi2Error;
    s = (Data*)(*FMUstate ? *FMUstate : malloc(sizeof(Data)));
    if (!s) return fmi2Error;
    memcpy(s, &m->d, sizeof(Data));
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Model* m = (Model*)c;
    if (!m || !FMUstate) return fmi2Error;
    memcpy(&m->d, FMUstate, sizeof(Data));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    (void)c;
    if (!FMUstate) return fmi2Error;
    free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
    (void)c; (void)FMUstate;
    *size = sizeof(Data);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)c;
    if (size != sizeof(Data)) return fmi2Error;
    memcpy(serializedState, FMUstate, sizeof(Data));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate) {
    Data* s;
    (void)c;
    if (size != sizeof(Data)) return fmi2Error;
    s = (Data*) malloc(sizeof(Data));
    if (!s) return fmi2Error;
    memcpy(s, serializedState, sizeof(Data));
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    Model* m = (Model*)c;
    double J[NY * NK];
    const double* a[2];
    size_t i, j;
    if (!m) return fmi2Error;
    a[0] = m->d.xa; a[1] = m->d.u;
    if (call(@P@_jac, @P@_jac_work, a, 2, J)) { fail(m, "Jacobian evaluation failed"); return fmi2Error; }
    for (i = 0; i < nUnknown; ++i) {
        double s = 0.0;
        fmi2ValueReference r = vUnknown_ref[i];
        for (j = 0; j < nKnown; ++j) {
            fmi2ValueReference k = vKnown_ref[j];
            if (r >= VR_Y0 && r < VR_WD && k >= VR_U0 && k < VR_U0 + NK)
                s += J[(r - VR_Y0) + NY * (k - VR_U0)] * dvKnown[j];
        }
        dvUnknown[i] = s;
    }
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    (void)c; (void)s;
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    if (!c) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((Model*)c)->d.time;
    return fmi2OK;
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
