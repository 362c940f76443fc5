/* The instruction-budget master: a plain FMI 2.0 co-simulation master of
 * the kind a user writes, run under callgrind by benches/budget/run.sh.
 *
 *   master SO GUID RESOURCES VR_UM VR_UT VR_PITCH VR_YAW VR_MODEL CASE H T
 *
 * dlopens SO (binaries/linux64/TRMS.so of target/fmu/TRMS.fmu), instantiates
 * it, and runs T seconds of communication steps of H seconds inside
 * `master_loop` (the function callgrind collects): per step
 * fmi2SetReal(Um, Ut), fmi2DoStep, fmi2GetReal(pitch, yaw). CASE:
 *   step       Um = 1.2 V, Ut = 0 held (set again at every step, unchanged)
 *   sine       Um = Ut = 2.5 sin(2 pi t), held over each step
 *   pid        the discrete PID of Table 2 (Srinivasarao, Samantaray and
 *              Ghoshal), pitch and yaw references as in the Rust benchmark
 *   full-step, full-sine   the same with the parameter model = "full"
 * Exit status 0 only if every call returned fmi2OK or fmi2Warning. */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, fmi2Status);
    void *env;
} Callbacks;

typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *,
                                     const Callbacks *, int, int);
typedef fmi2Status (*Setup)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*Simple)(fmi2Component);
typedef fmi2Status (*Reals)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*SetReals)(fmi2Component, const fmi2ValueReference *, size_t,
                               const double *);
typedef fmi2Status (*SetStrings)(fmi2Component, const fmi2ValueReference *, size_t,
                                 const char *const *);
typedef fmi2Status (*DoStep)(fmi2Component, double, double, int);
typedef void (*Free)(fmi2Component);

static void quiet(void *env, const char *name, fmi2Status s, const char *cat, const char *msg,
                  ...) {
    (void)env, (void)name, (void)cat;
    if (s > 1) fprintf(stderr, "FMU: %s\n", msg);
}

static void *sym(void *so, const char *name) {
    void *p = dlsym(so, name);
    if (!p) {
        fprintf(stderr, "%s not exported\n", name);
        exit(2);
    }
    return p;
}

static int failed = 0;
static void check(fmi2Status s, const char *what) {
    if (s > 1) {
        fprintf(stderr, "%s returned %d\n", what, s);
        failed = 1;
    }
}

/* One axis of the PID: derivative through a first-order filter (backward
 * Euler), integral by forward Euler with back-calculation anti-windup. */
typedef struct {
    double kp, ki, kd, tf, tt, u0, integral, derivative, previous;
    int started;
} Axis;

static double pid_advance(Axis *a, double e, double h) {
    double d = a->started ? (a->tf * a->derivative + a->kd * (e - a->previous)) / (a->tf + h) : 0.0;
    double v = a->u0 + a->kp * e + a->integral + d;
    double u = v > 2.5 ? 2.5 : (v < -2.5 ? -2.5 : v);
    a->integral += h * (a->ki * e + (u - v) / a->tt);
    a->derivative = d;
    a->previous = e;
    a->started = 1;
    return u;
}

static double pitch_reference(double t) { return fmod(t, 30.0) < 15.0 ? -0.25 : -0.40; }
static double yaw_reference(double t) {
    return t >= 95.0 ? 0.0 : t >= 65.0 ? 0.15 : t >= 35.0 ? -0.3 : t >= 5.0 ? 0.3 : 0.0;
}

static Reals get_real;
static SetReals set_real;
static DoStep do_step;

/* The stepping loop: everything callgrind counts. */
__attribute__((noinline)) void master_loop(fmi2Component c, const fmi2ValueReference *vr,
                                           int kind, double h, long n) {
    double y[2] = {0.0, 0.0}, u[2];
    Axis axes[2] = {{5.0, 8.0, 10.0, 0.05, sqrt(10.0 / 8.0), 0.9, 0, 0, 0, 0},
                    {4.0, 3.0, 5.0, 0.05, sqrt(5.0 / 3.0), 0.0, 0, 0, 0, 0}};
    check(get_real(c, vr + 2, 2, y), "fmi2GetReal");
    for (long k = 0; k < n; k++) {
        double t = (double)k * h;
        if (kind == 0) {
            u[0] = 1.2, u[1] = 0.0;
        } else if (kind == 1) {
            u[0] = u[1] = 2.5 * sin(2.0 * M_PI * t);
        } else {
            u[0] = pid_advance(&axes[0], pitch_reference(t) - y[0], h);
            u[1] = pid_advance(&axes[1], yaw_reference(t) - y[1], h);
        }
        check(set_real(c, vr, 2, u), "fmi2SetReal");
        check(do_step(c, t, h, 1), "fmi2DoStep");
        check(get_real(c, vr + 2, 2, y), "fmi2GetReal");
    }
    printf("t = %g: pitch %.9f yaw %.9f\n", (double)n * h, y[0], y[1]);
}

int main(int argc, char **argv) {
    if (argc != 12) {
        fprintf(stderr, "usage: %s SO GUID RESOURCES VR_UM VR_UT VR_PITCH VR_YAW VR_MODEL CASE H T\n",
                argv[0]);
        return 2;
    }
    void *so = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!so) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    Instantiate instantiate = (Instantiate)sym(so, "fmi2Instantiate");
    Setup setup = (Setup)sym(so, "fmi2SetupExperiment");
    Simple enter = (Simple)sym(so, "fmi2EnterInitializationMode");
    Simple exit_init = (Simple)sym(so, "fmi2ExitInitializationMode");
    Simple terminate = (Simple)sym(so, "fmi2Terminate");
    Free free_instance = (Free)sym(so, "fmi2FreeInstance");
    get_real = (Reals)sym(so, "fmi2GetReal");
    set_real = (SetReals)sym(so, "fmi2SetReal");
    do_step = (DoStep)sym(so, "fmi2DoStep");
    fmi2ValueReference vr[4];
    for (int i = 0; i < 4; i++) vr[i] = (fmi2ValueReference)strtoul(argv[4 + i], NULL, 10);
    fmi2ValueReference vr_model = (fmi2ValueReference)strtoul(argv[8], NULL, 10);
    const char *kase = argv[9];
    double h = strtod(argv[10], NULL), horizon = strtod(argv[11], NULL);
    int full = strncmp(kase, "full-", 5) == 0;
    const char *base = full ? kase + 5 : kase;
    int kind = strcmp(base, "step") == 0 ? 0 : strcmp(base, "sine") == 0 ? 1 : strcmp(base, "pid") == 0 ? 2 : -1;
    if (kind < 0 || !(h > 0.0) || !(horizon > 0.0)) {
        fprintf(stderr, "unknown case '%s' or bad H/T\n", kase);
        return 2;
    }
    Callbacks cb = {quiet, NULL, NULL, NULL, NULL};
    fmi2Component c = instantiate("budget", 1, argv[2], argv[3], &cb, 0, 0);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 1;
    }
    if (full) {
        /* Looked up only here: the RK4 peer exports no string setter. */
        SetStrings set_string = (SetStrings)sym(so, "fmi2SetString");
        const char *model = "full";
        check(set_string(c, &vr_model, 1, &model), "fmi2SetString(model)");
    }
    check(setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
    check(enter(c), "fmi2EnterInitializationMode");
    check(exit_init(c), "fmi2ExitInitializationMode");
    master_loop(c, vr, kind, h, lround(horizon / h));
    check(terminate(c), "fmi2Terminate");
    free_instance(c);
    return failed;
}
