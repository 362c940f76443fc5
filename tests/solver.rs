//! Integration tests of the Rodas4 integrator against analytic solutions
//! and independently derived facts (matrix exponential, Van der Pol period,
//! order of convergence). No expected value comes from the solver itself.

use std::cell::Cell;

use nalgebra::{Matrix2, SMatrix, SVector, Vector1, Vector2};
use trms::solver::{
    DenseStep, IntegratorMemory, OdeSystem, Rosenbrock, SolverError, SolverSettings, Statistics,
};

fn settings<const N: usize>(rtol: f64, atol: f64) -> SolverSettings<N> {
    SolverSettings {
        rtol,
        atol: SVector::repeat(atol),
        ..SolverSettings::default()
    }
}

fn solver<const N: usize>(rtol: f64, atol: f64) -> Rosenbrock<N> {
    Rosenbrock::new(settings(rtol, atol)).expect("valid settings")
}

// ---------------------------------------------------------------------------
// Prothero-Robinson: x' = lambda (x - cos t) - sin t, exact x = cos t.

struct ProtheroRobinson {
    lambda: f64,
}

impl OdeSystem<1> for ProtheroRobinson {
    fn rhs(&self, t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(self.lambda * (x[0] - t.cos()) - t.sin())
    }
}

#[test]
fn prothero_robinson_error_is_tied_to_rtol() {
    for lambda in [-1e6, -1.0] {
        for rtol in [1e-4, 1e-8] {
            let sys = ProtheroRobinson { lambda };
            let mut s = solver::<1>(rtol, rtol);
            let mut x = Vector1::new(1.0);
            let mut worst = 0.0f64;
            for k in 0..20 {
                let (t0, t1) = (0.5 * k as f64, 0.5 * (k + 1) as f64);
                s.integrate(&sys, t0, &mut x, t1).expect("integrates");
                worst = worst.max((x[0] - t1.cos()).abs());
            }
            println!(
                "PR lambda {lambda:e} rtol {rtol:e}: max error {worst:.3e}, {:?}",
                s.statistics()
            );
            assert!(worst < 10.0 * rtol, "lambda {lambda} rtol {rtol}: {worst}");
        }
    }
}

// ---------------------------------------------------------------------------
// Linear stiff 2x2 system A = V diag(-1, -1e4) V^-1.

struct Linear2 {
    a: Matrix2<f64>,
}

impl OdeSystem<2> for Linear2 {
    fn rhs(&self, _t: f64, x: &Vector2<f64>) -> Vector2<f64> {
        self.a * x
    }
    fn jacobian(&self, _t: f64, _x: &Vector2<f64>, _fx: &Vector2<f64>) -> Matrix2<f64> {
        self.a
    }
    fn time_derivative(&self, _t: f64, _x: &Vector2<f64>, _fx: &Vector2<f64>) -> Vector2<f64> {
        Vector2::zeros()
    }
}

#[test]
fn linear_stiff_system_matches_matrix_exponential() {
    let v = Matrix2::new(2.0, 1.0, 1.0, 1.0);
    let v_inv = Matrix2::new(1.0, -1.0, -1.0, 2.0);
    assert_eq!(v * v_inv, Matrix2::identity());
    let lambda = [-1.0, -1e4];
    let sys = Linear2 {
        a: v * Matrix2::from_diagonal(&Vector2::new(lambda[0], lambda[1])) * v_inv,
    };
    let x0 = Vector2::new(3.0, 2.0);
    let exact = |t: f64| {
        v * Matrix2::from_diagonal(&Vector2::new((lambda[0] * t).exp(), (lambda[1] * t).exp()))
            * v_inv
            * x0
    };
    let rtol = 1e-6;
    let mut s = solver::<2>(rtol, 1e-12);
    let mut x = x0;
    s.integrate(&sys, 0.0, &mut x, 1.0).expect("to t = 1");
    let e1 = exact(1.0);
    let rel1 = (x - e1).amax() / e1.amax();
    s.integrate(&sys, 1.0, &mut x, 10.0).expect("to t = 10");
    let e10 = exact(10.0);
    let rel10 = (x - e10).amax() / e10.amax();
    println!(
        "linear: rel err {rel1:.2e} at 1, {rel10:.2e} at 10, {:?}",
        s.statistics()
    );
    assert!(rel1 < 10.0 * rtol, "t = 1: {rel1}");
    assert!(rel10 < 10.0 * rtol, "t = 10: {rel10}");
}

