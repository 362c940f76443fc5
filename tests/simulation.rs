//! The simulated plant against expectations derived independently:
//! linearization, algebraic steady states, the power balance, the effect
//! switches' behaviour, solver convergence and a fine explicit reference.

mod reference;

use std::f64::consts::PI;

use nalgebra::SVector;
use trms::plant::{index::*, Effect, Effects, Inputs, Parameters, Plant, State};
use trms::simulation::{Simulation, SimulationError};
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings};

fn plant(effects: Effects) -> Plant {
    Plant::new(Parameters::default(), effects).unwrap()
}

fn at_rest(effects: Effects, rtol: f64) -> Simulation {
    Simulation::at_rest(plant(effects), rtol).unwrap()
}

#[test]
fn rest_is_kept_and_small_pitch_oscillation_has_the_linearized_frequency() {
    // Linearization of the independent transcription at its own rest state.
    let (_, _, _, g1, g2) = reference::composite();
    let mut x0 = reference::X::zeros();
    x0[0] = (-g1).atan2(g2);
    let eig = reference::jacobian(&x0, 0.0, 0.0).complex_eigenvalues();
    let pendulum = eig
        .iter()
        .filter(|l| l.im > 0.5 && l.im < 5.0)
        .max_by(|a, b| a.im.total_cmp(&b.im))
        .expect("an oscillatory pitch mode");
    let expected_period = 2.0 * PI / pendulum.im;

    let mut sim = at_rest(Effects::default(), 1e-10);
    sim.step(10.0).unwrap();
    assert!((sim.state()[THETA] - x0[0]).abs() < 1e-12 && sim.state().amax() < 1.0);

    let mut x = *sim.state();
    x[THETA] += 0.01;
    let mut sim = Simulation::new(plant(Effects::default()), x, 0.0, 1e-10).unwrap();
    let dt = 1e-3;
    let mut previous = 0.01;
    let mut upward_crossings = Vec::new();
    for k in 1..=60_000 {
        sim.step(dt).unwrap();
        let y = sim.state()[THETA] - x0[0];
        if previous < 0.0 && y >= 0.0 {
            upward_crossings.push((k - 1) as f64 * dt + dt * previous / (previous - y));
        }
        previous = y;
    }
    let n = upward_crossings.len();
    assert!(n >= 15, "{n} crossings");
    let period = (upward_crossings[n - 1] - upward_crossings[1]) / (n - 2) as f64;
    eprintln!(
        "pitch pendulum: linearization {:.6} rad/s (period {expected_period:.6} s, damping ratio {:.4}), simulated period {period:.6} s",
        pendulum.im,
        -pendulum.re / pendulum.norm()
    );
    assert!(
        (period / expected_period - 1.0).abs() < 1e-3,
        "period {period} vs linearization {expected_period}"
    );
    // docs/model.md section 5: about 1.83 rad/s, damping ratio about 0.02.
    assert!((pendulum.im - 1.83).abs() < 0.02);
    assert!((-pendulum.re / pendulum.norm() - 0.02).abs() < 0.01);
}

fn assert_steady(um: f64, ut: f64) {
    let [theta, psi, wm, wt, im, it] = reference::steady_state(um, ut);
    let mut sim = at_rest(Effects::default(), 1e-10);
    sim.set_inputs(um, ut).unwrap();
    sim.advance_to(1500.0).unwrap();
    let o = sim.outputs();
    for (name, got, want, scale) in [
        ("pitch", o.pitch, theta, 1.0),
        ("yaw", o.yaw, psi, 1.0),
        ("omega_main", o.omega_main, wm, 100.0),
        ("omega_tail", o.omega_tail, wt, 100.0),
        ("i_main", o.i_main, im, 0.1),
        ("i_tail", o.i_tail, it, 0.1),
    ] {
        // Relative 1e-6; quantities that are zero at the steady state are
        // compared against their natural scale instead.
        let bound = 1e-6 * want.abs().max(1e-3 * scale);
        eprintln!("Um={um} Ut={ut} {name}: simulated {got:.9}, algebraic {want:.9}");
        assert!(
            (got - want).abs() <= bound,
            "Um={um} Ut={ut} {name}: {got} vs {want}"
        );
    }
}

