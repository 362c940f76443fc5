//! The full TRMS of the bond-graph paper (rigid bodies, CTFs, EATFs, pads,
//! motors, rotors: `bond_graph::trms`) against the reduced model
//! (`plant`), its energy balance, and its exact Jacobian; and a second
//! assembly of the same fragments (module `second_assembly`).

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
    gap_with(Effects::default(), pads, duration, u)
}

/// [`gap`] with the effects `effects` in both models.
fn gap_with(
    effects: Effects,
    pads: PadValues,
    duration: f64,
    u: impl Fn(f64) -> [f64; 2],
) -> (f64, f64) {
    let h = 0.01;
    let plant = Plant::new(Parameters::default(), effects).unwrap();
    let mut reduced = Simulation::at_rest(plant, 1e-8).unwrap();
    let model = FullTrms::new(&Parameters::default(), effects, pads).unwrap();
    let mut fullsim = FullSimulation::at_rest(model, 1e-8).unwrap();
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
fn effect_switches_act_alike_in_both_models() {
    // Each switch that changes the structure of the graph (quasi-static
    // armature, rotors decoupled, no drag, no cable, Coulomb friction on),
    // with stiff pads: both models follow the same trajectory.
    use trms::plant::Effect;
    for (e, on) in [
        (Effect::ArmatureInductance, false),
        (Effect::ReactionTorque, false),
        (Effect::RotorDrag, false),
        (Effect::CableStiffness, false),
        (Effect::YawCoulombFriction, true),
        (Effect::PitchCoulombFriction, true),
    ] {
        let effects = Effects::default().with(e, on);
        let g = gap_with(effects, PadValues::default().scaled(100.0), 5.0, |t| {
            [1.0 + 0.5 * sine(1.0, 0.5, t), 0.8]
        });
        assert!(g.0 < 1e-4 && g.1 < 1e-4, "{e:?} = {on}: {g:?}");
    }
}

#[test]
fn bad_pad_values_are_refused_by_name() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let pads = PadValues {
            rotational_damping: bad,
            ..PadValues::default()
        };
        let err = FullTrms::new(&Parameters::default(), Effects::default(), pads)
            .err()
            .unwrap();
        assert!(err.to_string().contains("Rp_rotational"), "{err}");
    }
}

#[test]
fn every_effect_combination_keeps_the_state_count() {
    use trms::plant::Effect;
    for e in Effect::ALL {
        for on in [false, true] {
            let effects = Effects::default().with(e, on);
            let m = FullTrms::new(&Parameters::default(), effects, PadValues::default()).unwrap();
            assert_eq!(m.equations().states().len(), FULL_STATES, "{e:?} {on}");
        }
    }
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
    // The integrator's paths: the rates without the copies and dead
    // instructions, and the sparse entries of the same Jacobian (each
    // once; all others zero).
    let mut fast = vec![0.0; n];
    eq.rates_only(x.as_slice(), &u, &mut ws, &mut fast);
    assert_eq!(fast, dx);
    let mut seen = vec![0.0; n * (n + 2)];
    let mut count = 0;
    eq.jacobian_entries(x.as_slice(), &u, &mut ws, |i, j, g| {
        assert_eq!(seen[i * (n + 2) + j], 0.0, "({i}, {j}) twice");
        seen[i * (n + 2) + j] = g;
        count += 1;
    });
    for i in 0..n {
        for j in 0..n + 2 {
            let dense = if j < n {
                jx[i * n + j]
            } else {
                ju[i * 2 + j - n]
            };
            assert_eq!(seen[i * (n + 2) + j], dense, "({i}, {j})");
        }
    }
    println!("{count} structural nonzeros of [df/dx df/du]");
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
            println!("| {name} | paper x {factor} | {:.2e} | {:.2e} |", g.0, g.1);
            gaps.push(g);
        }
        // The gap is the pads' compliance: it falls like 1/stiffness.
        for w in gaps.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!(b.0 < a.0 / 5.0 && b.1 < a.1 / 5.0, "{name}: {a:?} -> {b:?}");
        }
        // With pads 100 times the bond-graph paper's, the models agree to 1e-4 rad.
        assert!(
            gaps[2].0 < 1e-4 && gaps[2].1 < 1e-4,
            "{name}: {:?}",
            gaps[2]
        );
    }
}