// ---------------------------------------------------------------------------
// Observed order of convergence with fixed steps.

/// x' = -x^2, x(0) = 1: x = 1/(1 + t). Analytic Jacobian (Rosenbrock
/// order needs the exact one).
struct Riccati;

impl OdeSystem<1> for Riccati {
    fn rhs(&self, _t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(-x[0] * x[0])
    }
    fn jacobian(&self, _t: f64, x: &Vector1<f64>, _fx: &Vector1<f64>) -> SMatrix<f64, 1, 1> {
        SMatrix::<f64, 1, 1>::new(-2.0 * x[0])
    }
    fn time_derivative(&self, _t: f64, _x: &Vector1<f64>, _fx: &Vector1<f64>) -> Vector1<f64> {
        Vector1::zeros()
    }
}

/// x' = x cos t, x(0) = 1: x = exp(sin t). Non-autonomous, so the
/// `h gamma_i f_t` terms matter.
struct Exponential;

impl OdeSystem<1> for Exponential {
    fn rhs(&self, t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(x[0] * t.cos())
    }
    fn jacobian(&self, t: f64, _x: &Vector1<f64>, _fx: &Vector1<f64>) -> SMatrix<f64, 1, 1> {
        SMatrix::<f64, 1, 1>::new(t.cos())
    }
    fn time_derivative(&self, t: f64, x: &Vector1<f64>, _fx: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(-x[0] * t.sin())
    }
}

/// Error at `t_end` of fixed steps `h` (a power of 2 dividing `t_end`):
/// error control disabled by a huge atol, the step pinned by `max_step`
/// and the initial proposal in the memory.
fn fixed_step_error<S: OdeSystem<1>>(sys: &S, h: f64, t_end: f64, exact: f64) -> f64 {
    let mut s = Rosenbrock::new(SolverSettings {
        rtol: 1e-2,
        atol: Vector1::new(1e12),
        max_step: h,
        max_steps_per_call: 100_000,
    })
    .expect("valid settings");
    s.set_memory(IntegratorMemory {
        next_step: h,
        ..IntegratorMemory::default()
    });
    let mut x = Vector1::new(1.0);
    let st = s.integrate(sys, 0.0, &mut x, t_end).expect("integrates");
    assert_eq!(st.steps as f64, t_end / h, "fixed steps expected");
    assert_eq!(st.rejected, 0);
    (x[0] - exact).abs()
}

fn assert_order_4<S: OdeSystem<1>>(name: &str, sys: &S, t_end: f64, exact: f64) {
    let hs = [1.0 / 4.0, 1.0 / 8.0, 1.0 / 16.0, 1.0 / 32.0];
    let errs: Vec<f64> = hs
        .iter()
        .map(|&h| fixed_step_error(sys, h, t_end, exact))
        .collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!(
            "{name}: errors {:.3e} -> {:.3e}, observed order {order:.2}",
            w[0], w[1]
        );
        assert!((3.5..4.6).contains(&order), "{name}: order {order}");
    }
}

#[test]
fn observed_order_is_four() {
    assert_order_4("x'=-x^2", &Riccati, 2.0, 1.0 / 3.0);
    // T = 1: at T = 2 the error constant nearly cancels and h >= 1/32 is
    // still pre-asymptotic.
    assert_order_4("x'=x cos t", &Exponential, 1.0, 1f64.sin().exp());
}

// ---------------------------------------------------------------------------
// Van der Pol, mu = 1000.

/// x1' = x2, x2' = mu (1 - x1^2) x2 - x1 (default FD Jacobian).
struct VanDerPol {
    mu: f64,
    calls: Cell<u64>,
}

impl OdeSystem<2> for VanDerPol {
    fn rhs(&self, _t: f64, x: &Vector2<f64>) -> Vector2<f64> {
        self.calls.set(self.calls.get() + 1);
        Vector2::new(x[1], self.mu * (1.0 - x[0] * x[0]) * x[1] - x[0])
    }
    fn time_derivative(&self, _t: f64, _x: &Vector2<f64>, _fx: &Vector2<f64>) -> Vector2<f64> {
        Vector2::zeros()
    }
}

