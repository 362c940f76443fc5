/* The benchmark's peer: the TRMS plant of docs/model.md (sections 2-4,
 * every default effect on) as a plain FMI 2.0 Co-Simulation FMU, integrated
 * by the classical fixed-step RK4 with substeps of at most 0.25 ms (the
 * largest stable step for the 0.11 ms armature mode). Written from
 * docs/model.md, not from the Rust plant: a naive but honest C implementation
 * of the kind a user would write by hand. Only what the benchmark calls is
 * implemented; argument checks are minimal. Built by benches/fmu.rs with
 * the system C compiler (cc -O2 -shared -fPIC). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef int fmi2Status; /* fmi2OK = 0, fmi2Error = 3 */
typedef int fmi2Boolean;
typedef unsigned int fmi2ValueReference;

#define N 8
#define SUBSTEP 0.25e-3

/* Parameters, docs/model.md section 2. */
static const double g = 9.81, lm = 0.246, lt = 0.282, lcb = 0.2182, lb = 0.018;
static const double mm = 0.4199, mmr = 0.0385, mt = 0.3358, mtr = 0.01426, mcb = 0.0686,
                    mb = 0.01782;
static const double Jmrz = 2.54e-4, Jtry = 3.39e-5;
static const double Cmtp = 1.2e-5, Cmtn = 6.8e-6, Cttp = 4e-6, Cttn = 2.48e-6;
static const double Cdm = 2.4e-7, Cdt = 1.08e-8, Cmv = 3.8e-5, Ctv = 2e-5;
static const double Ra = 8.0, La = 0.86e-3, Ka = 0.0202;
static const double r_theta = 0.0048, r_psi = 0.022;
static const double K3 = 0.0046, K2 = -0.0016, K1 = -0.021, K0 = 0.032;

typedef struct {
    double Ix, Iy, Iz, G1, G2;
    double x[N];
    double t;
    double u[2], du[2], t_ref; /* inputs: u + du (t - t_ref) */
} Model;

/* Composite inertias and gravity moments, docs/model.md section 3. */
static void derive(Model *m) {
    double m_beam = 12.0 * 7.066e-4 / ((lm + lt) * (lm + lt));
    double jmr_perp = (2.02e-6 + 2.52e-4) / 2, jtr_perp = (3.9e-7 + 3.37e-5) / 2;
    double cw = mb * lcb * lcb / 3 + mcb * lcb * lcb;
    m->Ix = 2.679e-3 + jmr_perp + 6.457e-4 + jtr_perp + 1.42e-6 + cw + 3.22e-4;
    m->Iy = (mm + mmr) * lm * lm + 2.679e-3 + jmr_perp + (mt + mtr) * lt * lt + 1.209e-4 +
            m_beam * lb * lb + 7.066e-4 + cw + 3.22e-4;
    m->Iz = (mm + mmr) * lm * lm + 5.226e-3 + (mt + mtr) * lt * lt + 6.457e-4 + jtr_perp +
            m_beam * lb * lb + 7.066e-4 + 3.51e-6;
    m->G1 = g * ((mm + mmr) * lm - (mt + mtr) * lt - m_beam * lb);
    m->G2 = g * (mcb * lcb + mb * lcb / 2);
}

static double clamp(double u) { return u > 2.5 ? 2.5 : (u < -2.5 ? -2.5 : u); }