#[test]
fn steady_state_main_step() {
    assert_steady(1.2, 0.0);
    // docs/model.md section 5 rough figures: rotor near 160 rad/s, yaw negative.
    let [theta, psi, wm, ..] = reference::steady_state(1.2, 0.0);
    assert!((wm - 160.0).abs() < 15.0 && psi < -0.05 && theta > -0.6737);
}

#[test]
fn steady_state_tail_step() {
    assert_steady(0.0, 1.0);
}

#[test]
fn steady_state_both_motors() {
    assert_steady(1.2, 1.0);
}

/// The plant with sine inputs, extended by the integrals of the net power
/// flow and of the throughput, for the power audit.
struct Audited {
    plant: Plant,
}

fn sines(t: f64) -> Inputs {
    Inputs {
        um: 1.5 * (2.0 * PI * 0.16 * t).sin(),
        ut: 0.6 * (2.0 * PI * 0.08 * t).sin(),
    }
}

impl OdeSystem<10> for Audited {
    fn rhs(&self, t: f64, z: &SVector<f64, 10>) -> SVector<f64, 10> {
        let x = State::from_fn(|k, _| z[k]);
        let u = sines(t);
        let v = self.plant.port_variables(&x, &u);
        let dx = self.plant.rates(&x, &v);
        let flows = self.plant.power_flows(&x, &v);
        SVector::<f64, 10>::from_fn(|k, _| match k {
            8 => flows.net(),
            9 => flows.throughput(),
            _ => dx[k],
        })
    }
}

#[test]
fn power_balance_closes_over_sine_inputs() {
    for effects in [
        Effects::default(),
        Effects::default()
            .with(Effect::YawCoulombFriction, true)
            .with(Effect::PitchCoulombFriction, true)
            .with(Effect::ReactionTorque, false),
    ] {
        let plant = plant(effects);
        let x0 = plant.rest_state();
        let h0 = plant.stored_energy(&x0).total();
        let mut z = SVector::<f64, 10>::from_fn(|k, _| if k < 8 { x0[k] } else { 0.0 });
        let mut atol = SVector::<f64, 10>::repeat(1e-12);
        atol[8] = 1e-13;
        let settings = SolverSettings {
            rtol: 1e-10,
            atol,
            max_step: f64::INFINITY,
            max_steps_per_call: 10_000_000,
        };
        let mut solver = Rosenbrock::new(settings).unwrap();
        let system = Audited { plant };
        solver.integrate(&system, 0.0, &mut z, 60.0).unwrap();
        let x = State::from_fn(|k, _| z[k]);
        let h1 = system.plant.stored_energy(&x).total();
        let imbalance = (h1 - h0 - z[8]).abs();
        eprintln!(
            "power audit: H(T)-H(0) {:.9e} J, integral of flows {:.9e} J, imbalance {imbalance:.2e} J of {:.3} J throughput",
            h1 - h0,
            z[8],
            z[9]
        );
        assert!(z[9] > 1.0, "energy throughput {} J", z[9]);
        assert!(
            imbalance < 1e-6 * z[9],
            "{effects:?}: H(T)-H(0) = {}, integral of flows {}, throughput {}",
            h1 - h0,
            z[8],
            z[9]
        );
    }
}

#[test]
fn reaction_torque_off_main_motor_no_longer_moves_yaw() {
    let mut off = at_rest(Effects::default().with(Effect::ReactionTorque, false), 1e-8);
    let mut on = at_rest(Effects::default(), 1e-8);
    for sim in [&mut off, &mut on] {
        sim.set_inputs(1.5, 0.0).unwrap();
        sim.advance_to(30.0).unwrap();
    }
    assert_eq!(off.outputs().yaw, 0.0);
    assert!(on.outputs().yaw < -0.05, "{}", on.outputs().yaw);
}