#[test]
fn van_der_pol_mu_1000_is_cheap_and_has_the_right_period() {
    let mu = 1000.0;
    // Asymptotic period of the relaxation oscillation (Dorodnitsyn 1947):
    // (3 - 2 ln 2) mu + 3 a mu^(-1/3) + O(ln mu / mu), a = 2.338 (the
    // first zero of Ai(-x)); = 1614.4 for mu = 1000.
    let period = (3.0 - 2.0 * 2f64.ln()) * mu + 3.0 * 2.338_107 * mu.powf(-1.0 / 3.0);
    let x0 = Vector2::new(2.0, 0.0);

    // One call over [0, 3000].
    let sys = VanDerPol {
        mu,
        calls: Cell::new(0),
    };
    let mut s = solver::<2>(1e-6, 1e-6);
    let mut x = x0;
    let st = s.integrate(&sys, 0.0, &mut x, 3000.0).expect("integrates");
    println!(
        "VdP one call: {st:?}, rhs calls incl. FD Jacobian {}",
        sys.calls.get()
    );
    assert!(st.steps < 5000, "{st:?}");
    assert!(x.iter().all(|v| v.is_finite()) && x[0].abs() < 2.1);

    // Chunks of 1.0 to locate the zero crossings of x1.
    let sys = VanDerPol {
        mu,
        calls: Cell::new(0),
    };
    let mut s = solver::<2>(1e-6, 1e-6);
    let mut x = x0;
    let mut crossings = Vec::new();
    for k in 0..3000 {
        let (t0, t1) = (k as f64, (k + 1) as f64);
        let before = x[0];
        s.integrate(&sys, t0, &mut x, t1).expect("integrates");
        if before.signum() != x[0].signum() {
            crossings.push(t0 + before / (before - x[0]));
        }
    }
    println!("VdP chunks: {:?}, crossings {crossings:?}", s.statistics());
    assert_eq!(crossings.len(), 3, "{crossings:?}");
    let measured = crossings[2] - crossings[0];
    assert!(
        (measured - period).abs() < 0.005 * period,
        "period {measured} vs {period}"
    );
    // The first crossing after a slow drift from x1 = 2 to 1 (half period).
    assert!((crossings[0] - period / 2.0).abs() < 0.005 * period);
}

// ---------------------------------------------------------------------------
// Exact stops, step-size memory, restart, snapshots.

/// x' = -x + sin(10 t) with a record of the largest time passed to `rhs`.
struct Forced {
    max_t: Cell<f64>,
}

impl OdeSystem<1> for Forced {
    fn rhs(&self, t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        self.max_t.set(self.max_t.get().max(t));
        Vector1::new(-x[0] + (10.0 * t).sin())
    }
}

#[test]
fn lands_exactly_on_each_t_end_and_chunking_agrees() {
    let rtol = 1e-8;
    let sys = Forced {
        max_t: Cell::new(f64::NEG_INFINITY),
    };
    let mut s = solver::<1>(rtol, 1e-10);
    let mut x = Vector1::new(1.0);
    let mut t = 0.0;
    for k in 1..=100 {
        let t_end = k as f64 * 0.01;
        sys.max_t.set(f64::NEG_INFINITY);
        s.integrate(&sys, t, &mut x, t_end).expect("integrates");
        // The final stages of the last step are evaluated at t_end itself,
        // never beyond.
        assert_eq!(sys.max_t.get().to_bits(), t_end.to_bits(), "call {k}");
        t = t_end;
    }
    let mut one = Vector1::new(1.0);
    let mut s1 = solver::<1>(rtol, 1e-10);
    s1.integrate(&sys, 0.0, &mut one, 1.0).expect("integrates");
    // Exact solution of x' = -x + sin(10 t), x(0) = 1.
    let exact = {
        let t: f64 = 1.0;
        let c = 10.0 / 101.0;
        (1.0 + c) * (-t).exp() + ((10.0 * t).sin() - 10.0 * (10.0 * t).cos()) / 101.0
    };
    println!(
        "chunked {:.12} one call {:.12} exact {exact:.12}",
        x[0], one[0]
    );
    assert!(
        (x[0] - one[0]).abs() < 10.0 * rtol,
        "{} vs {}",
        x[0],
        one[0]
    );
    assert!((x[0] - exact).abs() < 10.0 * rtol);
    assert!((one[0] - exact).abs() < 10.0 * rtol);
}

