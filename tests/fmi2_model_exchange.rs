//! Model Exchange through the exported C functions, and the directional
//! derivatives of both interfaces: every ME function refused outside the
//! states FMI 2.0 section 3.2.3 allows (and the other interface's
//! functions refused in an ME instance), the round trips of time, states,
//! derivatives and nominals, non-finite states refused with nothing
//! changed, fmi2GetDirectionalDerivative against central differences of
//! fmi2GetDerivatives (ME) and of the outputs (CS) for every effect
//! combination, its bad input, and ME FMU states.

use std::ffi::CString;
use std::ptr::{null, null_mut};

use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::plant::{Effect, STATES};
use trms::variables::model_description::guid;
use trms::variables::{state_name, table, Access};

mod common;
use common::{capturing_callbacks, Log, Message};

const OK: Fmi2Status = Fmi2Status::Ok;
const ERR: Fmi2Status = Fmi2Status::Error;

fn vr(name: &str) -> u32 {
    table()
        .into_iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .value_reference
}

/// Value references of the states, the derivatives, the outputs, the inputs.
fn states() -> Vec<u32> {
    (0..STATES).map(|k| vr(state_name(k))).collect()
}
fn derivatives() -> Vec<u32> {
    (0..STATES)
        .map(|k| vr(&format!("der({})", state_name(k))))
        .collect()
}
fn outputs() -> Vec<u32> {
    trms::plant::OUTPUT_NAMES.iter().map(|n| vr(n)).collect()
}
fn inputs() -> Vec<u32> {
    vec![vr("Um"), vr("Ut")]
}

struct Fmu {
    c: Fmi2Component,
    log: Box<Log>,
}

impl Fmu {
    fn new(kind: i32) -> Fmu {
        let log: Box<Log> = Box::default();
        let callbacks = capturing_callbacks(&log);
        let name = CString::new("me").unwrap();
        let guid = CString::new(guid()).unwrap();
        let c = unsafe {
            fmi2Instantiate(name.as_ptr(), kind, guid.as_ptr(), null(), &callbacks, 0, 0)
        };
        assert!(!c.is_null());
        Fmu { c, log }
    }

    /// An ME instance in eventMode after initialization at rest.
    fn event_mode() -> Fmu {
        let f = Fmu::new(fmi2_type::MODEL_EXCHANGE);
        f.initialize();
        f
    }

    /// An ME instance in continuousTimeMode.
    fn continuous() -> Fmu {
        let f = Fmu::event_mode();
        f.to_continuous();
        f
    }