#[test]
fn cable_off_tail_step_drifts_without_bound() {
    let mut sim = at_rest(Effects::default().with(Effect::CableStiffness, false), 1e-8);
    sim.set_inputs(0.0, 1.0).unwrap();
    let mut yaw = Vec::new();
    for t in [60.0, 90.0, 120.0] {
        sim.advance_to(t).unwrap();
        yaw.push(sim.outputs().yaw);
    }
    // A constant drift: equal increments, far beyond any cable-held angle.
    let (d1, d2) = (yaw[1] - yaw[0], yaw[2] - yaw[1]);
    assert!(d1 > 10.0 && (d2 / d1 - 1.0).abs() < 1e-3, "{yaw:?}");
    // The drift rate balances the yaw moments: r_psi psi' = (lt F_t - D_m) cos theta.
    let o = sim.outputs();
    let v = sim.plant().port_variables(sim.state(), &sim.inputs());
    let rate = (0.282 * o.thrust_tail - v.drag[0]) * o.pitch.cos() / 0.022;
    assert!(
        (o.yaw_rate / rate - 1.0).abs() < 1e-4,
        "{} vs {rate}",
        o.yaw_rate
    );
    // With the cable, the same input holds yaw near docs/model.md's +1.6 rad.
    let mut held = at_rest(Effects::default(), 1e-8);
    held.set_inputs(0.0, 1.0).unwrap();
    held.advance_to(120.0).unwrap();
    assert!(held.outputs().yaw > 1.0 && held.outputs().yaw < 2.5);
}

#[test]
fn damping_switches_off_slow_the_decay() {
    // Free pitch oscillation: with pitch damping off, the amplitude after
    // 30 s is larger than with it on.
    let amplitude_after = |effects: Effects| {
        let p = plant(effects);
        let mut x = p.rest_state();
        x[THETA] += 0.05;
        let mut sim = Simulation::new(p, x, 0.0, 1e-9).unwrap();
        sim.advance_to(30.0).unwrap();
        let mut peak: f64 = 0.0;
        for _ in 0..400 {
            sim.step(0.01).unwrap();
            peak = peak.max((sim.state()[THETA] - x[THETA] + 0.05).abs());
        }
        peak
    };
    let damped = amplitude_after(Effects::default());
    let undamped = amplitude_after(Effects::default().with(Effect::PitchDamping, false));
    // Viscous decay e^{-r t/(2 I_y)} over 30 s: a factor ~3 from r_theta.
    let factor = (0.0048 * 30.0 / (2.0 * reference::composite().1)).exp();
    assert!(
        undamped / damped > 0.8 * factor,
        "{undamped} / {damped} vs {factor}"
    );
}

/// The bond-graph paper's sine cases: (Um amplitude, Ut amplitude, frequency Hz).
const SINE_CASES: [(f64, f64, f64); 5] = [
    (1.5, 0.0, 0.16),
    (0.0, 0.6, 0.08),
    (0.8, 0.5, 0.05),
    (1.0, 0.0, 0.02),
    (2.5, 2.5, 1.0),
];

fn run_sine(rtol: f64, case: (f64, f64, f64), duration: f64, dt: f64) -> Vec<(f64, f64)> {
    let mut sim = at_rest(Effects::default(), rtol);
    let (am, at, f) = case;
    let mut out = Vec::new();
    let n = (duration / dt).round() as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        let s = (2.0 * PI * f * t).sin();
        sim.set_inputs(am * s, at * s).unwrap();
        sim.step(dt).unwrap();
        out.push((sim.outputs().pitch, sim.outputs().yaw));
    }
    out
}

#[test]
fn solver_converges_on_the_papers_sine_cases() {
    for case in SINE_CASES {
        let coarse = run_sine(1e-4, case, 30.0, 0.01);
        let fine = run_sine(1e-10, case, 30.0, 0.01);
        let worst = coarse
            .iter()
            .zip(&fine)
            .map(|(a, b)| (a.0 - b.0).abs().max((a.1 - b.1).abs()))
            .fold(0.0, f64::max);
        eprintln!("sine case {case:?}: max |tol 1e-4 - tol 1e-10| = {worst:.2e} rad");
        assert!(worst < 1e-3, "{case:?}: {worst} rad");
    }
}