mod second_assembly {
    //! A second assembly of the same fragments that is not the TRMS: a
    //! one-rotor pendulum. A rigid arm hangs from a pivot held by three
    //! translational pads to the ground and two rotational pads (a hinge
    //! about the body y axis); a DC motor at constant voltage spins a rotor at
    //! the arm's tip about the body x axis, whose thrust along +x lifts the
    //! arm. Known answers, derived here without the graph: the rotor's steady
    //! speed from the motor's torque balance, the arm's equilibrium angle from
    //! the moment balance about the pivot, and the small-oscillation
    //! frequency of the hanging arm.

    use nalgebra::SVector;
    use trms::bond_graph::fragments::{self, RotorSpec};
    use trms::bond_graph::law::SignedSquare;
    use trms::bond_graph::{BondGraph, Equations, Expr, GraphOde, Kind, Resistance};
    use trms::solver::{Rosenbrock, SolverSettings};

    const M: f64 = 0.3; // arm + motor + rotor mass, kg
    const A: f64 = 0.2; // pivot to centre of mass, m
    const L: f64 = 0.3; // pivot to rotor, m
    const J: [f64; 3] = [0.002, 0.002, 0.0005]; // about the centre of mass
    const G: f64 = 9.81;
    const V: f64 = 6.0;
    const RA: f64 = 8.0;
    const LA: f64 = 0.86e-3;
    const KA: f64 = 0.0202;
    const JR: f64 = 2.5e-4; // rotor spin inertia
    const CT: f64 = 1.2e-5; // thrust coefficient
    const CD: f64 = 2.4e-7; // drag coefficient
    const BR: f64 = 3.8e-5; // bearing friction
    const DAMPING: f64 = 0.05; // N m s/rad on the swing angle
    const KP: f64 = 1e5; // translational pads
    const RP: f64 = 1.0;
    const KPR: f64 = 1e3; // the hinge's rotational pads
    const RPR: f64 = 0.1;
    const STATES: usize = 16;

    fn pendulum(voltage: f64) -> Equations {
        let mut g = BondGraph::new();
        let obs = fragments::observer;
        let arm = fragments::rigid_body(
            &mut g,
            "arm",
            M,
            [[J[0], 0.0, 0.0], [0.0, J[1], 0.0], [0.0, 0.0, J[2]]],
            [obs(), obs(), obs()],
        )
        .unwrap();
        g.add("swing_damper", Kind::R(Resistance::Linear(DAMPING)))
            .unwrap();
        g.connect(&arm.rate[1], "swing_damper").unwrap();
        let angles = arm.angle_args();
        let cg = fragments::ctf_rows(&mut g, "arm.ctf_G", &arm.v, &angles, false, &[2]).unwrap();
        fragments::gravity(&mut g, "arm.mg", &cg[0], M * G).unwrap();
        let pivot = fragments::point(&mut g, &arm, "pivot", [0.0, 0.0, A]).unwrap();
        let pivot_i = fragments::ctf(&mut g, "arm.ctf_p", &pivot, &angles, false).unwrap();
        for (k, j) in pivot_i.iter().enumerate() {
            fragments::pad(&mut g, &format!("pivot{k}"), j, None, KP, RP).unwrap();
        }
        // The hinge: rotation locked about body x and z.
        for k in [0, 2] {
            fragments::pad(&mut g, &format!("hinge{k}"), &arm.w[k], None, KPR, RPR).unwrap();
        }
        let tip = fragments::point(&mut g, &arm, "tip", [0.0, 0.0, -(L - A)]).unwrap();
        let rotor = fragments::rotor(
            &mut g,
            "rotor",
            &arm,
            &tip[0],
            RotorSpec {
                axis: 0,
                spin_inertia: JR,
                thrust: SignedSquare {
                    positive: CT,
                    negative: CT,
                },
                thrust_sign: 1.0,
                drag: Some(CD),
                bearing: BR,
                coupled: true,
            },
        )
        .unwrap();
        fragments::dc_motor(
            &mut g,
            "motor",
            Expr::constant(voltage),
            RA,
            Some(LA),
            KA,
            &rotor.shaft,
        )
        .unwrap();
        Equations::new(g).unwrap()
    }

