//! The plant's equations against an independent transcription of docs/model.md
//! (tests/reference), and each effect switch against the term docs/model.md
//! section 6 says it adds or removes.

mod reference;

use trms::plant::{index::*, Effect, Effects, Inputs, Parameters, Plant, PlantError, State};

fn plant(effects: Effects) -> Plant {
    Plant::new(Parameters::default(), effects).unwrap()
}

/// A state away from every symmetry: all terms non-zero.
fn generic_state() -> State {
    State::from([0.31, -0.7, 0.013, -0.021, 0.041, -0.0047, 0.37, -0.22])
}

fn inputs() -> Inputs {
    Inputs { um: 1.3, ut: -0.8 }
}

/// Within `tol` relative, or `tol` times 1e-4 absolute for rates that
/// vanish: at the rest state the pitch rate of momentum,
/// `-G1 cos(theta0) - G2 sin(theta0)`, is two terms of about 0.1 N m that
/// cancel, so its rounding is about 1e-17 N m whichever sin and cos
/// (correct to an ulp or two) are used.
fn assert_close(a: &State, b: &State, tol: f64, what: &str) {
    for k in 0..8 {
        let scale = a[k].abs().max(b[k].abs()).max(1e-4);
        assert!(
            (a[k] - b[k]).abs() <= tol * scale,
            "{what}: state {k}: {} vs {}",
            a[k],
            b[k]
        );
    }
}

#[test]
fn derivatives_match_the_independent_transcription() {
    let p = plant(Effects::default());
    for x in [generic_state(), -generic_state(), p.rest_state()] {
        for (um, ut) in [(1.3, -0.8), (-2.0, 2.4), (0.0, 0.0)] {
            let lib = p.derivatives(&x, &Inputs { um, ut });
            let r = reference::rhs(&x, um, ut);
            assert_close(&lib, &r, 1e-12, "rhs");
        }
    }
}

#[test]
fn rest_state_is_an_equilibrium_at_the_derived_angle() {
    let p = plant(Effects::default());
    let (_, _, _, g1, g2) = reference::composite();
    let x = p.rest_state();
    assert!((x[THETA] - (-g1).atan2(g2)).abs() < 1e-15);
    let dx = p.derivatives(&x, &Inputs::default());
    assert!(dx.amax() < 1e-15, "{dx}");
}

/// The difference of the rates with the effect on and off, for a state.
fn effect_delta(effect: Effect, x: &State, u: &Inputs) -> State {
    let base = Effects::default().with(effect, false);
    plant(base.with(effect, true)).derivatives(x, u) - plant(base).derivatives(x, u)
}

#[test]
fn damping_switches_add_exactly_their_r_element() {
    let x = generic_state();
    let p = plant(Effects::default());
    let v = p.port_variables(&x, &inputs());
    let d = effect_delta(Effect::PitchDamping, &x, &inputs());
    let mut expected = State::zeros();
    expected[P_THETA] = -0.0048 * v.pitch_rate;
    assert_close(&d, &expected, 1e-12, "pitch damping");
    let d = effect_delta(Effect::YawDamping, &x, &inputs());
    let mut expected = State::zeros();
    expected[P_PSI] = -0.022 * v.yaw_rate;
    assert_close(&d, &expected, 1e-12, "yaw damping");
}

#[test]
fn coulomb_switches_add_a_smoothed_dry_friction() {
    let x = generic_state();
    let v = plant(Effects::default()).port_variables(&x, &inputs());
    let d = effect_delta(Effect::YawCoulombFriction, &x, &inputs());
    let mut expected = State::zeros();
    expected[P_PSI] = -0.004 * (v.yaw_rate / 0.01).tanh();
    assert_close(&d, &expected, 1e-12, "yaw coulomb");
    let d = effect_delta(Effect::PitchCoulombFriction, &x, &inputs());
    let mut expected = State::zeros();
    expected[P_THETA] = -0.002 * (v.pitch_rate / 0.01).tanh();
    assert_close(&d, &expected, 1e-12, "pitch coulomb");
}

#[test]
fn cable_switch_adds_the_restoring_torque() {
    let x = generic_state();
    let d = effect_delta(Effect::CableStiffness, &x, &inputs());
    let mut expected = State::zeros();
    expected[P_PSI] = -reference::cable(x[PSI]);
    assert_close(&d, &expected, 1e-12, "cable");
}

#[test]
fn rotor_drag_switch_adds_drag_on_rotors_and_its_reactions() {
    let x = generic_state();
    let d = effect_delta(Effect::RotorDrag, &x, &inputs());
    let wm = x[H_M] / reference::J_M;
    let wt = x[H_T] / reference::J_T;
    let dm = reference::CDM * wm * wm.abs();
    let dt = reference::CDT * wt * wt.abs();
    let mut expected = State::zeros();
    expected[P_THETA] = dt;
    expected[P_PSI] = -dm * x[THETA].cos();
    expected[H_M] = -dm;
    expected[H_T] = -dt;
    assert_close(&d, &expected, 1e-12, "drag");
}