#[test]
fn fine_explicit_rk4_agrees_with_the_stiff_solver() {
    // Smooth inputs (no holds), so the explicit reference sees the same signal.
    let input = |t: f64| {
        let s = (2.0 * PI * 0.5 * t).sin();
        (1.5 + s, 0.8 * s)
    };
    let p = plant(Effects::default());
    let x0 = p.rest_state();
    let explicit = reference::rk4(&x0, 0.0, 5.0, 2e-5, input);
    struct Smooth<'a>(&'a Plant);
    impl OdeSystem<8> for Smooth<'_> {
        fn rhs(&self, t: f64, x: &State) -> State {
            let s = (2.0 * PI * 0.5 * t).sin();
            self.0.derivatives(
                x,
                &Inputs {
                    um: 1.5 + s,
                    ut: 0.8 * s,
                },
            )
        }
    }
    let mut atol = SVector::<f64, 8>::repeat(1e-13);
    atol[I_M] = 1e-11;
    atol[I_T] = 1e-11;
    let settings = SolverSettings {
        rtol: 1e-11,
        atol,
        max_step: f64::INFINITY,
        max_steps_per_call: 10_000_000,
    };
    let mut x = x0;
    Rosenbrock::new(settings)
        .unwrap()
        .integrate(&Smooth(&p), 0.0, &mut x, 5.0)
        .unwrap();
    eprintln!(
        "RK4 (h = 20 us) vs Rodas4 (rtol 1e-11) after 5 s: max difference {:.2e}",
        (x - explicit).amax()
    );
    for k in 0..8 {
        let scale = explicit[k].abs().max(1e-3);
        assert!(
            (x[k] - explicit[k]).abs() < 1e-7 * scale,
            "state {k}: {} vs {}",
            x[k],
            explicit[k]
        );
    }
}

#[test]
fn a_ten_millisecond_step_takes_few_internal_steps() {
    // Held sine inputs at 10 ms: each step restarts after an input jump.
    let mut sim = at_rest(Effects::default(), 1e-6);
    let n = 2000;
    for k in 0..n {
        let s = (2.0 * PI * 0.16 * k as f64 * 0.01).sin();
        sim.set_inputs(1.5 * s, 0.0).unwrap();
        sim.step(0.01).unwrap();
    }
    let steps = sim.statistics().steps as f64 / n as f64;
    let rejected = sim.statistics().rejected as f64 / n as f64;
    eprintln!(
        "held 0.16 Hz sine at 10 ms, rtol 1e-6: {steps:.2} internal steps, {rejected:.2} rejections per step"
    );
    assert!(steps < 20.0, "{steps} internal steps per 10 ms");
    // Every step after an input change is taken by the exponential split
    // (src/solver/split.rs), which advances the armature transient a jump
    // starts by its exact exponential and sizes its steps by the slow
    // motion: hardly ever rejected.
    assert!(rejected < 0.5, "{rejected} rejections per 10 ms");
}

#[test]
fn bad_inputs_are_refused_and_change_nothing() {
    let mut sim = at_rest(Effects::default(), 1e-6);
    sim.set_inputs(1.0, 0.5).unwrap();
    sim.step(0.1).unwrap();
    let before = sim.snapshot();
    for (um, ut) in [
        (f64::NAN, 0.0),
        (0.0, f64::INFINITY),
        (f64::NEG_INFINITY, 1.0),
    ] {
        assert!(matches!(
            sim.set_inputs(um, ut),
            Err(SimulationError::Plant(_))
        ));
    }
    for h in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert!(matches!(sim.step(h), Err(SimulationError::InvalidStep(_))));
    }
    for rtol in [0.0, -1e-6, 1.0, f64::NAN, 1e-13] {
        assert!(matches!(
            sim.set_tolerance(rtol),
            Err(SimulationError::InvalidTolerance(_))
        ));
        assert!(matches!(
            Simulation::at_rest(plant(Effects::default()), rtol),
            Err(SimulationError::InvalidTolerance(_))
        ));
    }
    assert_eq!(sim.snapshot(), before);
    let clamped = sim.set_inputs(3.0, -2.6).unwrap();
    assert!(clamped.um && clamped.ut);
    assert_eq!(sim.inputs(), Inputs { um: 2.5, ut: -2.5 });
    let mut x = plant(Effects::default()).rest_state();
    x[H_T] = f64::NAN;
    assert!(Simulation::new(plant(Effects::default()), x, 0.0, 1e-6).is_err());
}