    fn initialize(&self) {
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
            assert_eq!(fmi2ExitInitializationMode(self.c), OK);
        }
    }

    fn to_continuous(&self) {
        let mut info = no_info();
        unsafe {
            assert_eq!(fmi2NewDiscreteStates(self.c, &mut info), OK);
            assert_eq!(fmi2EnterContinuousTimeMode(self.c), OK);
        }
    }

    fn last(&self) -> Message {
        self.log.lock().unwrap().last().cloned().expect("a message")
    }

    fn reals(&self, vrs: &[u32]) -> Vec<f64> {
        let mut x = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), x.as_mut_ptr()) };
        assert_eq!(s, OK);
        x
    }

    fn set_real(&self, name: &str, x: f64) -> Fmi2Status {
        unsafe { fmi2SetReal(self.c, &vr(name), 1, &x) }
    }

    fn set_states(&self, x: &[f64]) -> Fmi2Status {
        unsafe { fmi2SetContinuousStates(self.c, x.as_ptr(), x.len()) }
    }

    fn get_states(&self) -> Vec<f64> {
        let mut x = vec![f64::NAN; STATES];
        assert_eq!(
            unsafe { fmi2GetContinuousStates(self.c, x.as_mut_ptr(), STATES) },
            OK
        );
        x
    }

    fn get_derivatives(&self) -> Vec<f64> {
        let mut d = vec![f64::NAN; STATES];
        assert_eq!(
            unsafe { fmi2GetDerivatives(self.c, d.as_mut_ptr(), STATES) },
            OK
        );
        d
    }

    fn directional(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
    ) -> (Fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; unknowns.len()];
        let s = unsafe {
            fmi2GetDirectionalDerivative(
                self.c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                out.as_mut_ptr(),
            )
        };
        (s, out)
    }

    fn set_effects(&self, bits: u16) {
        for (k, e) in Effect::ALL.iter().enumerate() {
            let b = Fmi2Boolean::from(bits >> k & 1 == 1);
            let name = format!("{}.enabled", e.id());
            assert_eq!(
                unsafe { fmi2SetBoolean(self.c, &vr(&name), 1, &b) },
                OK,
                "{name}"
            );
        }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

fn no_info() -> Fmi2EventInfo {
    Fmi2EventInfo {
        new_discrete_states_needed: 7,
        terminate_simulation: 7,
        nominals_of_continuous_states_changed: 7,
        values_of_continuous_states_changed: 7,
        next_event_time_defined: 7,
        next_event_time: f64::NAN,
    }
}

fn assert_illegal(f: &Fmu, status: Fmi2Status, function: &str, state: &str) {
    assert_eq!(status, ERR, "{function} in {state}");
    assert_eq!(
        f.last().text,
        format!("Illegal call sequence: {function} is not allowed in state {state}")
    );
}

/// A generic state (no coordinate zero, both rotors spinning).
const X: [f64; STATES] = [0.31, -0.7, 0.013, -0.021, 0.041, -0.0047, 0.37, -0.22];

#[test]
fn life_cycle_and_event_info() {
    let f = Fmu::event_mode();
    let mut info = no_info();
    unsafe {
        assert_eq!(fmi2NewDiscreteStates(f.c, &mut info), OK);
        // No events: nothing to update, no time event, no termination.
        assert_eq!(info.new_discrete_states_needed, FMI2_FALSE);
        assert_eq!(info.terminate_simulation, FMI2_FALSE);
        assert_eq!(info.nominals_of_continuous_states_changed, FMI2_FALSE);
        assert_eq!(info.values_of_continuous_states_changed, FMI2_FALSE);
        assert_eq!(info.next_event_time_defined, FMI2_FALSE);
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), OK);
        assert_eq!(fmi2SetTime(f.c, 0.5), OK);
        let (mut enter, mut stop) = (7, 7);
        assert_eq!(
            fmi2CompletedIntegratorStep(f.c, FMI2_TRUE, &mut enter, &mut stop),
            OK
        );
        assert_eq!((enter, stop), (FMI2_FALSE, FMI2_FALSE));
        assert_eq!(fmi2GetEventIndicators(f.c, null_mut(), 0), OK);
        assert_eq!(fmi2EnterEventMode(f.c), OK);
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), OK);
        assert_eq!(fmi2EnterEventMode(f.c), OK);
        assert_eq!(fmi2Terminate(f.c), OK);
        // Get* and the state functions in terminated.
        assert!(f.reals(&[vr("pitch")])[0].is_finite());
        f.get_derivatives();
        f.get_states();
        assert_eq!(fmi2Reset(f.c), OK);
        f.initialize();
    }
}