/// x' = -x: smooth and autonomous.
struct Decay;

impl OdeSystem<1> for Decay {
    fn rhs(&self, _t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        -x
    }
}

#[test]
fn consecutive_short_calls_take_one_step_each_and_restart_starts_small() {
    // rtol 1e-8: the starting heuristic gives h ~ 4e-3 < 0.01.
    let mut s = solver::<1>(1e-8, 1e-8);
    let mut x = Vector1::new(1.0);
    let first = s.integrate(&Decay, 0.0, &mut x, 0.01).expect("integrates");
    assert!(first.steps > 1, "fresh start should begin small: {first:?}");
    let mut total = first;
    for k in 1..100 {
        let st = s
            .integrate(&Decay, k as f64 * 0.01, &mut x, (k + 1) as f64 * 0.01)
            .expect("integrates");
        if k >= 5 {
            assert_eq!(st.steps, 1, "call {k}: {st:?}");
            assert_eq!(st.rejected, 0);
        }
        total += st;
    }
    assert_eq!(total, s.statistics(), "cumulative = sum of per call");
    assert!((x[0] - (-1f64).exp()).abs() < 1e-7);
    assert!(s.memory().next_step > 0.01);
    s.restart();
    assert_eq!(s.memory(), IntegratorMemory::default());
    let st = s.integrate(&Decay, 1.0, &mut x, 1.01).expect("integrates");
    assert!(st.steps > 1, "after restart: {st:?}");
}

#[test]
fn memory_snapshot_restores_bit_exactly() {
    let sys = Forced {
        max_t: Cell::new(0.0),
    };
    let mut a = solver::<1>(1e-6, 1e-8);
    let mut xa = Vector1::new(1.0);
    a.integrate(&sys, 0.0, &mut xa, 0.5).expect("integrates");
    let (snapshot, x_mid) = (a.memory(), xa);
    a.integrate(&sys, 0.5, &mut xa, 1.0).expect("integrates");

    let mut b = solver::<1>(1e-6, 1e-8);
    b.set_memory(snapshot);
    let mut xb = x_mid;
    b.integrate(&sys, 0.5, &mut xb, 1.0).expect("integrates");
    assert_eq!(xa[0].to_bits(), xb[0].to_bits());
    assert_eq!(a.memory(), b.memory());
}

// ---------------------------------------------------------------------------
// Error paths.

#[test]
fn invalid_settings_are_refused() {
    for rtol in [0.0, -1e-6, f64::NAN, 1.0, 1e-13, f64::INFINITY] {
        let r = Rosenbrock::new(settings::<1>(rtol, 1e-6));
        assert!(
            matches!(r, Err(SolverError::InvalidTolerance { .. })),
            "rtol {rtol}: {r:?}"
        );
    }
    let mut s = solver::<1>(1e-6, 1e-6);
    assert!(matches!(
        s.set_rtol(f64::NAN),
        Err(SolverError::InvalidTolerance { .. })
    ));
    assert!(matches!(
        s.set_rtol(1.0),
        Err(SolverError::InvalidTolerance { .. })
    ));
    assert_eq!(s.settings().rtol, 1e-6, "refused rtol must not be stored");
    s.set_rtol(1e-8).expect("valid");
    assert_eq!(s.settings().rtol, 1e-8);
    for atol in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut st = settings::<2>(1e-6, 1e-6);
        st.atol[1] = atol;
        assert!(matches!(
            Rosenbrock::new(st),
            Err(SolverError::InvalidAbsoluteTolerance { index: 1, .. })
        ));
    }
    for max_step in [0.0, -1.0, f64::NAN] {
        let st = SolverSettings {
            max_step,
            ..settings::<1>(1e-6, 1e-6)
        };
        assert!(matches!(
            Rosenbrock::new(st),
            Err(SolverError::InvalidMaxStep { .. })
        ));
    }
    let st = SolverSettings {
        max_steps_per_call: 0,
        ..settings::<1>(1e-6, 1e-6)
    };
    assert_eq!(
        Rosenbrock::new(st).err(),
        Some(SolverError::InvalidStepLimit)
    );
}

