//! The full TRMS of the seed paper (rigid bodies, CTFs, EATFs, pads,
//! motors, rotors: `bond_graph::trms`) against the reduced model
//! (`plant`), its energy balance, and its exact Jacobian.

use nalgebra::{SMatrix, SVector};
use trms::bond_graph::trms::{FullSimulation, FullState, FullTrms, PadValues, FULL_STATES};
use trms::plant::{Effects, Parameters, Plant};
use trms::simulation::Simulation;
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings};

fn full(pads: PadValues) -> FullTrms {
    FullTrms::new(&Parameters::default(), Effects::default(), pads).unwrap()
}

/// Runs both models from rest with the commands `u(t)` sampled and held
/// at 10 ms steps for `duration` s; returns the largest pitch and yaw gaps.
fn gap(pads: PadValues, duration: f64, u: impl Fn(f64) -> [f64; 2]) -> (f64, f64) {
    let h = 0.01;
    let plant = Plant::new(Parameters::default(), Effects::default()).unwrap();
    let mut reduced = Simulation::at_rest(plant, 1e-8).unwrap();
    let mut fullsim = FullSimulation::at_rest(full(pads), 1e-8).unwrap();
    let (mut dp, mut dy) = (0.0_f64, 0.0_f64);
    let steps = (duration / h).round() as usize;
    for k in 0..steps {
        let [um, ut] = u(k as f64 * h);
        reduced.set_inputs(um, ut).unwrap();
        fullsim.set_inputs(um, ut);
        reduced.step(h).unwrap();
        fullsim.step(h).unwrap();
        let (a, b) = (reduced.outputs(), fullsim.outputs());
        dp = dp.max((a.pitch - b.pitch).abs());
        dy = dy.max((a.yaw - b.yaw).abs());
    }
    (dp, dy)
}

#[test]
fn assembly_has_the_expected_states_and_integral_causality() {
    let m = full(PadValues::default());
    let eq = m.equations();
    assert_eq!(eq.states().len(), FULL_STATES);
    // Every storage element in integral causality and no arbitrary
    // choice: the pads make every state independent.
    assert!(
        eq.causality().arbitrary.is_empty(),
        "{:?}",
        eq.causality().arbitrary
    );
}

/// A generic state: rest, plus motion in every momentum and rotor, and
/// off-rest angles and pad deflections.
fn generic_state(m: &FullTrms) -> FullState {
    let mut x = m.state_at_rest(-0.3, 0.4);
    for (i, s) in m.equations().states().iter().enumerate() {
        let k = i as f64;
        if s.inertial {
            x[i] += 1e-3 * (1.0 + (k * 0.37).sin());
        } else if s.name.ends_with(".C") {
            x[i] += 1e-6 * (k * 0.91).cos();
        }
    }
    let st = |n: &str| m.equations().state_index(n).unwrap();
    x[st("main_rotor.J")] = 2.54e-4 * 150.0;
    x[st("tail_rotor.J")] = -3.39e-5 * 80.0;
    x[st("main_motor.La")] = 0.86e-3 * 0.6;
    x[st("beam.theta")] += 0.01;
    x
}

fn rates(m: &FullTrms, x: &FullState, u: [f64; 2]) -> Vec<f64> {
    let eq = m.equations();
    let mut ws = eq.workspace();
    let mut dx = vec![0.0; FULL_STATES];
    eq.rates(x.as_slice(), &u, &mut ws, &mut dx);
    dx
}