/* State rates, docs/model.md section 4. */
static void rates(const Model *m, double t, const double *x, double *dx) {
    double um = clamp(m->u[0] + m->du[0] * (t - m->t_ref));
    double ut = clamp(m->u[1] + m->du[1] * (t - m->t_ref));
    double Vm = 6.5 * um + 0.3928 * um * um - 0.072 * um * um * um;
    double Vt = 5.3 * ut + 0.0344 * ut * ut - 0.0483 * ut * ut * ut;
    double s = sin(x[0]), c = cos(x[0]);
    double Jpsi = m->Ix * s * s + m->Iz * c * c;
    double dtheta = (x[2] + x[5]) / m->Iy;
    double dpsi = (x[3] - x[4] * c) / Jpsi;
    double wm = x[4] / Jmrz, wt = x[5] / Jtry;
    double Wm = wm - dpsi * c, Wt = wt + dtheta;
    double Fm = (wm >= 0 ? Cmtp : Cmtn) * wm * fabs(wm);
    double Ft = (wt >= 0 ? Cttp : Cttn) * wt * fabs(wt);
    double Dm = Cdm * wm * fabs(wm), Dt = Cdt * wt * fabs(wt);
    double a = fabs(x[1]);
    double cable = (x[1] >= 0 ? 1 : -1) *
                   (K3 * a * a * a * a / 4 + K2 * a * a * a / 3 + K1 * a * a / 2 + K0 * a);
    dx[0] = dtheta;
    dx[1] = dpsi;
    dx[2] = (m->Ix - m->Iz) * dpsi * dpsi * s * c - x[4] * dpsi * s - m->G1 * c - m->G2 * s +
            lm * Fm + Dt - r_theta * dtheta;
    dx[3] = lt * Ft * c - Dm * c - r_psi * dpsi - cable;
    dx[4] = Ka * x[6] - Cmv * Wm - Dm;
    dx[5] = Ka * x[7] - Ctv * Wt - Dt;
    dx[6] = (Vm - Ra * x[6] - Ka * Wm) / La;
    dx[7] = (Vt - Ra * x[7] - Ka * Wt) / La;
}

static void rk4(Model *m, double h) {
    double k1[N], k2[N], k3[N], k4[N], y[N];
    double t = m->t;
    rates(m, t, m->x, k1);
    for (int i = 0; i < N; i++) y[i] = m->x[i] + 0.5 * h * k1[i];
    rates(m, t + 0.5 * h, y, k2);
    for (int i = 0; i < N; i++) y[i] = m->x[i] + 0.5 * h * k2[i];
    rates(m, t + 0.5 * h, y, k3);
    for (int i = 0; i < N; i++) y[i] = m->x[i] + h * k3[i];
    rates(m, t + h, y, k4);
    for (int i = 0; i < N; i++) m->x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    m->t = t + h;
}

/* Value references: 0 Um, 1 Ut (inputs), 2 pitch, 3 yaw (outputs). */
fmi2Component fmi2Instantiate(const char *name, int type, const char *guid,
                              const char *resources, const void *callbacks, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)name, (void)type, (void)guid, (void)resources, (void)callbacks, (void)visible,
        (void)logging;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    derive(m);
    m->x[0] = atan2(-m->G1, m->G2); /* rest, docs/model.md section 3 */
    return m;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, double tol,
                               double start, fmi2Boolean stop_defined, double stop) {
    (void)tol_defined, (void)tol, (void)stop_defined, (void)stop;
    ((Model *)c)->t = start;
    ((Model *)c)->t_ref = start;
    return 0;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return 0; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return 0; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return 0; }
void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                       const double *v) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 1) return 3;
        /* a new value starts a held input from now */
        m->u[vr[k]] = v[k];
        m->du[vr[k]] = 0;
    }
    for (int j = 0; j < 2; j++) m->u[j] += m->du[j] * (m->t - m->t_ref);
    m->t_ref = m->t;
    return 0;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference *vr, size_t n,
                                       const int *order, const double *v) {
    Model *m = c;
    for (int j = 0; j < 2; j++) m->u[j] += m->du[j] * (m->t - m->t_ref);
    m->t_ref = m->t;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 1 || order[k] != 1) return 3;
        m->du[vr[k]] = v[k];
    }
    return 0;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n, double *v) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == 0 || vr[k] == 1) v[k] = m->u[vr[k]];
        else if (vr[k] == 2 || vr[k] == 3) v[k] = m->x[vr[k] - 2];
        else return 3;
    }
    return 0;
}

fmi2Status fmi2DoStep(fmi2Component c, double t, double h, fmi2Boolean new_step) {
    (void)new_step;
    Model *m = c;
    if (!(h > 0) || fabs(t - m->t) > 1e-9 * (1 + fabs(t))) return 3;
    int n = (int)ceil(h / SUBSTEP - 1e-9);
    double end = t + h, dt = h / n;
    for (int k = 0; k < n - 1; k++) rk4(m, dt);
    rk4(m, end - m->t); /* land exactly */
    m->t = end;
    return 0;
}