    fn settle(eq: &Equations, duration: f64) -> SVector<f64, STATES> {
        let mut x = SVector::<f64, STATES>::zeros();
        // Hanging, pads at their static load (the pivot carries the weight).
        x[eq.state_index("pivot2.C").unwrap()] = -M * G / KP;
        let mut atol = SVector::<f64, STATES>::repeat(1e-8);
        for (i, s) in eq.states().iter().enumerate() {
            if s.name.ends_with(".C") {
                atol[i] = 1e-8 / if s.name.starts_with("pivot") { KP } else { KPR };
            }
        }
        let mut solver = Rosenbrock::<STATES>::new(SolverSettings {
            rtol: 1e-8,
            atol,
            ..SolverSettings::default()
        })
        .unwrap();
        let ode = GraphOde::<STATES>::new(eq, &[], eq.workspace());
        solver.integrate(&ode, 0.0, &mut x, duration).unwrap();
        x
    }

    #[test]
    fn one_rotor_pendulum_settles_at_the_moment_balance() {
        let eq = pendulum(V);
        assert_eq!(eq.states().len(), STATES);
        assert!(eq.causality().arbitrary.is_empty());
        let x = settle(&eq, 40.0);
        // Rotor: Ka (V - Ka W)/Ra = b W + Cd W^2 (the arm at rest, w = W).
        let (a, b, c) = (CD, BR + KA * KA / RA, -KA * V / RA);
        let w = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
        let spin = x[eq.state_index("rotor.J").unwrap()] / JR;
        assert!((spin - w).abs() < 1e-6 * w, "spin {spin} vs {w}");
        // Arm: M g A sin(alpha) = L T, thrust T = Ct W^2; the arm swings to
        // pitch -alpha (tip towards +x).
        let alpha = (L * CT * w * w / (M * G * A)).asin();
        let pitch = x[eq.state_index("arm.theta").unwrap()];
        // Pads deflect by the order of (load / stiffness): 1e-5 rad here.
        assert!((pitch + alpha).abs() < 2e-5, "pitch {pitch} vs {}", -alpha);
        // The hinge holds the roll (motor reaction about x) to a small angle.
        let roll = x[eq.state_index("arm.phi").unwrap()];
        assert!(roll.abs() < 1e-4, "roll {roll}");
    }

    #[test]
    fn hanging_arm_swings_at_the_pendulum_frequency() {
        // No voltage; start displaced by 0.05 rad; the swing's zero crossings
        // give the damped frequency sqrt(w0^2 - (c/2J)^2), w0^2 = M g A / Jp.
        let eq = pendulum(0.0);
        let th = eq.state_index("arm.theta").unwrap();
        let mut x = SVector::<f64, STATES>::zeros();
        x[th] = 0.05;
        x[eq.state_index("pivot2.C").unwrap()] = -M * G / KP;
        let mut solver = Rosenbrock::<STATES>::new(SolverSettings {
            rtol: 1e-9,
            atol: SVector::repeat(1e-12),
            ..SolverSettings::default()
        })
        .unwrap();
        let ode = GraphOde::<STATES>::new(&eq, &[], eq.workspace());
        let (dt, mut t, mut prev) = (1e-3, 0.0, x[th]);
        let mut crossings = Vec::new();
        while t < 6.0 {
            solver.integrate(&ode, t, &mut x, t + dt).unwrap();
            t += dt;
            if prev > 0.0 && x[th] <= 0.0 || prev < 0.0 && x[th] >= 0.0 {
                crossings.push(t - dt * x[th] / (x[th] - prev));
            }
            prev = x[th];
        }
        let jp = J[1] + M * A * A;
        let w0 = (M * G * A / jp).sqrt();
        let wd = (w0 * w0 - (DAMPING / (2.0 * jp)).powi(2)).sqrt();
        let n = crossings.len() - 1;
        let half_period = (crossings[n] - crossings[0]) / n as f64;
        let measured = std::f64::consts::PI / half_period;
        // Small-angle theory: the 0.05 rad amplitude lowers the frequency by
        // about amplitude^2/16 = 1.6e-4 (relative), the pads by less.
        assert!(
            (measured - wd).abs() < 1e-3 * wd,
            "swing {measured} rad/s vs {wd}"
        );
    }
}