#[test]
fn exact_jacobian_matches_central_differences() {
    let m = full(PadValues::default());
    let eq = m.equations();
    let x = generic_state(&m);
    let u = [1.1, -0.7];
    let n = FULL_STATES;
    let mut ws = eq.workspace();
    let (mut dx, mut jx, mut ju) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; 2 * n]);
    eq.jacobian(x.as_slice(), &u, &mut ws, &mut dx, &mut jx, &mut ju);
    assert_eq!(dx, rates(&m, &x, u));
    let mut worst = 0.0_f64;
    for j in 0..n + 2 {
        let (mut xp, mut xm, mut up, mut um) = (x, x, u, u);
        let v = if j < n { x[j] } else { u[j - n] };
        let h = 1e-7 * (1e-3 + v.abs());
        if j < n {
            xp[j] += h;
            xm[j] -= h;
        } else {
            up[j - n] += h;
            um[j - n] -= h;
        }
        let (fp, fm) = (rates(&m, &xp, up), rates(&m, &xm, um));
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let an = if j < n {
                jx[i * n + j]
            } else {
                ju[i * 2 + j - n]
            };
            let scale = (0..n).map(|k| jx[i * n + k].abs()).fold(1.0, f64::max);
            let err = (an - fd).abs() / scale;
            worst = worst.max(err);
            assert!(
                err < 1e-6,
                "d f{i} ({}) / d {j}: {an} vs {fd}",
                eq.states()[i].name
            );
        }
    }
    println!("worst relative Jacobian difference {worst:.2e}");
}

#[test]
fn junction_structure_conserves_power_at_any_state() {
    // dH/dt along the flow equals the sources' power minus the
    // dissipation, instant by instant (the junctions, TFs, GYs and the
    // Euler junction structure store and lose nothing).
    let m = full(PadValues::default());
    let eq = m.equations();
    let x = generic_state(&m);
    let u = [2.0, 1.5];
    let dx = FullState::from_column_slice(&rates(&m, &x, u));
    let mut ws = eq.workspace();
    eq.evaluate(x.as_slice(), &u, &mut ws);
    let audit = eq.power_audit(&ws);
    let eps = 1e-7;
    let h = |y: FullState| eq.stored_energy(y.as_slice()).unwrap();
    let dh = (h(x + dx * eps) - h(x - dx * eps)) / (2.0 * eps);
    let net = audit.supplied - audit.dissipated;
    assert!(
        (dh - net).abs() < 1e-7 * audit.throughput,
        "dH/dt {dh} vs supplied - dissipated {net} (throughput {})",
        audit.throughput
    );
}

/// The full model with three integrals appended: supplied energy,
/// dissipated energy, throughput.
struct Audited<'a> {
    model: &'a FullTrms,
    u: [f64; 2],
}

const AUDITED: usize = FULL_STATES + 3;

impl OdeSystem<AUDITED> for Audited<'_> {
    fn rhs(&self, _t: f64, y: &SVector<f64, AUDITED>) -> SVector<f64, AUDITED> {
        let eq = self.model.equations();
        let mut ws = eq.workspace();
        let mut d = SVector::<f64, AUDITED>::zeros();
        eq.rates(
            &y.as_slice()[..FULL_STATES],
            &self.u,
            &mut ws,
            &mut d.as_mut_slice()[..FULL_STATES],
        );
        let a = eq.power_audit(&ws);
        d[FULL_STATES] = a.supplied;
        d[FULL_STATES + 1] = a.dissipated;
        d[FULL_STATES + 2] = a.throughput;
        d
    }
    /// The exact Jacobian: the model's, and the audit rows from the bond
    /// gradients (the audit integrals feed nothing back).
    fn jacobian(
        &self,
        _t: f64,
        y: &SVector<f64, AUDITED>,
        _fy: &SVector<f64, AUDITED>,
    ) -> SMatrix<f64, AUDITED, AUDITED> {
        let eq = self.model.equations();
        let n = FULL_STATES;
        let mut ws = eq.workspace();
        let (mut dx, mut jx, mut ju) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; 2 * n]);
        eq.jacobian(
            &y.as_slice()[..n],
            &self.u,
            &mut ws,
            &mut dx,
            &mut jx,
            &mut ju,
        );
        let audit = eq.power_audit_gradient(&ws);
        let mut j = SMatrix::<f64, AUDITED, AUDITED>::zeros();
        for r in 0..n {
            for c in 0..n {
                j[(r, c)] = jx[r * n + c];
            }
        }
        for (k, g) in audit.iter().enumerate() {
            for c in 0..n {
                j[(n + k, c)] = g[c];
            }
        }
        j
    }

    fn time_derivative(
        &self,
        _t: f64,
        _x: &SVector<f64, AUDITED>,
        _fx: &SVector<f64, AUDITED>,
    ) -> SVector<f64, AUDITED> {
        SVector::zeros()
    }
}