#[test]
fn invalid_intervals_are_refused_and_empty_one_is_a_no_op() {
    let mut s = solver::<1>(1e-6, 1e-6);
    let mut x = Vector1::new(1.0);
    for (t0, t1) in [
        (1.0, 0.5),
        (0.0, f64::NAN),
        (f64::NEG_INFINITY, 0.0),
        (0.0, f64::INFINITY),
    ] {
        let r = s.integrate(&Decay, t0, &mut x, t1);
        assert!(
            matches!(r, Err(SolverError::InvalidInterval { .. })),
            "[{t0}, {t1}]: {r:?}"
        );
    }
    assert_eq!(
        s.integrate(&Decay, 2.0, &mut x, 2.0),
        Ok(Statistics::default())
    );
    assert_eq!(x[0], 1.0);
}

struct NanEverywhere;

impl OdeSystem<2> for NanEverywhere {
    fn rhs(&self, _t: f64, _x: &Vector2<f64>) -> Vector2<f64> {
        Vector2::repeat(f64::NAN)
    }
}

/// x' = -x for t < 0.5, NaN afterwards.
struct NanLater;

impl OdeSystem<1> for NanLater {
    fn rhs(&self, t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        if t < 0.5 {
            -x
        } else {
            Vector1::new(f64::NAN)
        }
    }
}

#[test]
fn non_finite_rhs_is_an_error_and_leaves_state_and_memory_unchanged() {
    let mut s = solver::<2>(1e-6, 1e-6);
    let mut x = Vector2::new(1.0, 2.0);
    let r = s.integrate(&NanEverywhere, 0.0, &mut x, 1.0);
    assert!(
        matches!(r, Err(SolverError::NonFiniteState { .. })),
        "{r:?}"
    );
    assert_eq!(x, Vector2::new(1.0, 2.0));

    // Partial progress before the failure is not committed either.
    let mut s = solver::<1>(1e-6, 1e-6);
    let mut x = Vector1::new(1.0);
    s.integrate(&NanLater, 0.0, &mut x, 0.1)
        .expect("fine before 0.5");
    let (x_before, memory_before) = (x, s.memory());
    let r = s.integrate(&NanLater, 0.1, &mut x, 1.0);
    assert!(
        matches!(
            r,
            Err(SolverError::StepSizeTooSmall { .. } | SolverError::NonFiniteState { .. })
        ),
        "{r:?}"
    );
    assert_eq!(x.to_bits_vec(), x_before.to_bits_vec());
    assert_eq!(s.memory(), memory_before);
    assert!(s.statistics().steps > 0);
}

/// Helper to compare vectors bit by bit.
trait ToBits {
    fn to_bits_vec(&self) -> Vec<u64>;
}

impl<const N: usize> ToBits for SVector<f64, N> {
    fn to_bits_vec(&self) -> Vec<u64> {
        self.iter().map(|v| v.to_bits()).collect()
    }
}

/// x' = 1 - x, x(0) = 0 (x = 1 - e^-t < 1), but f is NaN for x > 1.5: a
/// too long step drives stage arguments into the NaN region.
struct NanRegion;

impl OdeSystem<1> for NanRegion {
    fn rhs(&self, _t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        if x[0] > 1.5 {
            Vector1::new(f64::NAN)
        } else {
            Vector1::new(1.0 - x[0])
        }
    }
}

#[test]
fn non_finite_stages_are_rejected_and_retried() {
    let mut s = solver::<1>(1e-6, 1e-6);
    s.set_memory(IntegratorMemory {
        next_step: 100.0,
        ..IntegratorMemory::default()
    });
    let mut x = Vector1::new(0.0);
    let st = s
        .integrate(&NanRegion, 0.0, &mut x, 100.0)
        .expect("recovers");
    assert!(st.rejected >= 1, "{st:?}");
    assert!((x[0] - (1.0 - (-100f64).exp())).abs() < 1e-5, "{}", x[0]);
}

/// x' = x^2, x(0) = 1: x = 1/(1 - t) blows up at t = 1.
struct BlowUp;

impl OdeSystem<1> for BlowUp {
    fn rhs(&self, _t: f64, x: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(x[0] * x[0])
    }
}

