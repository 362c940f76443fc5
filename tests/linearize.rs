//! Trim and linearization against expectations derived independently:
//! the algebraic steady state and the Jacobian of the test suite's own
//! transcription of docs/model.md (tests/reference), docs/model.md's sanity figures,
//! central differences of the nonlinear plant, and a small-signal run of
//! the nonlinear simulation.

mod reference;

use nalgebra::{DMatrix, DVector};
use trms::plant::{index::*, Effect, Effects, Inputs, Parameters, Plant, State, STATES};
use trms::simulation::Simulation;
use trms_tools::linearize::modes::modes;
use trms_tools::linearize::{export, linearize, trim, LinearizeError, OperatingPoint, TrimTarget};

fn plant(effects: Effects) -> Plant {
    Plant::new(Parameters::default(), effects).unwrap()
}

fn commands(um: f64, ut: f64) -> OperatingPoint {
    trim(&plant(Effects::default()), TrimTarget::Commands { um, ut }).unwrap()
}

#[test]
fn trimmed_points_are_fixed_points_with_model_md_figures() {
    let p = plant(Effects::default());
    for (um, ut) in [(1.2, 0.0), (0.0, 1.0), (0.8, -0.6), (-1.0, 0.5)] {
        let point = commands(um, ut);
        let rates = p.derivatives(&point.state, &point.inputs);
        assert!(rates.amax() < 1e-10, "{um} {ut}: rates {}", rates.amax());
        // The independent algebraic steady state (bisection on the page's
        // equations).
        let [theta, psi, wm, wt, im, it] = reference::steady_state(um, ut);
        let o = p.outputs(&point.state, &point.inputs);
        assert!((point.state[THETA] - theta).abs() < 1e-9, "pitch {um} {ut}");
        assert!((point.state[PSI] - psi).abs() < 1e-9, "yaw {um} {ut}");
        assert!((o.omega_main - wm).abs() < 1e-6 && (o.omega_tail - wt).abs() < 1e-6);
        assert!((o.i_main - im).abs() < 1e-9 && (o.i_tail - it).abs() < 1e-9);
    }
    // docs/model.md section 5 (as the issue states them).
    let main = commands(1.2, 0.0);
    assert!((main.state[THETA] - -0.2975).abs() < 1e-4);
    assert!((main.state[PSI] - -0.203).abs() < 1e-3);
    assert!((commands(0.0, 1.0).state[PSI] - 1.589).abs() < 1e-3);
}

#[test]
fn trim_by_angles_recovers_the_commands() {
    let p = plant(Effects::default());
    for (um, ut) in [(1.2, 0.0), (0.7, 1.3), (-0.9, -0.4)] {
        let by_commands = commands(um, ut);
        let target = TrimTarget::Angles {
            pitch: by_commands.state[THETA],
            yaw: by_commands.state[PSI],
        };
        let by_angles = trim(&p, target).unwrap();
        // A rotor at rest is the exception: its thrust C w|w| has zero
        // slope there, so the rounding of the target angles (1e-17 N m)
        // becomes sqrt(1e-17 / C) = 1e-6 rad/s of rotor speed, 1e-7 V.
        let tol = |u: f64| if u == 0.0 { 1e-6 } else { 1e-8 };
        assert!(
            (by_angles.inputs.um - um).abs() < tol(um),
            "{:?}",
            by_angles.inputs
        );
        assert!(
            (by_angles.inputs.ut - ut).abs() < tol(ut),
            "{:?}",
            by_angles.inputs
        );
        assert!(p.derivatives(&by_angles.state, &by_angles.inputs).amax() < 1e-10);
    }
    // Every effect combination that changes the structure: a fixed point.
    for bits in 0..(1u16 << Effect::ALL.len()) {
        let effects = Effects::from_bits(bits).unwrap();
        let p = plant(effects);
        let point = trim(
            &p,
            TrimTarget::Angles {
                pitch: 0.1,
                yaw: 0.4,
            },
        )
        .unwrap_or_else(|e| panic!("{effects:?}: {e}"));
        assert_eq!((point.state[THETA], point.state[PSI]), (0.1, 0.4));
        let rates = p.derivatives(&point.state, &point.inputs);
        assert!(rates.amax() < 1e-10, "{effects:?}: {}", rates.amax());
    }
}