#[test]
fn energy_balance_closes_over_60_s_of_sines() {
    if cfg!(debug_assertions) {
        eprintln!("skipped in debug builds (minutes); run with --release");
        return;
    }
    let m = full(PadValues::default());
    let eq = m.equations();
    let mut atol = SVector::<f64, AUDITED>::repeat(1e-8);
    atol.as_mut_slice()[..FULL_STATES].copy_from_slice(m.absolute_tolerances(1e-8).as_slice());
    let mut solver = Rosenbrock::<AUDITED>::new(SolverSettings {
        rtol: 1e-8,
        atol,
        ..SolverSettings::default()
    })
    .unwrap();
    let mut y = SVector::<f64, AUDITED>::zeros();
    y.as_mut_slice()[..FULL_STATES].copy_from_slice(m.rest_state().as_slice());
    let h0 = eq.stored_energy(&y.as_slice()[..FULL_STATES]).unwrap();
    let dt = 0.01;
    for k in 0..6000 {
        let t = k as f64 * dt;
        let w = 2.0 * std::f64::consts::PI;
        let u = [1.5 * (w * 0.16 * t).sin() + 0.5, 1.0 * (w * 0.08 * t).sin()];
        solver
            .integrate(&Audited { model: &m, u }, t, &mut y, t + dt)
            .unwrap();
    }
    let h1 = eq.stored_energy(&y.as_slice()[..FULL_STATES]).unwrap();
    let (supplied, dissipated, throughput) =
        (y[FULL_STATES], y[FULL_STATES + 1], y[FULL_STATES + 2]);
    let residual = (h1 - h0) - (supplied - dissipated);
    println!("dH {:.6e} J, supplied {supplied:.6e}, dissipated {dissipated:.6e}, residual/throughput {:.2e}", h1 - h0, residual / throughput);
    assert!(
        residual.abs() <= 1e-6 * throughput,
        "residual {residual} of throughput {throughput}"
    );
}

fn sine(amplitude: f64, frequency: f64, t: f64) -> f64 {
    amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin()
}

/// The step cases of the FMU tests (tests/python/test_step_responses.py)
/// and the first two sine cases of tests/python/test_sine_cases.py, with
/// their durations.
type Case = (&'static str, f64, fn(f64) -> [f64; 2]);
const CASES: [Case; 4] = [
    ("step Um = 1.2 V, 60 s", 60.0, |_| [1.2, 0.0]),
    ("step Ut = 1.0 V, 60 s", 60.0, |_| [0.0, 1.0]),
    ("sine Um 1.5 V 0.16 Hz, 100 s", 100.0, |t| {
        [sine(1.5, 0.16, t), 0.0]
    }),
    ("sine Ut 0.6 V 0.08 Hz, 150 s", 150.0, |t| {
        [0.0, sine(0.6, 0.08, t)]
    }),
];

#[test]
fn full_and_reduced_agree_better_as_the_pads_stiffen() {
    if cfg!(debug_assertions) {
        eprintln!("skipped in debug builds (minutes); run with --release");
        return;
    }
    println!("| case | pads | max pitch gap (rad) | max yaw gap (rad) |");
    println!("| --- | --- | --- | --- |");
    for (name, duration, u) in CASES {
        let mut gaps = Vec::new();
        for factor in [1.0, 10.0, 100.0] {
            let g = gap(PadValues::default().scaled(factor), duration, u);
            println!("| {name} | seed x {factor} | {:.2e} | {:.2e} |", g.0, g.1);
            gaps.push(g);
        }
        // The gap is the pads' compliance: it falls like 1/stiffness.
        for w in gaps.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!(b.0 < a.0 / 5.0 && b.1 < a.1 / 5.0, "{name}: {a:?} -> {b:?}");
        }
        // With pads 100 times the seed's, the models agree to 1e-4 rad.
        assert!(
            gaps[2].0 < 1e-4 && gaps[2].1 < 1e-4,
            "{name}: {:?}",
            gaps[2]
        );
    }
}