#[test]
fn blow_up_is_an_error_not_a_panic() {
    let mut s = solver::<1>(1e-6, 1e-6);
    let mut x = Vector1::new(1.0);
    let r = s.integrate(&BlowUp, 0.0, &mut x, 2.0);
    println!("blow-up: {r:?}, {:?}", s.statistics());
    match r {
        Err(SolverError::StepSizeTooSmall { t, .. }) | Err(SolverError::TooManySteps { t, .. }) => {
            // The numerical solution may pass t = 1 by its own error.
            assert!((t - 1.0).abs() < 1e-2, "stopped at {t}")
        }
        other => panic!("expected StepSizeTooSmall or TooManySteps, got {other:?}"),
    }
    assert_eq!(x[0], 1.0);

    let mut s = Rosenbrock::new(SolverSettings {
        max_steps_per_call: 50,
        ..settings::<1>(1e-6, 1e-6)
    })
    .expect("valid");
    let r = s.integrate(&BlowUp, 0.0, &mut x, 2.0);
    assert!(
        matches!(r, Err(SolverError::TooManySteps { steps: 50, .. })),
        "{r:?}"
    );
}

/// Singular iteration matrix: a Jacobian J = 1/(h gamma) I makes
/// I/(h gamma) - J zero for every h if J is rigged to follow h; here a
/// constant J = 4 e with f = 0 is singular only for h = 1 (gamma = 1/4),
/// which the integrator must step around, not fail on.
struct RiggedJacobian;

impl OdeSystem<1> for RiggedJacobian {
    fn rhs(&self, _t: f64, _x: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(0.0)
    }
    fn jacobian(&self, _t: f64, _x: &Vector1<f64>, _fx: &Vector1<f64>) -> SMatrix<f64, 1, 1> {
        SMatrix::<f64, 1, 1>::new(4.0)
    }
}

#[test]
fn exactly_singular_iteration_matrix_is_stepped_around() {
    let mut s = solver::<1>(1e-6, 1e-6);
    s.set_memory(IntegratorMemory {
        next_step: 1.0,
        ..IntegratorMemory::default()
    });
    let mut x = Vector1::new(3.0);
    let st = s
        .integrate(&RiggedJacobian, 0.0, &mut x, 1.0)
        .expect("halving h avoids the singular matrix");
    assert!(st.rejected >= 1, "{st:?}");
    assert_eq!(x[0], 3.0, "f = 0 keeps x constant");
}

// ---------------------------------------------------------------------------
// Timing (not a timed assertion): run with
// `cargo test --release --test solver -- --ignored --nocapture`.

/// An 8-state stiff test plant shaped like the TRMS: two armature currents
/// (tau = 0.11 ms), two rotor speeds (0.45 s, 1.5 s), two pendulums.
struct Trms8;

impl OdeSystem<8> for Trms8 {
    fn rhs(&self, t: f64, x: &SVector<f64, 8>) -> SVector<f64, 8> {
        let u = [1.0 + 0.1 * t.sin(), 0.5];
        let (ra_la, km) = (1.0 / 1.1e-4, 0.02);
        SVector::from([
            ra_la * (u[0] - x[0] - km * x[2]),
            ra_la * (u[1] - x[1] - km * x[3]),
            (50.0 * x[0] - x[2] - 1e-3 * x[2] * x[2].abs()) / 0.45,
            (50.0 * x[1] - x[3] - 1e-3 * x[3] * x[3].abs()) / 1.5,
            x[6],
            x[7],
            -(2.0 * std::f64::consts::PI * 0.29f64).powi(2) * x[4].sin() - 0.1 * x[6]
                + 1e-4 * x[2] * x[2].abs(),
            -0.5 * x[5] - 0.2 * x[7] + 1e-4 * x[3] * x[3].abs() + 0.1 * x[6] * x[6],
        ])
    }
}

#[test]
#[ignore]
fn timing_per_step_n8() {
    let mut s = solver::<8>(1e-6, 1e-8);
    let mut x = SVector::<f64, 8>::zeros();
    let calls = 100_000;
    let start = std::time::Instant::now();
    for k in 0..calls {
        let (t0, t1) = (k as f64 * 0.01, (k + 1) as f64 * 0.01);
        s.integrate(&Trms8, t0, &mut x, t1).expect("integrates");
    }
    let elapsed = start.elapsed().as_secs_f64();
    let st = s.statistics();
    println!(
        "N=8: {calls} calls of 10 ms in {elapsed:.3} s: {:.3} us/call, {:.3} us/step, {st:?}, x = {x:?}",
        elapsed / calls as f64 * 1e6,
        elapsed / st.steps as f64 * 1e6
    );
}