#[test]
fn every_model_exchange_function_is_refused_outside_its_states() {
    let f = Fmu::new(fmi2_type::MODEL_EXCHANGE);
    let mut x = [0.0; STATES];
    let mut info = no_info();
    let (mut a, mut b) = (0, 0);
    unsafe {
        // instantiated
        assert_illegal(
            &f,
            fmi2EnterEventMode(f.c),
            "fmi2EnterEventMode",
            "instantiated",
        );
        fmi2Reset(f.c);
        assert_illegal(
            &f,
            fmi2GetEventIndicators(f.c, null_mut(), 0),
            "fmi2GetEventIndicators",
            "instantiated",
        );
        fmi2Reset(f.c);
        assert_illegal(
            &f,
            fmi2GetContinuousStates(f.c, x.as_mut_ptr(), STATES),
            "fmi2GetContinuousStates",
            "instantiated",
        );
        fmi2Reset(f.c);
        assert_illegal(&f, fmi2Terminate(f.c), "fmi2Terminate", "instantiated");
        fmi2Reset(f.c);
        let (s, _) = f.directional(&[vr("der(pitch)")], &[vr("pitch")], &[1.0]);
        assert_illegal(&f, s, "fmi2GetDirectionalDerivative", "instantiated");
        fmi2Reset(f.c);
        // The nominals are known from instantiation on.
        assert_eq!(
            fmi2GetNominalsOfContinuousStates(f.c, x.as_mut_ptr(), STATES),
            OK
        );
        // initializationMode
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
        assert_illegal(
            &f,
            fmi2SetTime(f.c, 0.0),
            "fmi2SetTime",
            "initializationMode",
        );
        fmi2Reset(f.c);
        fmi2EnterInitializationMode(f.c);
        assert_illegal(
            &f,
            fmi2GetDerivatives(f.c, x.as_mut_ptr(), STATES),
            "fmi2GetDerivatives",
            "initializationMode",
        );
        fmi2Reset(f.c);
        fmi2EnterInitializationMode(f.c);
        assert_illegal(
            &f,
            fmi2GetNominalsOfContinuousStates(f.c, x.as_mut_ptr(), STATES),
            "fmi2GetNominalsOfContinuousStates",
            "initializationMode",
        );
        fmi2Reset(f.c);
        fmi2EnterInitializationMode(f.c);
        assert_illegal(
            &f,
            fmi2EnterContinuousTimeMode(f.c),
            "fmi2EnterContinuousTimeMode",
            "initializationMode",
        );
        fmi2Reset(f.c);
        fmi2EnterInitializationMode(f.c);
        // The initial state is readable in initializationMode.
        assert_eq!(fmi2GetContinuousStates(f.c, x.as_mut_ptr(), STATES), OK);
        assert_eq!(x[0], f.reals(&[vr("rest_pitch")])[0]);
        fmi2Reset(f.c);
        // eventMode
        f.initialize();
        assert_illegal(
            &f,
            fmi2SetContinuousStates(f.c, X.as_ptr(), STATES),
            "fmi2SetContinuousStates",
            "eventMode",
        );
        fmi2Reset(f.c);
        f.initialize();
        assert_illegal(
            &f,
            fmi2CompletedIntegratorStep(f.c, 1, &mut a, &mut b),
            "fmi2CompletedIntegratorStep",
            "eventMode",
        );
        fmi2Reset(f.c);
        f.initialize();
        assert_illegal(
            &f,
            fmi2ExitInitializationMode(f.c),
            "fmi2ExitInitializationMode",
            "eventMode",
        );
        fmi2Reset(f.c);
        f.initialize();
        assert_illegal(
            &f,
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2SetupExperiment",
            "eventMode",
        );
        fmi2Reset(f.c);
        // continuousTimeMode
        f.initialize();
        f.to_continuous();
        assert_illegal(
            &f,
            fmi2NewDiscreteStates(f.c, &mut info),
            "fmi2NewDiscreteStates",
            "continuousTimeMode",
        );
        fmi2Reset(f.c);
        f.initialize();
        f.to_continuous();
        assert_illegal(
            &f,
            fmi2EnterContinuousTimeMode(f.c),
            "fmi2EnterContinuousTimeMode",
            "continuousTimeMode",
        );
        fmi2Reset(f.c);
        f.initialize();
        f.to_continuous();
        assert_illegal(
            &f,
            fmi2EnterInitializationMode(f.c),
            "fmi2EnterInitializationMode",
            "continuousTimeMode",
        );
        fmi2Reset(f.c);
        // terminated
        f.initialize();
        fmi2Terminate(f.c);
        assert_illegal(&f, fmi2SetTime(f.c, 1.0), "fmi2SetTime", "terminated");
        fmi2Reset(f.c);
        f.initialize();
        fmi2Terminate(f.c);
        assert_illegal(
            &f,
            fmi2EnterEventMode(f.c),
            "fmi2EnterEventMode",
            "terminated",
        );
        fmi2Reset(f.c);
        f.initialize();
        fmi2Terminate(f.c);
        assert_illegal(&f, fmi2Terminate(f.c), "fmi2Terminate", "terminated");
    }
}

