/* A small FMI 2.0 importer for the memory check (tests/memcheck.rs runs it
 * under valgrind): loads the FMU binary with dlopen and repeats
 * instantiate / set-up / step with inputs / get and set FMU state /
 * serialize, deserialize / illegal calls / free, with a variadic logger
 * that formats the message with vsnprintf as printf-style importers do.
 *
 * Usage: driver LIBRARY GUID ITERATIONS [leak|uninit]
 * Exit status 0 when every call answered as expected. The controls (valgrind
 * must see them): with `leak` the driver itself leaks one block; with
 * `uninit` it branches on a heap word it never wrote. */
#include <dlfcn.h>
#include <stdarg.h>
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

typedef fmi2Component (*fmi2Instantiate_t)(const char *, int, const char *, const char *,
                                           const fmi2CallbackFunctions *, int, int);
typedef void (*fmi2FreeInstance_t)(fmi2Component);
typedef fmi2Status (*fmi2SetupExperiment_t)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*fmi2EnterInitializationMode_t)(fmi2Component);
typedef fmi2Status (*fmi2ExitInitializationMode_t)(fmi2Component);
typedef fmi2Status (*fmi2DoStep_t)(fmi2Component, double, double, int);
typedef fmi2Status (*fmi2SetString_t)(fmi2Component, const fmi2ValueReference *, size_t, const char *const *);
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
    LOAD(fmi2SetReal) LOAD(fmi2SetString) LOAD(fmi2GetReal) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate)
    LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate)
    LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2Reset) LOAD(fmi2Terminate) LOAD(fmi2SetDebugLogging)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const fmi2ValueReference in[2] = {0, 1}, out[2] = {2, 3};
    const char *all[1] = {"logAll"};
    /* The value reference of `model` (tests/memcheck.rs checks it). */
    const fmi2ValueReference model = 107;
    const char *full[1] = {"full"};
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
        /* Every fourth life cycle runs the full model (61 states). */
        int runs_full = it % 4 == 3;
        if (runs_full) EXPECT(fmi2SetString(c, &model, 1, full), fmi2OK);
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
        if (runs_full) EXPECT(fmi2SetString(c, &model, 1, full), fmi2OK);
        EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &restored), fmi2OK);
        EXPECT(fmi2SetFMUstate(c, restored), fmi2OK);
        EXPECT(fmi2DoStep(c, 0.21, 0.01, 0), fmi2OK);
        EXPECT(fmi2FreeFMUstate(c, &restored), fmi2OK);
        free(bytes);
        /* Leave `saved` to fmi2FreeInstance (it frees the states it handed out). */
        if (it % 2) EXPECT(fmi2Terminate(c), fmi2OK);
        fmi2FreeInstance(c);
        fmi2FreeInstance(d);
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