#[test]
fn snapshot_restores_the_same_trajectory_to_the_bit() {
    let mut a = at_rest(Effects::default(), 1e-6);
    a.set_inputs(2.0, -1.0).unwrap();
    a.step(0.37).unwrap();
    // Held over a second step: the integrator has stepped past it.
    a.step(0.01).unwrap();
    let snap = a.snapshot();
    let ahead = snap.ahead.expect("a step past the communication point");
    assert!(ahead.t0 <= a.time() && a.time() <= ahead.t1);
    // A snapshot whose pending step does not contain its time is refused.
    let mut bad = snap;
    bad.ahead = Some(trms::solver::DenseStep {
        t0: a.time() + 1.0,
        t1: a.time() + 2.0,
        ..ahead
    });
    assert!(matches!(
        Simulation::restore(&bad),
        Err(SimulationError::InvalidSnapshot(_))
    ));
    let mut b = Simulation::restore(&snap).unwrap();
    for k in 0..50 {
        let u = (k as f64 * 0.3).sin() * 2.0;
        a.set_inputs(u, -u).unwrap();
        b.set_inputs(u, -u).unwrap();
        a.step(0.01).unwrap();
        b.step(0.01).unwrap();
    }
    assert_eq!(a.state(), b.state());
    assert_eq!(a.time().to_bits(), b.time().to_bits());
}

/// Pitch and yaw every 10 ms for `duration` s of a held schedule: Um, Ut
/// piecewise constant, `schedule` = (from time, Um, Ut), applied at the
/// first communication point of step `h` at or after each time.
fn held_run(
    rtol: f64,
    h: f64,
    duration: f64,
    schedule: &[(f64, f64, f64)],
) -> (Vec<[f64; 2]>, u64) {
    let mut sim = at_rest(Effects::default(), rtol);
    let n = (duration / h).round() as usize;
    let every = (0.01 / h).round() as usize;
    let mut out = Vec::new();
    for k in 0..n {
        let t = k as f64 * h;
        if let Some(&(_, um, ut)) = schedule.iter().rev().find(|(t_on, _, _)| *t_on <= t + 1e-9) {
            sim.set_inputs(um, ut).unwrap();
        }
        if k % every == 0 {
            out.push([sim.state()[THETA], sim.state()[PSI]]);
        }
        sim.step(h).unwrap();
    }
    (out, sim.statistics().steps)
}

fn max_difference(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x[0] - y[0]).abs().max((x[1] - y[1]).abs()))
        .fold(0.0, f64::max)
}

/// The encoders of the 33-220 resolve 2 pi / 4096 = 1.5e-3 rad; a
/// simulation error 15 times below that is invisible in any measurement.
const BELOW_ENCODER_RESOLUTION: f64 = 1e-4;

#[test]
fn held_inputs_are_not_cut_at_communication_points_and_keep_the_tolerance() {
    let step = [(0.0, 1.2, 0.0)];
    let duration = 20.0;
    let (reference, _) = held_run(1e-12, 0.01, duration, &step);
    let (at_10ms, steps_10ms) = held_run(1e-6, 0.01, duration, &step);
    let (at_1ms, steps_1ms) = held_run(1e-6, 0.001, duration, &step);
    let (tight, _) = held_run(1e-8, 0.01, duration, &step);
    let (e10, e1, e_tight) = (
        max_difference(&at_10ms, &reference),
        max_difference(&at_1ms, &reference),
        max_difference(&tight, &reference),
    );
    eprintln!(
        "held 1.2 V step, 20 s: internal steps {steps_10ms} (10 ms) / {steps_1ms} (1 ms); \
         error {e10:.2e} / {e1:.2e} rad at rtol 1e-6, {e_tight:.2e} at 1e-8"
    );
    // The internal steps are the error control's, not the grid's: fewer
    // than communication steps, and nearly the same for both grids.
    assert!((steps_10ms as f64) < 0.5 * duration / 0.01, "{steps_10ms}");
    let spread = (steps_1ms as f64 - steps_10ms as f64).abs();
    assert!(
        spread <= 0.1 * steps_10ms as f64,
        "{steps_1ms} vs {steps_10ms}"
    );
    // The interpolated outputs keep the accuracy the tolerance asks for
    // and follow it (global error over ~6 pendulum periods within 10 rtol).
    assert!(e10 < BELOW_ENCODER_RESOLUTION && e1 < BELOW_ENCODER_RESOLUTION);
    for (e, rtol) in [(e10, 1e-6), (e1, 1e-6), (e_tight, 1e-8)] {
        assert!(e < 10.0 * rtol, "error {e} at rtol {rtol}");
    }
}