// ---------------------------------------------------------------------------
// Dense output, on `Exponential` above (exact x = exp(sin t)).

fn exponential_exact(t: f64) -> f64 {
    t.sin().exp()
}

/// One step of exactly `h` from the exact solution at `t0` (a loose
/// tolerance accepts it, a cap of `h` imposes its size).
fn one_exponential_step(t0: f64, h: f64) -> DenseStep<1> {
    let mut s = solver::<1>(1e-2, 1e-2);
    s.set_memory(IntegratorMemory {
        next_step: h,
        ..IntegratorMemory::default()
    });
    let x0 = Vector1::new(exponential_exact(t0));
    let (step, stats) = s
        .integrate_past(&Exponential, t0, &x0, t0 + 0.5 * h, h)
        .expect("one step");
    assert_eq!((stats.steps, stats.rejected), (1, 0));
    step
}

#[test]
fn dense_output_is_third_order_and_meets_the_step_ends() {
    // The continuous extension of rodas.f (CONTRO) has order 3: its local
    // error inside the step is O(h^4), so halving h divides it by about
    // 16. A wrong coefficient leaves at most order 2 (ratio 8 or less).
    let t0 = 0.3;
    let interior_error = |h: f64| {
        let step = one_exponential_step(t0, h);
        assert_eq!(step.t0, t0);
        assert_eq!(step.t1, t0 + h);
        // The ends are the step's own values, bit for bit.
        assert_eq!(step.at(step.t0), step.x0);
        assert_eq!(step.at(step.t1), step.x1);
        [0.2, 0.4, 0.5, 0.6, 0.8]
            .iter()
            .map(|s| (step.at(t0 + s * h)[0] - exponential_exact(t0 + s * h)).abs())
            .fold(0.0, f64::max)
    };
    let (coarse, fine) = (interior_error(0.4), interior_error(0.2));
    let ratio = coarse / fine;
    eprintln!("dense output error: h 0.4 -> {coarse:.3e}, h 0.2 -> {fine:.3e}, ratio {ratio:.1}");
    assert!(
        fine > 1e-13,
        "error {fine} below rounding: the test says nothing"
    );
    assert!(
        ratio > 11.3,
        "observed order {:.2} < 3.5",
        ratio.log2() - 1.0
    );
}

#[test]
fn integrate_past_stops_after_the_target_and_interpolates_within_tolerance() {
    let mut s = solver::<1>(1e-8, 1e-8);
    let x0 = Vector1::new(1.0);
    let (step, stats) = s
        .integrate_past(&Exponential, 0.0, &x0, 1.0, f64::INFINITY)
        .unwrap();
    assert!(
        step.t0 < 1.0 && 1.0 <= step.t1,
        "{} .. {}",
        step.t0,
        step.t1
    );
    assert!(stats.steps >= 2);
    for t in [1.0, 0.5 * (1.0 + step.t1), step.t1] {
        let e = (step.at(t)[0] - exponential_exact(t)).abs();
        assert!(e < 1e-6, "t = {t}: error {e}");
    }
    // No step longer than the cap.
    let mut s = solver::<1>(1e-8, 1e-8);
    let (step, _) = s.integrate_past(&Exponential, 0.0, &x0, 1.0, 0.01).unwrap();
    assert!(step.t1 - step.t0 <= 0.01);
    // Refused: target not after the start, cap not positive; memory kept.
    let before = s.memory();
    assert!(matches!(
        s.integrate_past(&Exponential, 1.0, &x0, 1.0, 1.0),
        Err(SolverError::InvalidInterval { .. })
    ));
    assert!(matches!(
        s.integrate_past(&Exponential, 0.0, &x0, f64::NAN, 1.0),
        Err(SolverError::InvalidInterval { .. })
    ));
    for cap in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            s.integrate_past(&Exponential, 0.0, &x0, 1.0, cap),
            Err(SolverError::InvalidMaxStep { .. })
        ));
    }
    assert_eq!(s.memory(), before);
}