/// The largest pitch or yaw difference from `reference` (one row per
/// communication point) when `sim` is driven by `u`, held over each
/// communication step of `h`.
fn worst_angle_error(
    sim: &mut FullSimulation,
    u: &[[f64; 2]],
    reference: &[[f64; 2]],
    h: f64,
) -> f64 {
    let mut worst: f64 = 0.0;
    for (uk, rk) in u.iter().zip(reference) {
        sim.set_inputs(uk[0], uk[1]);
        sim.step(h).unwrap();
        let [pitch, yaw] = sim.model().angles(sim.state());
        worst = worst.max((pitch - rk[0]).abs()).max((yaw - rk[1]).abs());
    }
    worst
}

/// The reference of the full model's stepping tests: Rodas4 at rtol and
/// every atol 1e-10 with the dense partial-pivoting LU (no sparsity given),
/// landing exactly on every communication point, inputs held over each.
fn full_reference(model: &FullTrms, u: &[[f64; 2]], h: f64) -> Vec<[f64; 2]> {
    let eq = model.equations();
    let mut solver = Rosenbrock::<FULL_STATES>::new(SolverSettings {
        rtol: 1e-10,
        atol: SVector::repeat(1e-10),
        max_step: f64::INFINITY,
        max_steps_per_call: 1_000_000,
    })
    .unwrap();
    let mut x = model.rest_state();
    let mut out = Vec::new();
    let mut ws = eq.workspace();
    for (k, uk) in u.iter().enumerate() {
        let ode = trms::bond_graph::GraphOde::<FULL_STATES>::new(eq, uk, ws);
        let t = k as f64 * h;
        solver.integrate(&ode, t, &mut x, t + h).unwrap();
        ws = ode.into_workspace();
        out.push(model.angles(&x));
    }
    out
}

/// Held inputs (a 1.2 V step on the main motor, then 0.6 V from 2 s and
/// the tail at 1 V from 3 s, 10 ms communication steps for 5 s): the full
/// simulation steps past the communication points (fewer internal steps
/// than communication steps) and re-lands at each input change, and its
/// pitch and yaw stay within 1e-5 rad of the tight reference, the bound
/// the closed-loop tests hold the reduced model to (measured: 4.4e-6 rad
/// with 320 internal steps, Rodas4's past the points and the W-method's
/// landings after the three input changes; landing on every point
/// instead, 1.1e-7 rad with 622: the steps past the points grow to about
/// 30 ms, where the pads' force tolerance of 1e-4 N lets the error grow).
#[test]
fn held_inputs_step_past_communication_points_within_the_tolerance() {
    let model = full(PadValues::default());
    let h = 0.01;
    let u: Vec<[f64; 2]> = (0..500)
        .map(|k| {
            let t = k as f64 * h;
            [
                if t < 2.0 { 1.2 } else { 0.6 },
                if t < 3.0 { 0.0 } else { 1.0 },
            ]
        })
        .collect();
    let reference = full_reference(&model, &u, h);
    let mut sim = FullSimulation::at_rest(model, 1e-6).unwrap();
    let worst = worst_angle_error(&mut sim, &u, &reference, h);
    let steps = sim.statistics().steps;
    assert!(
        steps < 400,
        "{steps} internal steps for 500 communication steps"
    );
    assert!(worst < 1e-5, "pitch/yaw off the reference by {worst:e} rad");
}

/// Inputs that change at every communication point (a 1 Hz 2.5 V sine held
/// per 10 ms step, 2 s): every step lands exactly (two ROS34PW2 steps per
/// point, its Jacobian kept over 20 steps), and pitch and yaw stay within
/// 1e-6 rad of the tight reference (measured: 4.2e-7 rad; in one 10 ms
/// step per point it was 2.1e-6, see `CHANGING_INPUT_MAX_STEP`).
#[test]
fn changing_inputs_land_exactly_within_the_tolerance() {
    let model = full(PadValues::default());
    let h = 0.01;
    let u: Vec<[f64; 2]> = (0..200)
        .map(|k| [2.5 * (2.0 * std::f64::consts::PI * k as f64 * h).sin(); 2])
        .collect();
    let reference = full_reference(&model, &u, h);
    let mut sim = FullSimulation::at_rest(model, 1e-6).unwrap();
    let worst = worst_angle_error(&mut sim, &u, &reference, h);
    assert!(worst < 1e-6, "pitch/yaw off the reference by {worst:e} rad");
}