#[test]
fn inputs_changing_inside_a_step_past_the_communication_point_keep_the_tolerance() {
    // Changes at 1 ms points that lie inside the integrator's long steps.
    let schedule = [
        (0.0, 1.2, 0.0),
        (2.417, 0.4, 0.8),
        (3.001, -0.7, 0.8),
        (5.5, 1.9, -1.0),
        (7.263, 0.0, 0.0),
    ];
    let duration = 10.0;
    let (reference, _) = held_run(1e-12, 0.001, duration, &schedule);
    let (run, steps) = held_run(1e-6, 0.001, duration, &schedule);
    let (tight, _) = held_run(1e-8, 0.001, duration, &schedule);
    let (e, e_tight) = (
        max_difference(&run, &reference),
        max_difference(&tight, &reference),
    );
    eprintln!("held schedule, 1 ms: {steps} internal steps, error {e:.2e} (rtol 1e-6), {e_tight:.2e} (1e-8)");
    assert!((steps as f64) < 0.5 * duration / 0.001, "{steps}");
    assert!(e < BELOW_ENCODER_RESOLUTION, "{e}");
    for (e, rtol) in [(e, 1e-6), (e_tight, 1e-8)] {
        assert!(e < 10.0 * rtol, "error {e} at rtol {rtol}");
    }
}

/// (pitch, yaw) every 10 ms over 3 s from rest, Um ramped from `start` V
/// at `slope` V/s (set again at every communication point of `h`, as a
/// master passing input derivatives does), Ut = 0.
fn ramp_run(h: f64, rtol: f64, start: f64, slope: f64) -> Vec<[f64; 2]> {
    let mut sim = at_rest(Effects::default(), rtol);
    let n = (3.0 / h).round() as usize;
    let every = (0.01 / h).round() as usize;
    let mut out = Vec::new();
    for k in 0..n {
        let t = k as f64 * h;
        sim.set_input_signal([start + slope * t, 0.0], [slope, 0.0])
            .unwrap();
        sim.step(h).unwrap();
        if (k + 1) % every == 0 {
            out.push([sim.state()[THETA], sim.state()[PSI]]);
        }
    }
    out
}

/// A ramp that reaches the amplifiers' 2.5 V limit inside a 10 ms step
/// (a kink of the clamped command: its slope drops to zero there) keeps
/// the tolerance: the step's error control rejects and shortens the
/// attempts that straddle the kink, so no cut of the step at the limit
/// is needed. Against a fine-step reference (0.1 ms steps, rtol 1e-10,
/// whose steps end within 1e-18 s of the kink), the kink inside the
/// step (2.3 V + 40 V/s: 5 ms) is as close as the kink on a step's end
/// (2.3 V + 20 V/s: 10 ms) and as the tolerance (measured 2.6e-7 and
/// 2.0e-7 rad at rtol 1e-6, 2.1e-9 and 2.0e-9 at 1e-10); also a steep
/// ramp from inside the range (0.5 V + 400 V/s: 5 ms).
#[test]
fn a_ramp_crossing_the_command_limit_inside_a_step_keeps_the_tolerance() {
    for (start, slope) in [(2.3, 40.0), (2.3, 20.0), (-2.3, -40.0), (0.5, 400.0)] {
        let reference = ramp_run(1e-4, 1e-10, start, slope);
        for (rtol, bound) in [(1e-6, 1e-6), (1e-10, 1e-8)] {
            let error = max_difference(&ramp_run(0.01, rtol, start, slope), &reference);
            assert!(
                error < bound,
                "{start} V + {slope} V/s at rtol {rtol}: {error:e} rad"
            );
        }
    }
}
