/* A small FMI 2.0 and 3.0 importer for the memory check (tests/memcheck.rs
 * runs it under valgrind): loads the FMU binary with dlopen and repeats
 * instantiate / set-up / step with inputs / get and set FMU state /
 * serialize, deserialize / illegal calls / free, with a variadic logger
 * that formats the message with vsnprintf as printf-style importers do;
 * then the same through the fmi3 functions (Co-Simulation, with
 * Configuration Mode, and Model Exchange, with directional and adjoint
 * derivatives), and a refused Scheduled-Execution instantiation.
 *
 * Usage: driver LIBRARY GUID ITERATIONS [leak|uninit]
 * Exit status 0 when every call answered as expected. The controls (valgrind
 * must see them): with `leak` the driver itself leaks one block; with
 * `uninit` it branches on a heap word it never wrote. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

static int messages;
/* Where the control leak goes (volatile: the compiler keeps the malloc). */
static void *volatile sink;

static void logger(void *env, const char *name, fmi2Status status, const char *category,
                   const char *message, ...) {
    char text[1024];
    va_list args;
    (void)env;
    (void)status;
    if (!name || !category || !message) {
        fprintf(stderr, "NULL argument to the logger\n");
        exit(3);
    }
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    messages++;
}

#define LOAD(name)                                                     \
    name##_t name = (name##_t)dlsym(lib, #name);                       \
    if (!name) {                                                       \
        fprintf(stderr, "missing %s\n", #name);                        \
        return 2;                                                      \
    }
#define EXPECT(call, want)                                             \
    do {                                                               \
        fmi2Status s_ = (call);                                        \
        if (s_ != (want)) {                                            \
            fprintf(stderr, "%s: %d, expected %d\n", #call, s_, want); \
            return 1;                                                  \
        }                                                              \
    } while (0)

#define EXPECT3(call, want)                                            \
    do {                                                               \
        fmi3Status s_ = (call);                                        \
        if (s_ != (want)) {                                            \
            fprintf(stderr, "%s: %d, expected %d\n", #call, s_, want); \
            return 1;                                                  \
        }                                                              \
    } while (0)
/* The value reference of `model` (the build passes -DMODEL_VR=...). */
#ifndef MODEL_VR
#error "build with -DMODEL_VR=<value reference of model>"
#endif

typedef fmi2Component (*fmi2Instantiate_t)(const char *, int, const char *, const char *,
                                           const fmi2CallbackFunctions *, int, int);
typedef void (*fmi2FreeInstance_t)(fmi2Component);
typedef fmi2Status (*fmi2SetupExperiment_t)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*fmi2EnterInitializationMode_t)(fmi2Component);
typedef fmi2Status (*fmi2ExitInitializationMode_t)(fmi2Component);
typedef fmi2Status (*fmi2DoStep_t)(fmi2Component, double, double, int);
typedef fmi2Status (*fmi2SetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
typedef fmi2Status (*fmi2GetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*fmi2GetFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*fmi2SetFMUstate_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*fmi2FreeFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*fmi2SerializedFMUstateSize_t)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*fmi2SerializeFMUstate_t)(fmi2Component, fmi2FMUstate, char *, size_t);
typedef fmi2Status (*fmi2DeSerializeFMUstate_t)(fmi2Component, const char *, size_t, fmi2FMUstate *);
typedef fmi2Status (*fmi2Reset_t)(fmi2Component);
typedef fmi2Status (*fmi2Terminate_t)(fmi2Component);
typedef fmi2Status (*fmi2SetDebugLogging_t)(fmi2Component, int, size_t, const char *const *);

typedef void *fmi3Instance;
typedef void *fmi3FMUState;
typedef unsigned int fmi3ValueReference;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3Log)(void *, fmi3Status, const char *, const char *);

static void logger3(void *env, fmi3Status status, const char *category, const char *message) {
    (void)env;
    (void)status;
    if (!category || !message) {
        fprintf(stderr, "NULL argument to the fmi3 logger\n");
        exit(3);
    }
    if (strlen(message) > 0) messages++;
}

typedef fmi3Instance (*fmi3InstantiateCoSimulation_t)(const char *, const char *, const char *, bool,
                                                      bool, bool, bool, const fmi3ValueReference *,
                                                      size_t, void *, fmi3Log, void *);
typedef fmi3Instance (*fmi3InstantiateModelExchange_t)(const char *, const char *, const char *,
                                                       bool, bool, void *, fmi3Log);
typedef fmi3Instance (*fmi3InstantiateScheduledExecution_t)(const char *, const char *, const char *,
                                                            bool, bool, void *, fmi3Log, void *,
                                                            void *, void *);
typedef void (*fmi3FreeInstance_t)(fmi3Instance);
typedef fmi3Status (*fmi3EnterInitializationMode_t)(fmi3Instance, bool, double, double, bool, double);
typedef fmi3Status (*fmi3ExitInitializationMode_t)(fmi3Instance);
typedef fmi3Status (*fmi3EnterConfigurationMode_t)(fmi3Instance);
typedef fmi3Status (*fmi3ExitConfigurationMode_t)(fmi3Instance);
typedef fmi3Status (*fmi3EnterContinuousTimeMode_t)(fmi3Instance);
typedef fmi3Status (*fmi3DoStep_t)(fmi3Instance, double, double, bool, bool *, bool *, bool *, double *);
typedef fmi3Status (*fmi3SetFloat64_t)(fmi3Instance, const fmi3ValueReference *, size_t, const double *, size_t);
typedef fmi3Status (*fmi3GetFloat64_t)(fmi3Instance, const fmi3ValueReference *, size_t, double *, size_t);
typedef fmi3Status (*fmi3GetString_t)(fmi3Instance, const fmi3ValueReference *, size_t, const char **, size_t);
typedef fmi3Status (*fmi3GetFMUState_t)(fmi3Instance, fmi3FMUState *);
typedef fmi3Status (*fmi3SetFMUState_t)(fmi3Instance, fmi3FMUState);
typedef fmi3Status (*fmi3FreeFMUState_t)(fmi3Instance, fmi3FMUState *);
typedef fmi3Status (*fmi3SerializedFMUStateSize_t)(fmi3Instance, fmi3FMUState, size_t *);
typedef fmi3Status (*fmi3SerializeFMUState_t)(fmi3Instance, fmi3FMUState, unsigned char *, size_t);
typedef fmi3Status (*fmi3DeserializeFMUState_t)(fmi3Instance, const unsigned char *, size_t, fmi3FMUState *);
typedef fmi3Status (*fmi3Reset_t)(fmi3Instance);
typedef fmi3Status (*fmi3SetContinuousStates_t)(fmi3Instance, const double *, size_t);
typedef fmi3Status (*fmi3GetContinuousStateDerivatives_t)(fmi3Instance, double *, size_t);
typedef fmi3Status (*fmi3GetDirectionalDerivative_t)(fmi3Instance, const fmi3ValueReference *, size_t,
                                                     const fmi3ValueReference *, size_t, const double *,
                                                     size_t, double *, size_t);
typedef fmi3GetDirectionalDerivative_t fmi3GetAdjointDerivative_t;

int main(int argc, char **argv) {
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: driver LIBRARY GUID ITERATIONS [leak|uninit]\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationMode) LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep)
    LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate)
    LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate)
    LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2Reset) LOAD(fmi2Terminate) LOAD(fmi2SetDebugLogging)
    LOAD(fmi3InstantiateCoSimulation) LOAD(fmi3InstantiateModelExchange)
    LOAD(fmi3InstantiateScheduledExecution) LOAD(fmi3FreeInstance) LOAD(fmi3EnterInitializationMode)
    LOAD(fmi3ExitInitializationMode) LOAD(fmi3EnterConfigurationMode) LOAD(fmi3ExitConfigurationMode)
    LOAD(fmi3EnterContinuousTimeMode) LOAD(fmi3DoStep) LOAD(fmi3SetFloat64) LOAD(fmi3GetFloat64)
    LOAD(fmi3GetString) LOAD(fmi3GetFMUState) LOAD(fmi3SetFMUState) LOAD(fmi3FreeFMUState)
    LOAD(fmi3SerializedFMUStateSize) LOAD(fmi3SerializeFMUState) LOAD(fmi3DeserializeFMUState)
    LOAD(fmi3Reset) LOAD(fmi3SetContinuousStates) LOAD(fmi3GetContinuousStateDerivatives)
    LOAD(fmi3GetDirectionalDerivative) LOAD(fmi3GetAdjointDerivative)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const fmi2ValueReference in[2] = {0, 1}, out[2] = {2, 3};
    const char *all[1] = {"logAll"};
    int iterations = atoi(argv[3]);
    for (int it = 0; it < iterations; it++) {
        fmi2Component c = fmi2Instantiate("memcheck", 1, argv[2], NULL, &cb, 0, it % 2);
        if (!c) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            return 1;
        }
        /* A second instance, alive at the same time, freed while stepping. */
        fmi2Component d = fmi2Instantiate("other", 1, argv[2], NULL, &cb, 0, 0);
        EXPECT(fmi2SetDebugLogging(c, 1, 1, all), fmi2OK);
        EXPECT(fmi2DoStep(c, 0.0, 0.01, 0), fmi2Error); /* illegal: logged */
        EXPECT(fmi2Reset(c), fmi2OK);
        EXPECT(fmi2SetupExperiment(c, 1, 1e-6, 0.0, 0, 0.0), fmi2OK);
        EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
        EXPECT(fmi2SetupExperiment(d, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        EXPECT(fmi2EnterInitializationMode(d), fmi2OK);
        EXPECT(fmi2ExitInitializationMode(d), fmi2OK);
        fmi2FMUstate saved = NULL, restored = NULL;
        double t = 0.0, y[2];
        for (int n = 0; n < 40; n++) {
            double u[2] = {1.0 + 0.5 * (n % 7), -0.2 * (n % 3)}; /* some clamped */
            fmi2Status s = fmi2SetReal(c, in, 2, u);
            if (s != fmi2OK && s != fmi2Warning) return 1;
            EXPECT(fmi2DoStep(c, t, 0.01, 0), fmi2OK);
            EXPECT(fmi2DoStep(d, t, 0.01, 0), fmi2OK);
            t += 0.01;
            EXPECT(fmi2GetReal(c, out, 2, y), fmi2OK);
            if (n == 10) EXPECT(fmi2GetFMUstate(c, &saved), fmi2OK);
            if (n == 20) EXPECT(fmi2GetFMUstate(c, &saved), fmi2OK); /* reused */
        }
        size_t size = 0;
        EXPECT(fmi2SerializedFMUstateSize(c, saved, &size), fmi2OK);
        char *bytes = malloc(size);
        EXPECT(fmi2SerializeFMUstate(c, saved, bytes, size), fmi2OK);
        EXPECT(fmi2DeSerializeFMUstate(c, bytes, size - 1, &restored), fmi2Error);
        EXPECT(fmi2Reset(c), fmi2OK);
        EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &restored), fmi2OK);
        EXPECT(fmi2SetFMUstate(c, restored), fmi2OK);
        EXPECT(fmi2DoStep(c, 0.21, 0.01, 0), fmi2OK);
        EXPECT(fmi2FreeFMUstate(c, &restored), fmi2OK);
        free(bytes);
        /* Leave `saved` to fmi2FreeInstance (it frees the states it handed out). */
        if (it % 2) EXPECT(fmi2Terminate(c), fmi2OK);
        fmi2FreeInstance(c);
        fmi2FreeInstance(d);

        /* FMI 3.0 Co-Simulation: Configuration Mode, steps, FMU states. */
        fmi3Instance e = fmi3InstantiateCoSimulation("memcheck3", argv[2], NULL, false, it % 2, false,
                                                     false, NULL, 0, NULL, logger3, NULL);
        if (!e) {
            fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
            return 1;
        }
        bool event, terminate, early;
        double last;
        const fmi3ValueReference model = MODEL_VR;
        const char *kind = NULL;
        EXPECT3(fmi3DoStep(e, 0.0, 0.01, false, &event, &terminate, &early, &last), fmi3Error);
        EXPECT3(fmi3Reset(e), fmi3OK);
        EXPECT3(fmi3EnterConfigurationMode(e), fmi3OK);
        EXPECT3(fmi3GetString(e, &model, 1, &kind, 1), fmi3OK);
        if (!kind || strcmp(kind, "reduced") != 0) return 1;
        EXPECT3(fmi3ExitConfigurationMode(e), fmi3OK);
        EXPECT3(fmi3EnterInitializationMode(e, true, 1e-6, 0.0, false, 0.0), fmi3OK);
        EXPECT3(fmi3ExitInitializationMode(e), fmi3OK);
        fmi3FMUState s3 = NULL, r3 = NULL;
        t = 0.0;
        for (int n = 0; n < 20; n++) {
            double u[2] = {1.0 + 0.5 * (n % 7), -0.2 * (n % 3)};
            fmi3Status s = fmi3SetFloat64(e, in, 2, u, 2);
            if (s != fmi3OK && s != fmi3Warning) return 1;
            EXPECT3(fmi3DoStep(e, t, 0.01, false, &event, &terminate, &early, &last), fmi3OK);
            t += 0.01;
            EXPECT3(fmi3GetFloat64(e, out, 2, y, 2), fmi3OK);
            if (n == 5 || n == 10) EXPECT3(fmi3GetFMUState(e, &s3), fmi3OK);
        }
        EXPECT3(fmi3SerializedFMUStateSize(e, s3, &size), fmi3OK);
        unsigned char *bytes3 = malloc(size);
        EXPECT3(fmi3SerializeFMUState(e, s3, bytes3, size), fmi3OK);
        EXPECT3(fmi3DeserializeFMUState(e, bytes3, size - 1, &r3), fmi3Error);
        EXPECT3(fmi3Reset(e), fmi3OK);
        EXPECT3(fmi3DeserializeFMUState(e, bytes3, size, &r3), fmi3OK);
        EXPECT3(fmi3SetFMUState(e, r3), fmi3OK);
        EXPECT3(fmi3DoStep(e, 0.11, 0.01, false, &event, &terminate, &early, &last), fmi3OK);
        EXPECT3(fmi3FreeFMUState(e, &r3), fmi3OK);
        free(bytes3);
        fmi3FreeInstance(e);

        /* FMI 3.0 Model Exchange: states, derivatives, adjoint. */
        fmi3Instance m = fmi3InstantiateModelExchange("memcheck3me", argv[2], NULL, false, false,
                                                      NULL, logger3);
        if (!m) return 1;
        EXPECT3(fmi3EnterInitializationMode(m, false, 0.0, 0.0, false, 0.0), fmi3OK);
        EXPECT3(fmi3ExitInitializationMode(m), fmi3OK);
        EXPECT3(fmi3EnterContinuousTimeMode(m), fmi3OK);
        double x[8] = {0.2, 0.1, 0.001, 0.0, 0.02, 0.001, 0.5, 0.1}, dx[8], w[2] = {1.0, -2.0}, g[2];
        EXPECT3(fmi3SetContinuousStates(m, x, 8), fmi3OK);
        EXPECT3(fmi3GetContinuousStateDerivatives(m, dx, 8), fmi3OK);
        const fmi3ValueReference unknowns[2] = {2, 3}, knowns[2] = {0, 1};
        EXPECT3(fmi3GetDirectionalDerivative(m, unknowns, 2, knowns, 2, w, 2, g, 2), fmi3OK);
        EXPECT3(fmi3GetAdjointDerivative(m, unknowns, 2, knowns, 2, w, 2, g, 2), fmi3OK);
        EXPECT3(fmi3GetAdjointDerivative(m, unknowns, 2, knowns, 2, w, 1, g, 2), fmi3Error);
        fmi3FreeInstance(m);
        if (fmi3InstantiateScheduledExecution("se", argv[2], NULL, false, false, NULL, logger3, NULL,
                                              NULL, NULL))
            return 1;
    }
    dlclose(lib);
    if (argc == 5 && strcmp(argv[4], "leak") == 0) {
        sink = malloc(64);
        sink = NULL;
    }
    if (argc == 5 && strcmp(argv[4], "uninit") == 0) {
        int *never_written = malloc(sizeof *never_written);
        if (*(volatile int *)never_written == 12345) printf("uninit control\n");
        free(never_written);
    }
    printf("memcheck driver: %d iterations, %d messages logged\n", iterations, messages);
    return messages > 0 ? 0 : 1;
}
