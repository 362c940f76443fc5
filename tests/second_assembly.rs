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
            thrust_axis: 0,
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