#[test]
fn co_simulation_functions_are_refused_in_model_exchange_and_the_reverse() {
    let f = Fmu::event_mode();
    let wrong = |f: &Fmu, s: Fmi2Status, function: &str, interface: &str| {
        assert_eq!(s, ERR, "{function}");
        assert_eq!(
            f.last().text,
            format!("Illegal call sequence: {function} is not a function of {interface} instances")
        );
    };
    let mut t = 0.0;
    let mut d = 0.0;
    unsafe {
        wrong(
            &f,
            fmi2DoStep(f.c, 0.0, 0.1, 1),
            "fmi2DoStep",
            "Model Exchange",
        );
        fmi2Reset(f.c);
        f.initialize();
        fmi2Terminate(f.c);
        // terminated is a state of both machines: the interface decides.
        wrong(
            &f,
            fmi2GetRealStatus(f.c, 2, &mut t),
            "fmi2GetRealStatus",
            "Model Exchange",
        );
        fmi2Reset(f.c);
        wrong(
            &f,
            fmi2SetRealInputDerivatives(f.c, &vr("Um"), 1, &1, &1.0),
            "fmi2SetRealInputDerivatives",
            "Model Exchange",
        );
        fmi2Reset(f.c);
        wrong(&f, fmi2CancelStep(f.c), "fmi2CancelStep", "Model Exchange");
        fmi2Reset(f.c);
        f.initialize();
        wrong(
            &f,
            fmi2GetRealOutputDerivatives(f.c, &vr("pitch"), 1, &1, &mut d),
            "fmi2GetRealOutputDerivatives",
            "Model Exchange",
        );
    }
    let cs = Fmu::new(fmi2_type::CO_SIMULATION);
    let mut x = [0.0; STATES];
    unsafe {
        wrong(
            &cs,
            fmi2GetNominalsOfContinuousStates(cs.c, x.as_mut_ptr(), STATES),
            "fmi2GetNominalsOfContinuousStates",
            "Co-Simulation",
        );
        fmi2Reset(cs.c);
        wrong(
            &cs,
            fmi2GetContinuousStates(cs.c, x.as_mut_ptr(), STATES),
            "fmi2GetContinuousStates",
            "Co-Simulation",
        );
    }
}

#[test]
fn time_states_derivatives_and_nominals_round_trip() {
    let f = Fmu::continuous();
    unsafe {
        assert_eq!(fmi2SetTime(f.c, 2.5), OK);
    }
    assert_eq!(f.set_states(&X), OK);
    assert_eq!(f.get_states(), X.to_vec());
    // The states are also the variables of the table, the derivatives the
    // der() variables.
    assert_eq!(f.reals(&states()), X.to_vec());
    let d = f.get_derivatives();
    assert_eq!(f.reals(&derivatives()), d);
    // der(pitch) = theta' = (p_theta + h_t)/I_y (docs/model.md section 4), and
    // the output pitch_rate is the same flow.
    let iy = 0.063093;
    assert!((d[0] - (X[2] + X[5]) / iy).abs() < 1e-4 * d[0].abs());
    assert_eq!(f.reals(&[vr("pitch_rate")])[0], d[0]);
    // An input in continuousTimeMode changes di/dt by gain'(U)/La dU.
    assert_eq!(f.set_real("Um", 0.5), OK);
    let d2 = f.get_derivatives();
    assert!(d2[6] > d[6]);
    // Tunable parameters only in eventMode.
    let on = FMI2_FALSE;
    assert_eq!(
        unsafe { fmi2SetBoolean(f.c, &vr("rotor_drag.enabled"), 1, &on) },
        ERR
    );
    assert!(f
        .last()
        .text
        .contains("only continuous inputs can be set in continuousTimeMode"));
    // Nominals: the model description's.
    let g = Fmu::new(fmi2_type::MODEL_EXCHANGE);
    let mut n = [0.0; STATES];
    assert_eq!(
        unsafe { fmi2GetNominalsOfContinuousStates(g.c, n.as_mut_ptr(), STATES) },
        OK
    );
    for (k, row) in table().iter().enumerate() {
        if let Access::State(j) = row.access {
            assert_eq!(Some(n[j]), row.nominal, "row {k}");
        }
    }
    assert!(n.iter().all(|&v| v > 0.0));
}

