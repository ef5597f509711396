"""The FMI 2 functions of an exported item (C, after :data:`~.glue.CORE`): co-simulation, state, directional
derivatives, input derivatives through ``fmi2SetRealInputDerivatives``."""

FMI2 = r"""
#include "fmi2Functions.h"

typedef struct {
    Data d;
    int initialized;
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
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Model*)c)->initialized = 1;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2Reset(fmi2Component c) {
    if (!c) return fmi2Error;
    reset(&((Model*)c)->d);
    ((Model*)c)->initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Model* m = (Model*)c;
    double y[NY];
    int have_y = 0;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        int rc = get_value(&m->d, vr[i], &value[i], y, &have_y);
        if (rc) { fail(m, rc == 1 ? "unknown value reference" : "output evaluation failed"); return fmi2Error; }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Model* m = (Model*)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        int rc = (vr[i] >= VR_U0 + NK && vr[i] < VR_Y0) ? 1 : set_value(&m->d, vr[i], value[i], m->initialized);
        if (rc) {
            fail(m, rc == 1 ? "only inputs and the initial state can be set" : "the initial state is fixed once initialized");
            return fmi2Error;
        }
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