#[test]
fn unreachable_and_bad_targets_are_clear_errors() {
    let p = plant(Effects::default());
    // Hanging steeper than rest needs reverse thrust beyond the amplifier.
    match trim(
        &p,
        TrimTarget::Angles {
            pitch: -1.5,
            yaw: 0.0,
        },
    ) {
        Err(LinearizeError::VoltageOutOfReach {
            command,
            needed,
            low,
            ..
        }) => {
            assert_eq!(command, "Um");
            assert!(needed < low, "{needed} {low}");
        }
        other => panic!("{other:?}"),
    }
    // A yaw the tail cannot hold against the cable.
    let e = trim(
        &p,
        TrimTarget::Angles {
            pitch: 0.0,
            yaw: 6.0,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("tail motor voltage"), "{e}");
    // The main thrust at 2.5 V lifts more than gravity's largest moment.
    let e = trim(&p, TrimTarget::Commands { um: 2.5, ut: 0.0 }).unwrap_err();
    assert!(e.to_string().contains("turns over"), "{e}");
    for bad in [f64::NAN, f64::INFINITY] {
        let e = trim(
            &p,
            TrimTarget::Angles {
                pitch: bad,
                yaw: 0.0,
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("pitch"), "{e}");
    }
    assert!(trim(&p, TrimTarget::Commands { um: 3.0, ut: 0.0 }).is_err());
    let mut x = p.rest_state();
    x[H_M] = f64::NAN;
    let e = linearize(
        &p,
        &OperatingPoint {
            state: x,
            inputs: Inputs::default(),
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("h_m"), "{e}");
    let e = linearize(
        &p,
        &OperatingPoint {
            state: p.rest_state(),
            inputs: Inputs { um: 2.6, ut: 0.0 },
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("Um"), "{e}");
}

#[test]
fn rest_pitch_pendulum_matches_the_independent_linearization() {
    let p = plant(Effects::default());
    let rest = OperatingPoint {
        state: p.rest_state(),
        inputs: Inputs::default(),
    };
    let model = linearize(&p, &rest).unwrap();
    let m = modes(&model);
    let pendulum = m
        .iter()
        .find(|m| m.name == "pitch pendulum" && m.eigenvalue.im > 0.0)
        .expect("a pitch pendulum");
    // The reference transcription's own Jacobian (tests/simulation.rs).
    let mut x0 = reference::X::zeros();
    x0[0] = p.beam().rest_pitch();
    let eig = reference::jacobian(&x0, 0.0, 0.0).complex_eigenvalues();
    let expected = eig
        .iter()
        .filter(|l| l.im > 0.5 && l.im < 5.0)
        .max_by(|a, b| a.im.total_cmp(&b.im))
        .unwrap();
    assert!((pendulum.eigenvalue - expected).norm() < 1e-9 * expected.norm());
    assert!((pendulum.eigenvalue.im - 1.833677).abs() < 1e-6);
    assert!((pendulum.damping - 0.0209).abs() < 1e-4);
    // The other modes: the yaw with the cable, the two rotors, the two
    // armatures (La/Ra = 0.1075 ms).
    let names: Vec<&str> = m.iter().map(|m| m.name).collect();
    for n in [
        "yaw with the cable",
        "main rotor spin-up",
        "tail rotor spin-up",
        "main armature",
        "tail armature",
    ] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    let armature = m.iter().find(|m| m.name == "main armature").unwrap();
    assert!((armature.eigenvalue.re * 0.86e-3 / 8.0 + 1.0).abs() < 0.01);
}

/// Central differences of the nonlinear rates: A and B.
#[test]
fn a_and_b_match_central_differences_of_the_nonlinear_plant() {
    for effects in [Effects::default(), {
        let mut e = Effects::default();
        e.set(Effect::ArmatureInductance, false);
        e.set(Effect::YawCoulombFriction, true);
        e
    }] {
        let p = plant(effects);
        let point = trim(
            &p,
            TrimTarget::Angles {
                pitch: -0.2,
                yaw: 0.3,
            },
        )
        .unwrap();
        let model = linearize(&p, &point).unwrap();
        let n = model.states.len();
        let f = |x: &State, u: &Inputs| p.derivatives(x, u);
        for j in 0..n + 2 {
            let (mut xa, mut xb, mut ua, mut ub) =
                (point.state, point.state, point.inputs, point.inputs);
            let h = if j < n {
                1e-6 * point.state[j].abs().max(1e-3)
            } else {
                1e-6
            };
            match j {
                j if j < n => {
                    xa[j] += h;
                    xb[j] -= h;
                }
                j if j == n => {
                    ua.um += h;
                    ub.um -= h;
                }
                _ => {
                    ua.ut += h;
                    ub.ut -= h;
                }
            }
            let col = (f(&xa, &ua) - f(&xb, &ub)) / (2.0 * h);
            for i in 0..n {
                let analytic = if j < n {
                    model.a[(i, j)]
                } else {
                    model.b[(i, j - n)]
                };
                let scale = model.a.row(i).amax().max(model.b.row(i).amax());
                assert!(
                    (analytic - col[i]).abs() <= 1e-6 * scale,
                    "{effects:?} [{i}][{j}]: {analytic} vs {}",
                    col[i]
                );
            }
        }
        if n < STATES {
            assert_eq!(
                model.states,
                ["pitch", "yaw", "p_theta", "p_psi", "h_m", "h_t"]
            );
        }
    }
}

/// The linear model's response to a step du from the trim point,
/// x(t) = x0 + A^-1 (e^{At} - I) B du, against the nonlinear simulation:
/// the difference is the second-order remainder, so it shrinks four-fold
/// when the step halves, and at 0.05 V it is a few percent of the response.
#[test]
fn small_signal_step_tracks_the_nonlinear_simulation_to_second_order() {
    let p = plant(Effects::default());
    let point = commands(1.2, 0.0);
    let model = linearize(&p, &point).unwrap();
    let times = [1.0, 2.0, 5.0, 10.0];
    let mut worst = Vec::new();
    for du in [0.05, 0.025] {
        let mut sim = Simulation::new(p.clone(), point.state, 0.0, 1e-10).unwrap();
        sim.set_inputs(1.2 + du, 0.0).unwrap();
        let mut error: f64 = 0.0;
        let mut response: f64 = 0.0;
        let mut t0 = 0.0;
        for &t in &times {
            sim.step(t - t0).unwrap();
            t0 = t;
            let e_at = (&model.a * t).exp();
            let n = model.states.len();
            let rhs =
                (&e_at - DMatrix::identity(n, n)) * (&model.b * DVector::from_vec(vec![du, 0.0]));
            let dx = model.a.clone().lu().solve(&rhs).unwrap();
            for k in [THETA, PSI] {
                let nonlinear = sim.state()[k] - point.state[k];
                error = error.max((nonlinear - dx[k]).abs());
                response = response.max(dx[k].abs());
            }
        }
        assert!(
            error < 0.05 * response,
            "du {du}: error {error:e}, response {response:e}"
        );
        worst.push(error);
    }
    let ratio = worst[0] / worst[1];
    assert!(
        (3.3..4.7).contains(&ratio),
        "second order: ratio {ratio} ({worst:?})"
    );
}

#[test]
fn controllability_follows_the_structure() {
    // At rest without the reaction torque, the beam is reached only by the
    // thrusts and drags, whose slopes vanish at zero speed: the pitch and
    // yaw modes are uncontrollable; with it, or at a trim point, they are.
    let mut effects = Effects::default();
    effects.set(Effect::ReactionTorque, false);
    let p = plant(effects);
    let rest = OperatingPoint {
        state: p.rest_state(),
        inputs: Inputs::default(),
    };
    for m in modes(&linearize(&p, &rest).unwrap()) {
        let beam = m.name == "pitch pendulum" || m.name.starts_with("yaw");
        assert_eq!(
            m.controllable(),
            !beam,
            "{} {:e}",
            m.name,
            m.controllability
        );
    }
    let p = plant(Effects::default());
    let point = commands(1.2, 0.5);
    for m in modes(&linearize(&p, &point).unwrap()) {
        assert!(
            m.controllable() && m.observable(),
            "{} {:e} {:e}",
            m.name,
            m.controllability,
            m.observability
        );
    }
}

#[test]
fn mat_and_json_files_hold_the_model() {
    let p = plant(Effects::default());
    let model = linearize(&p, &commands(1.2, 0.0)).unwrap();
    let m = modes(&model);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lin.mat");
    export::write_mat(&path, &model, &m).unwrap();
    let back = matrw::load_matfile(path.to_str().unwrap()).unwrap();
    for name in [
        "A",
        "B",
        "C",
        "D",
        "x0",
        "u0",
        "eigenvalues",
        "state_names",
        "mode_names",
    ] {
        assert!(back.contains(name), "{name}");
    }
    let json = export::to_json(&model, &m);
    assert_eq!(json["A"][2][0].as_f64().unwrap(), model.a[(2, 0)]);
    assert_eq!(json["states"][4], "h_m");
    assert_eq!(json["modes"].as_array().unwrap().len(), STATES);
    // An unwritable path is an error, not a panic.
    assert!(export::write_mat(std::path::Path::new("/nonexistent/dir/x.mat"), &model, &m).is_err());
}