#[test]
fn non_finite_and_malformed_states_are_refused_and_nothing_changes() {
    for bad in [f64::NAN, f64::INFINITY] {
        let f = Fmu::continuous();
        assert_eq!(f.set_states(&X), OK);
        let mut y = X;
        y[4] = bad;
        assert_eq!(f.set_states(&y), ERR);
        let m = f.last().text;
        assert!(
            m.contains("fmi2SetContinuousStates") && m.contains("h_m"),
            "{m}"
        );
        // GetContinuousStates works in error: the old state is kept.
        assert_eq!(f.get_states(), X.to_vec());
    }
    let f = Fmu::continuous();
    assert_eq!(f.set_states(&X[..7]), ERR);
    assert!(f.last().text.contains("nx = 7"));
    let f = Fmu::continuous();
    assert_eq!(unsafe { fmi2SetContinuousStates(f.c, null(), STATES) }, ERR);
    let f = Fmu::continuous();
    assert_eq!(unsafe { fmi2SetTime(f.c, f64::NAN) }, ERR);
    let f = Fmu::continuous();
    assert_eq!(unsafe { fmi2GetDerivatives(f.c, null_mut(), STATES) }, ERR);
    let f = Fmu::continuous();
    let mut z = [0.0; 1];
    assert_eq!(
        unsafe { fmi2GetEventIndicators(f.c, z.as_mut_ptr(), 1) },
        ERR
    );
    assert!(f.last().text.contains("no event indicators"));
}

/// Central-difference Jacobian of (derivatives, outputs) with respect to
/// (states, inputs), through the C API of an ME instance in
/// continuousTimeMode at state `x`.
fn central_differences(f: &Fmu, x: &[f64; STATES], u: [f64; 2]) -> Vec<Vec<f64>> {
    let ys = [derivatives(), outputs()].concat();
    let eval = |z: &[f64]| {
        assert_eq!(f.set_states(&z[..STATES]), OK);
        assert_eq!(f.set_real("Um", z[STATES]), OK);
        assert_eq!(f.set_real("Ut", z[STATES + 1]), OK);
        f.reals(&ys)
    };
    let z0: Vec<f64> = x.iter().copied().chain(u).collect();
    let mut columns = Vec::new();
    for j in 0..z0.len() {
        let h = 1e-6 * z0[j].abs().max(1e-3);
        let (mut a, mut b) = (z0.clone(), z0.clone());
        a[j] += h;
        b[j] -= h;
        let (ya, yb) = (eval(&a), eval(&b));
        columns.push(
            ya.iter()
                .zip(&yb)
                .map(|(p, m)| (p - m) / (2.0 * h))
                .collect(),
        );
    }
    eval(&z0);
    columns
}

/// Compares a directional-derivative column with a central-difference
/// one, relative to the row's largest partial (as the plant's tests).
fn assert_close(analytic: &[Vec<f64>], numeric: &[Vec<f64>], what: &str) {
    for i in 0..analytic[0].len() {
        let scale = numeric.iter().map(|c| c[i].abs()).fold(1e-9, f64::max);
        for (j, (a, n)) in analytic.iter().zip(numeric).enumerate() {
            assert!(
                (a[i] - n[i]).abs() <= 1e-6 * scale,
                "{what}: unknown {i}, known {j}: {} vs {}",
                a[i],
                n[i]
            );
        }
    }
}