/// The lookahead (the internal step past now and the input-change flag)
/// restored into a second simulation at the same state, time and inputs
/// continues bit for bit; a lookahead whose step does not contain the
/// current time is refused.
#[test]
fn restored_lookahead_continues_bit_for_bit() {
    let h = 0.01;
    let mut a = FullSimulation::at_rest(full(PadValues::default()), 1e-6).unwrap();
    a.set_inputs(1.2, 0.0);
    for _ in 0..37 {
        a.step(h).unwrap();
    }
    assert!(
        a.lookahead().ahead.is_some(),
        "held inputs keep a step ahead"
    );
    let mut b =
        FullSimulation::new(full(PadValues::default()), *a.state(), a.time(), 1e-6).unwrap();
    b.set_inputs(1.2, 0.0);
    b.set_memory(a.memory());
    b.set_lookahead(a.lookahead()).unwrap();
    for _ in 0..50 {
        a.step(h).unwrap();
        b.step(h).unwrap();
        assert_eq!(a.state(), b.state());
    }
    let mut stale = a.lookahead();
    if let Some(s) = stale.ahead.as_mut() {
        s.t0 += 1.0;
        s.t1 += 1.0;
    }
    assert!(b.set_lookahead(stale).is_err());
}

/// Ramped inputs (`FullSimulation::set_input_signal`, what
/// fmi2SetRealInputDerivatives gives with `model = full`) over 10 ms
/// steps against a fine-step reference: the ramp's commands sampled at the
/// midpoints of 25 us steps and held (the midpoint rule: its error is of
/// second order in the fine step). Um ramps at 6 V/s from 1.5 V into the
/// amplifier's 2.5 V limit at t = 1/6 s (the clamp's kink inside a step),
/// Ut at -2 V/s from 0, for 0.2 s. Measured: every output within 1.3e-6
/// of the reference (relative; omega_main 2.1e-5 rad/s of 28), against
/// 1e-3 to 5e-2 for the same commands held over each 10 ms step (the
/// co-simulation default the ramp replaces).
#[test]
fn ramped_inputs_match_a_fine_step_reference() {
    use trms::plant::Inputs;
    use trms::simulation::InputSignal;
    let model = full(PadValues::default());
    let rtol = 1e-8;
    let signal = InputSignal {
        value: Inputs { um: 1.5, ut: 0.0 },
        slope: [6.0, -2.0],
        t_ref: 0.0,
    };
    let (h, steps) = (0.01, 20);
    let observe = |sim: &mut FullSimulation| {
        let o = sim.outputs();
        [
            o.pitch,
            o.yaw,
            o.omega[0],
            o.omega[1],
            o.current[0],
            o.current[1],
        ]
    };
    let mut ramp = FullSimulation::at_rest(model.clone(), rtol).unwrap();
    ramp.set_input_signal(signal);
    let mut held = FullSimulation::at_rest(model.clone(), rtol).unwrap();
    for k in 0..steps {
        ramp.step(h).unwrap();
        let u = signal.at(k as f64 * h);
        held.set_inputs(u.um, u.ut);
        held.step(h).unwrap();
    }
    let fine_h = 2.5e-5;
    let mut fine = FullSimulation::at_rest(model, rtol).unwrap();
    for k in 0..(steps * 400) {
        let u = signal.at((k as f64 + 0.5) * fine_h);
        fine.set_inputs(u.um, u.ut);
        fine.step(fine_h).unwrap();
    }
    assert!((ramp.time() - fine.time()).abs() < 1e-12);
    let [um, ut] = ramp.inputs();
    assert!(
        um == 2.5 && (ut + 0.4).abs() < 1e-12,
        "clamped Um, ramped Ut at 0.2 s"
    );
    let (r, f, d) = (observe(&mut ramp), observe(&mut fine), observe(&mut held));
    let names = [
        "pitch",
        "yaw",
        "omega_main",
        "omega_tail",
        "i_main",
        "i_tail",
    ];
    for k in 0..6 {
        let scale = f[k].abs().max(1e-3);
        let (ramp_error, held_error) = ((r[k] - f[k]).abs(), (d[k] - f[k]).abs());
        assert!(
            ramp_error < 1e-5 * scale,
            "{}: ramp {} against the reference {}",
            names[k],
            r[k],
            f[k]
        );
        assert!(
            ramp_error < 0.01 * held_error,
            "{}: ramp error {ramp_error:e}, held error {held_error:e}",
            names[k]
        );
    }
}