#[test]
fn thrust_asymmetry_only_matters_in_reverse() {
    let mut x = generic_state();
    // Main rotor in reverse (h_m < 0), tail forward (h_t > 0).
    x[H_M] = -0.03;
    x[H_T] = 0.004;
    let d = effect_delta(Effect::ThrustAsymmetry, &x, &inputs());
    let wm = x[H_M] / reference::J_M;
    let mut expected = State::zeros();
    expected[P_THETA] = reference::LM * (6.8e-6 - 1.2e-5) * wm * wm.abs();
    assert_close(&d, &expected, 1e-12, "asymmetry");
}

#[test]
fn interface_nonlinearity_switch_changes_only_the_voltages() {
    let x = generic_state();
    let u = inputs();
    let d = effect_delta(Effect::InterfaceNonlinearity, &x, &u);
    let mut expected = State::zeros();
    expected[I_M] = (reference::vm(u.um) - 6.5 * u.um) / reference::LA;
    expected[I_T] = (reference::vt(u.ut) - 5.3 * u.ut) / reference::LA;
    assert_close(&d, &expected, 1e-12, "interface");
}

#[test]
fn armature_inductance_off_gives_the_quasi_static_current() {
    let x = generic_state();
    let u = inputs();
    let off = plant(Effects::default().with(Effect::ArmatureInductance, false));
    let v = off.port_variables(&x, &u);
    let on = plant(Effects::default()).port_variables(&x, &u);
    let i_qs = (reference::vm(u.um) - reference::KA * on.relative_speed[0]) / reference::RA;
    assert!((v.current[0] - i_qs).abs() < 1e-14);
    let dx = off.derivatives(&x, &u);
    assert_eq!(dx[I_M], 0.0);
    assert!(
        (dx[H_M] - (reference::KA * i_qs - reference::CMV * on.relative_speed[0] - on.drag[0]))
            .abs()
            < 1e-14
    );
}

#[test]
fn reaction_torque_off_decouples_rotors_from_the_beam() {
    let p = plant(Effects::default().with(Effect::ReactionTorque, false));
    let b = *p.beam();
    let x = generic_state();
    let v = p.port_variables(&x, &inputs());
    // p = I omega: the rotor momenta no longer enter the beam's flows.
    assert!((v.pitch_rate - x[P_THETA] / b.iy).abs() < 1e-15);
    assert!((v.yaw_rate - x[P_PSI] / b.yaw_inertia(x[THETA])).abs() < 1e-15);
    // W = w.
    assert_eq!(v.relative_speed, v.spin);
    // The main rotor alone cannot move yaw: with yaw at rest, p_psi' = 0
    // whatever the main rotor does (cable at psi = 0).
    let mut y = p.rest_state();
    y[H_M] = 0.05;
    y[I_M] = 0.8;
    let dx = p.derivatives(&y, &Inputs { um: 2.0, ut: 0.0 });
    assert_eq!(dx[P_PSI], 0.0);
    assert_eq!(dx[PSI], 0.0);
    // With it on, a state whose beam is at rest (p_psi = h_m cos theta)
    // is pushed in yaw by the drag reaction -D_m cos theta.
    y[P_PSI] = y[H_M] * y[THETA].cos();
    let coupled = plant(Effects::default());
    let v = coupled.port_variables(&y, &Inputs { um: 2.0, ut: 0.0 });
    assert!(v.yaw_rate.abs() < 1e-15);
    let dx = coupled.derivatives(&y, &Inputs { um: 2.0, ut: 0.0 });
    assert!((dx[P_PSI] + v.drag[0] * y[THETA].cos()).abs() < 1e-15 && dx[P_PSI] < 0.0);
}

#[test]
fn power_flows_sum_to_the_rate_of_stored_energy() {
    // dH/dt along the rates, by central differences of H, against the audit.
    for effects in [
        Effects::default(),
        Effects::default().with(Effect::ReactionTorque, false),
        Effects::default()
            .with(Effect::YawCoulombFriction, true)
            .with(Effect::PitchCoulombFriction, true),
        Effects::default().with(Effect::ArmatureInductance, false),
    ] {
        let p = plant(effects);
        let x = generic_state();
        let u = inputs();
        let dx = p.derivatives(&x, &u);
        let h = 1e-6;
        let dh = (p.stored_energy(&(x + dx * h)).total() - p.stored_energy(&(x - dx * h)).total())
            / (2.0 * h);
        let flows = p.power_flows(&x, &p.port_variables(&x, &u));
        assert!(
            (dh - flows.net()).abs() < 1e-7 * flows.throughput(),
            "{effects:?}: dH/dt {dh} vs flows {}",
            flows.net()
        );
    }
}

#[test]
fn bad_parameters_are_refused_by_name() {
    for (name, value) in [
        ("mm", 0.0),
        ("Jmy", -1.0),
        ("Ram", 0.0),
        ("Lam", -1e-3),
        ("Kam", f64::NAN),
        ("lm", f64::INFINITY),
    ] {
        let mut p = Parameters::default();
        (Parameters::spec(name).unwrap().set)(&mut p, value);
        match Plant::new(p, Effects::default()) {
            Err(PlantError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name} = {value}: {other:?}"),
        }
    }
}