#[test]
fn model_exchange_directional_derivatives_match_central_differences_for_every_effect_combination() {
    let f = Fmu::event_mode();
    let unknowns = [derivatives(), outputs()].concat();
    let knowns = [states(), inputs()].concat();
    let u = [1.7, -1.1];
    for bits in 0..(1u16 << Effect::ALL.len()) {
        unsafe { assert_eq!(fmi2EnterEventMode(f.c), OK) };
        f.set_effects(bits);
        unsafe { assert_eq!(fmi2EnterContinuousTimeMode(f.c), OK) };
        let numeric = central_differences(&f, &X, u);
        let analytic: Vec<Vec<f64>> = knowns
            .iter()
            .map(|&k| {
                let (s, d) = f.directional(&unknowns, &[k], &[1.0]);
                assert_eq!(s, OK);
                d
            })
            .collect();
        assert_close(&analytic, &numeric, &format!("effects {bits:#x}"));
        // A seed over several knowns is the linear combination.
        let seed = [0.3, -1.0, 2.0, 0.5, -0.25, 4.0, 1.5, -0.7, 0.9, -0.2];
        let (s, combined) = f.directional(&unknowns, &knowns, &seed);
        assert_eq!(s, OK);
        for i in 0..unknowns.len() {
            let sum: f64 = seed.iter().zip(&analytic).map(|(w, c)| w * c[i]).sum();
            assert!(
                (combined[i] - sum).abs() <= 1e-12 * sum.abs().max(1e-9),
                "{i}"
            );
        }
    }
}

#[test]
fn co_simulation_directional_derivatives_match_central_differences_of_the_outputs() {
    let f = Fmu::new(fmi2_type::CO_SIMULATION);
    unsafe {
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
        assert_eq!(fmi2ExitInitializationMode(f.c), OK);
    }
    assert_eq!(f.set_real("Um", 1.3), OK);
    assert_eq!(f.set_real("Ut", -0.8), OK);
    for k in 0..50 {
        assert_eq!(unsafe { fmi2DoStep(f.c, k as f64 * 0.02, 0.02, 1) }, OK);
    }
    let ys = outputs();
    for bits in 0..(1u16 << Effect::ALL.len()) {
        f.set_effects(bits);
        let u = [1.3, -0.8];
        let mut numeric = Vec::new();
        for j in 0..2 {
            let h = 1e-6;
            let mut col = Vec::new();
            for sign in [1.0, -1.0] {
                let mut v = u;
                v[j] += sign * h;
                assert_eq!(f.set_real("Um", v[0]), OK);
                assert_eq!(f.set_real("Ut", v[1]), OK);
                col.push(f.reals(&ys));
            }
            numeric.push(
                col[0]
                    .iter()
                    .zip(&col[1])
                    .map(|(p, m)| (p - m) / (2.0 * h))
                    .collect::<Vec<_>>(),
            );
        }
        assert_eq!(f.set_real("Um", u[0]), OK);
        assert_eq!(f.set_real("Ut", u[1]), OK);
        let analytic: Vec<Vec<f64>> = inputs()
            .iter()
            .map(|&k| {
                let (s, d) = f.directional(&ys, &[k], &[1.0]);
                assert_eq!(s, OK);
                d
            })
            .collect();
        assert_close(&analytic, &numeric, &format!("CS effects {bits:#x}"));
        // With respect to the states, at the communication point, the
        // derivatives agree with an ME instance at the same state (a few
        // combinations: the ME test covers all of them).
        if bits < 8 {
            let x: Vec<f64> = f.reals(&states());
            let me = Fmu::continuous();
            me.set_effects_in_event_mode(bits);
            assert_eq!(me.set_states(&x), OK);
            assert_eq!(me.set_real("Um", u[0]), OK);
            assert_eq!(me.set_real("Ut", u[1]), OK);
            for &k in &states() {
                let (_, a) = f.directional(&derivatives(), &[k], &[1.0]);
                let (_, b) = me.directional(&derivatives(), &[k], &[1.0]);
                assert_eq!(a, b);
            }
        }
    }
}

impl Fmu {
    /// Sets the effects from continuousTimeMode through eventMode.
    fn set_effects_in_event_mode(&self, bits: u16) {
        unsafe { assert_eq!(fmi2EnterEventMode(self.c), OK) };
        self.set_effects(bits);
        unsafe { assert_eq!(fmi2EnterContinuousTimeMode(self.c), OK) };
    }
}

