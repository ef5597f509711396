"""The FMI 3 functions of an exported item (C, after :data:`~.glue.CORE`): co-simulation, state, directional derivatives."""

FMI3 = r"""#include "fmi3Functions.h"

typedef struct {
    Data d;
    int initialized;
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

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    ((Model*)instance)->initialized = 1;
    return fmi3OK;
}
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return instance ? fmi3OK : fmi3Error; }
fmi3Status fmi3Terminate(fmi3Instance instance) { return instance ? fmi3OK : fmi3Error; }

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    reset(&((Model*)instance)->d);
    ((Model*)instance)->initialized = 0;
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
        int rc = get_value(&m->d, vr[i], &values[i], y, &have_y);
        if (rc) { fail(m, rc == 1 ? "unknown value reference" : "output evaluation failed"); return fmi3Error; }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Model* m = (Model*)instance;
    size_t i;
    if (!m || nvr != nValues) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        int rc = set_value(&m->d, vr[i], values[i], m->initialized);
        if (rc) {
            fail(m, rc == 1 ? "only inputs and the initial state can be set" : "the initial state is fixed once initialized");
            return fmi3Error;
        }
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