#[test]
fn directional_derivative_bad_input_is_an_error_and_writes_nothing() {
    let f = Fmu::continuous();
    let der = vr("der(p_theta)");
    let check = |f: &Fmu, unknowns: &[u32], knowns: &[u32], expect: &str| {
        let (s, out) = f.directional(unknowns, knowns, &vec![1.0; knowns.len()]);
        assert_eq!(s, ERR, "{expect}");
        assert!(f.last().text.contains(expect), "{}", f.last().text);
        assert!(out.iter().all(|v| v.is_nan()), "nothing written");
        unsafe { fmi2Reset(f.c) };
        f.initialize();
        f.to_continuous();
    };
    check(&f, &[der], &[9999], "value reference 9999");
    check(&f, &[9999], &[vr("pitch")], "value reference 9999");
    check(
        &f,
        &[der],
        &[vr("Ram")],
        "neither a continuous state nor an input",
    );
    check(
        &f,
        &[der],
        &[vr("der(pitch)")],
        "neither a continuous state nor an input",
    );
    check(
        &f,
        &[vr("p_theta")],
        &[vr("pitch")],
        "neither a state derivative nor an output",
    );
    check(
        &f,
        &[vr("Um")],
        &[vr("pitch")],
        "neither a state derivative nor an output",
    );
    // NULL arrays.
    let mut out = [f64::NAN];
    let s = unsafe {
        fmi2GetDirectionalDerivative(f.c, &der, 1, &vr("pitch"), 1, null(), out.as_mut_ptr())
    };
    assert_eq!(s, ERR);
    assert!(f.last().text.contains("dvKnown"));
    unsafe { fmi2Reset(f.c) };
    f.initialize();
    let s =
        unsafe { fmi2GetDirectionalDerivative(f.c, &der, 1, &vr("pitch"), 1, &1.0, null_mut()) };
    assert_eq!(s, ERR);
    unsafe { fmi2Reset(f.c) };
    f.initialize();
    let s = unsafe {
        fmi2GetDirectionalDerivative(f.c, &der, 1, &vr("pitch"), 1, &f64::NAN, out.as_mut_ptr())
    };
    assert_eq!(s, ERR);
    // A saturated command: its partial is zero (the amplifier clamps).
    unsafe { fmi2Reset(f.c) };
    f.initialize();
    f.to_continuous();
    assert_eq!(f.set_real("Um", 3.0), Fmi2Status::Warning);
    let (s, d) = f.directional(&[vr("der(i_m)")], &[vr("Um")], &[1.0]);
    assert_eq!((s, d[0]), (OK, 0.0));
    assert_eq!(f.set_real("Um", 2.0), OK);
    let (_, d) = f.directional(&[vr("der(i_m)")], &[vr("Um")], &[1.0]);
    assert!(d[0] > 0.0);
}

#[test]
fn model_exchange_fmu_states_restore_time_and_state() {
    let f = Fmu::continuous();
    unsafe { fmi2SetTime(f.c, 1.25) };
    assert_eq!(f.set_states(&X), OK);
    let mut saved: Fmi2FmuState = null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(f.c, &mut saved), OK);
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(f.c, saved, &mut size), OK);
        let mut bytes = vec![0 as Fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate(f.c, saved, bytes.as_mut_ptr(), size),
            OK
        );
        let d = f.get_derivatives();
        assert_eq!(f.set_states(&[0.0; STATES]), OK);
        assert_eq!(fmi2SetFMUstate(f.c, saved), OK);
        assert_eq!(f.get_states(), X.to_vec());
        assert_eq!(f.get_derivatives(), d);
        // In a fresh ME instance, from the bytes.
        let g = Fmu::new(fmi2_type::MODEL_EXCHANGE);
        let mut restored: Fmi2FmuState = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr(), size, &mut restored),
            OK
        );
        assert_eq!(fmi2SetFMUstate(g.c, restored), OK);
        assert_eq!(g.get_states(), X.to_vec());
        assert_eq!(g.get_derivatives(), d);
        // A Co-Simulation instance refuses a Model-Exchange state.
        let cs = Fmu::new(fmi2_type::CO_SIMULATION);
        let mut other: Fmi2FmuState = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(cs.c, bytes.as_ptr(), size, &mut other),
            OK
        );
        assert_eq!(fmi2SetFMUstate(cs.c, other), ERR);
        assert!(cs
            .last()
            .text
            .contains("saved by a Model Exchange instance"));
    }
}
