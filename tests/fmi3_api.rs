//! The exported FMI 3.0 functions, called directly from the rlib (plain
//! Rust `extern "C"` functions, the same code as in `TRMS.so`): the
//! instantiation checks, the state machine (functions refused in the
//! states the standard forbids, a table written here from FMI 3.0 section
//! 2.3.1), Co-Simulation steps bit-identical to the fmi2 ones, adjoint
//! derivatives equal to the transposed directional ones and to central
//! differences, FMU states (round trip, serialized, refused across
//! standards), the structural parameter `model` in Configuration Mode, and
//! refusals of NULL, NaN, wrong value references, types and lengths.

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::fmi3::exports::*;
use trms::fmi3::types::*;
use trms::variables::model_description::guid;
use trms::variables::table;

mod common;

const OK: Fmi3Status = Fmi3Status::Ok;
const ERR: Fmi3Status = Fmi3Status::Error;

fn vr(name: &str) -> u32 {
    table()
        .into_iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .value_reference
}

/// The messages an instance logged: (status, category, text).
#[derive(Default)]
struct Log(Mutex<Vec<(Fmi3Status, String, String)>>);

impl Log {
    fn last(&self) -> String {
        self.0
            .lock()
            .unwrap()
            .last()
            .map(|m| m.2.clone())
            .unwrap_or_default()
    }
    fn errors(&self) -> Vec<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .filter(|m| m.0 == ERR)
            .map(|m| m.2.clone())
            .collect()
    }
}

unsafe extern "C" fn capture(
    env: Fmi3InstanceEnvironment,
    status: Fmi3Status,
    category: Fmi3String,
    message: Fmi3String,
) {
    // SAFETY: `env` is the Log this test passed; the strings are the
    // FMU's, valid during the call.
    let log = unsafe { &*env.cast::<Log>() };
    let text = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    log.0
        .lock()
        .unwrap()
        .push((status, text(category), text(message)));
}

/// An fmi3 instance with its log.
struct Fmu {
    c: Fmi3Instance,
    log: Box<Log>,
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi3FreeInstance(self.c) };
    }
}

fn cs() -> Fmu {
    let log: Box<Log> = Box::default();
    let name = CString::new("cs3").unwrap();
    let token = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            false,
            false,
            null(),
            0,
            (&*log as *const Log).cast_mut().cast::<c_void>(),
            Some(capture),
            None,
        )
    };
    assert!(!c.is_null(), "{:?}", log.errors());
    Fmu { c, log }
}

fn me() -> Fmu {
    let log: Box<Log> = Box::default();
    let name = CString::new("me3").unwrap();
    let token = CString::new(guid()).unwrap();
    let c = unsafe {
        fmi3InstantiateModelExchange(
            name.as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            (&*log as *const Log).cast_mut().cast::<c_void>(),
            Some(capture),
        )
    };
    assert!(!c.is_null(), "{:?}", log.errors());
    Fmu { c, log }
}

fn initialize(f: &Fmu) {
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(f.c, false, 0.0, 0.0, false, 0.0),
            OK
        );
        assert_eq!(fmi3ExitInitializationMode(f.c), OK);
    }
}

fn set(f: &Fmu, names: &[&str], values: &[f64]) -> Fmi3Status {
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    unsafe { fmi3SetFloat64(f.c, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) }
}

fn get(f: &Fmu, names: &[&str]) -> Vec<f64> {
    let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
    let mut out = vec![f64::NAN; vrs.len()];
    let status =
        unsafe { fmi3GetFloat64(f.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) };
    assert_eq!(status, OK, "{}", f.log.last());
    out
}

fn step(f: &Fmu, t: f64, h: f64) -> Fmi3Status {
    let (mut event, mut terminate, mut early, mut last) = (true, true, true, f64::NAN);
    let status = unsafe {
        fmi3DoStep(
            f.c,
            t,
            h,
            false,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
    };
    if status == OK {
        // FMI 3.0 section 4.2.1: no event, no termination, no early
        // return, the step done whole.
        assert!(!event && !terminate && !early);
        // The FMU's own time (it adds h to its time; t + h of the test
        // may differ in the last bit).
        assert!(
            (last - (t + h)).abs() <= 1e-12 * (t + h).abs().max(1.0),
            "{last} vs {}",
            t + h
        );
    }
    status
}

const STATES: [&str; 8] = [
    "pitch", "yaw", "p_theta", "p_psi", "h_m", "h_t", "i_m", "i_t",
];

#[test]
fn version_and_instantiation_checks() {
    assert_eq!(
        unsafe { CStr::from_ptr(fmi3GetVersion()) }
            .to_str()
            .unwrap(),
        "3.0"
    );
    let log: Box<Log> = Box::default();
    let env = (&*log as *const Log).cast_mut().cast::<c_void>();
    let name = CString::new("x").unwrap();
    let bad = CString::new("{not-the-token}").unwrap();
    let token = CString::new(guid()).unwrap();
    let empty = CString::new("").unwrap();
    unsafe {
        let me = |n: *const c_char, t: *const c_char| {
            fmi3InstantiateModelExchange(n, t, null(), false, false, env, Some(capture))
        };
        assert!(me(name.as_ptr(), bad.as_ptr()).is_null());
        assert!(log.last().contains("instantiationToken"), "{}", log.last());
        assert!(me(name.as_ptr(), null()).is_null());
        assert!(me(null(), token.as_ptr()).is_null());
        assert!(me(empty.as_ptr(), token.as_ptr()).is_null());
        assert!(log.last().contains("instanceName is empty"));
        // Event mode in Co-Simulation is refused (hasEventMode false).
        let c = fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            true,
            false,
            null(),
            0,
            env,
            Some(capture),
            None,
        );
        assert!(c.is_null());
        assert!(log.last().contains("eventModeUsed"), "{}", log.last());
        // Scheduled Execution: NULL with a reason.
        let c = fmi3InstantiateScheduledExecution(
            name.as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            env,
            Some(capture),
            None,
            None,
            None,
        );
        assert!(c.is_null());
        assert!(log.last().contains("Scheduled Execution"), "{}", log.last());
        // A NULL or foreign instance is refused, never dereferenced as ours.
        assert_eq!(fmi3Reset(null_mut()), ERR);
        let fmi2 = common::running_instance("fmi2");
        assert_eq!(
            fmi3Reset(fmi2),
            ERR,
            "an fmi2 component is no fmi3 instance"
        );
        fmi2FreeInstance(fmi2);
    }
}

/// Co-Simulation steps of the fmi3 face and of fmi2 on the same inputs:
/// the same integrator, so the same bits (step and sine cases).
#[test]
fn co_simulation_is_bit_identical_to_fmi2() {
    let f3 = cs();
    initialize(&f3);
    let c2 = common::running_instance("fmi2");
    let (h, n) = (0.01, 300);
    let vrs: Vec<u32> = STATES.iter().map(|s| vr(s)).collect();
    for k in 0..n {
        let t = k as f64 * h;
        let u = if t < 1.5 {
            [1.2, 0.0]
        } else {
            let s = 2.5 * (2.0 * std::f64::consts::PI * t).sin();
            [s, s]
        };
        assert_eq!(set(&f3, &["Um", "Ut"], &u), OK);
        assert_eq!(step(&f3, t, h), OK, "{}", f3.log.last());
        let mut x2 = [0.0; 8];
        unsafe {
            assert_eq!(
                fmi2SetReal(c2, common::INPUTS.as_ptr(), 2, u.as_ptr()),
                Fmi2Status::Ok
            );
            assert_eq!(fmi2DoStep(c2, t, h, FMI2_TRUE), Fmi2Status::Ok);
            assert_eq!(
                fmi2GetReal(c2, vrs.as_ptr(), 8, x2.as_mut_ptr()),
                Fmi2Status::Ok
            );
        }
        let x3 = get(&f3, &STATES);
        for (a, b) in x3.iter().zip(x2) {
            assert_eq!(a.to_bits(), b.to_bits(), "t = {t}: {x3:?} vs {x2:?}");
        }
    }
    // The plant moved (the comparison is not of two resting states).
    assert!(get(&f3, &["pitch"])[0].abs() > 0.05);
    unsafe { fmi2FreeInstance(c2) };
}

/// The states each function is allowed in, from FMI 3.0 section 2.3.1's
/// state machine (and sections 3.2, 4.2), for the states a Co-Simulation
/// and a Model-Exchange instance of this FMU reach.
#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    Configuration,
    Initialization,
    Step,
    Event,
    Continuous,
    Terminated,
}

/// An instance of `me` or CS driven into `state`.
fn in_state(model_exchange: bool, state: S) -> Fmu {
    let f = if model_exchange { me() } else { cs() };
    unsafe {
        match state {
            S::Instantiated => {}
            S::Configuration => assert_eq!(fmi3EnterConfigurationMode(f.c), OK),
            S::Initialization => assert_eq!(
                fmi3EnterInitializationMode(f.c, false, 0.0, 0.0, false, 0.0),
                OK
            ),
            S::Step | S::Event => initialize(&f),
            S::Continuous => {
                initialize(&f);
                assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK);
            }
            S::Terminated => {
                initialize(&f);
                assert_eq!(fmi3Terminate(f.c), OK);
            }
        }
    }
    f
}

#[test]
fn every_function_is_refused_where_the_state_machine_forbids_it() {
    type Call = fn(&Fmu) -> Fmi3Status;
    let um = [vr("Um")];
    let calls: Vec<(&str, Call, &[S], &[S])> = vec![
        // (function, call with valid arguments, CS states, ME states)
        (
            "EnterInitializationMode",
            |f| unsafe { fmi3EnterInitializationMode(f.c, false, 0.0, 0.0, false, 0.0) },
            &[S::Instantiated],
            &[S::Instantiated],
        ),
        (
            "ExitInitializationMode",
            |f| unsafe { fmi3ExitInitializationMode(f.c) },
            &[S::Initialization],
            &[S::Initialization],
        ),
        (
            "EnterConfigurationMode",
            |f| unsafe { fmi3EnterConfigurationMode(f.c) },
            &[S::Instantiated],
            &[S::Instantiated],
        ),
        (
            "ExitConfigurationMode",
            |f| unsafe { fmi3ExitConfigurationMode(f.c) },
            &[S::Configuration],
            &[S::Configuration],
        ),
        ("DoStep", |f| step(f, 0.0, 0.01), &[S::Step], &[]),
        (
            "Terminate",
            |f| unsafe { fmi3Terminate(f.c) },
            &[S::Step],
            &[S::Event, S::Continuous],
        ),
        (
            "EnterContinuousTimeMode",
            |f| unsafe { fmi3EnterContinuousTimeMode(f.c) },
            &[],
            &[S::Event],
        ),
        (
            "EnterEventMode",
            |f| unsafe { fmi3EnterEventMode(f.c) },
            &[],
            &[S::Continuous],
        ),
        (
            "SetContinuousStates",
            |f| {
                let x = [0.0; 8];
                unsafe { fmi3SetContinuousStates(f.c, x.as_ptr(), 8) }
            },
            &[],
            &[S::Continuous],
        ),
        (
            "CompletedIntegratorStep",
            |f| {
                let (mut a, mut b) = (true, true);
                unsafe { fmi3CompletedIntegratorStep(f.c, false, &mut a, &mut b) }
            },
            &[],
            &[S::Continuous],
        ),
        (
            "UpdateDiscreteStates",
            |f| {
                let (mut a, mut b, mut c, mut d, mut e, mut t) =
                    (true, true, true, true, true, 0.0);
                unsafe {
                    fmi3UpdateDiscreteStates(f.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut t)
                }
            },
            &[],
            &[S::Event],
        ),
        (
            "GetFloat64(pitch)",
            |f| {
                let (v, mut x) = ([vr("pitch")], [0.0]);
                unsafe { fmi3GetFloat64(f.c, v.as_ptr(), 1, x.as_mut_ptr(), 1) }
            },
            &[S::Initialization, S::Step, S::Terminated],
            &[S::Initialization, S::Event, S::Continuous, S::Terminated],
        ),
        (
            "SetFloat64(Um)",
            |f| {
                let v = [vr("Um")];
                unsafe { fmi3SetFloat64(f.c, v.as_ptr(), 1, [0.5].as_ptr(), 1) }
            },
            &[S::Instantiated, S::Initialization, S::Step],
            &[S::Instantiated, S::Initialization, S::Event, S::Continuous],
        ),
        (
            "GetDirectionalDerivative",
            |f| {
                let (u, k, mut out) = ([vr("der(pitch)")], [vr("p_theta")], [0.0]);
                unsafe {
                    fmi3GetDirectionalDerivative(
                        f.c,
                        u.as_ptr(),
                        1,
                        k.as_ptr(),
                        1,
                        [1.0].as_ptr(),
                        1,
                        out.as_mut_ptr(),
                        1,
                    )
                }
            },
            &[S::Initialization, S::Step, S::Terminated],
            &[S::Initialization, S::Event, S::Continuous, S::Terminated],
        ),
    ];
    let _ = um;
    let all = [
        S::Instantiated,
        S::Configuration,
        S::Initialization,
        S::Step,
        S::Event,
        S::Continuous,
        S::Terminated,
    ];
    for model_exchange in [false, true] {
        for state in all {
            let reached = if model_exchange {
                state != S::Step
            } else {
                !matches!(state, S::Event | S::Continuous)
            };
            if !reached {
                continue;
            }
            for (name, call, cs_states, me_states) in &calls {
                let allowed = if model_exchange { me_states } else { cs_states };
                let f = in_state(model_exchange, state);
                let status = call(&f);
                if allowed.contains(&state) {
                    assert_eq!(
                        status,
                        OK,
                        "{name} in {state:?} (ME {model_exchange}): {}",
                        f.log.last()
                    );
                } else {
                    assert_eq!(
                        status, ERR,
                        "{name} in {state:?} (ME {model_exchange}) must be refused"
                    );
                    let last = f.log.last();
                    assert!(
                        last.contains("Illegal call sequence")
                            || last.contains("cannot be set")
                            || last.contains("only structural parameters")
                            // Step Mode -> Reconfiguration Mode: legal only
                            // with tunable structural parameters (none).
                            || last.contains("no tunable structural parameter")
                            // Step Mode -> Event Mode: only with event mode.
                            || last.contains("hasEventMode is false"),
                        "{name} in {state:?}: {last}"
                    );
                }
            }
        }
    }
}

/// Adjoint derivatives: J^T w from fmi3GetAdjointDerivative equals the
/// transpose of J built column by column from fmi3GetDirectionalDerivative
/// (to rounding), and J equals central differences of the derivatives and
/// outputs the FMU reports (1e-6 relative), at a moving point of an ME
/// instance with every known a state or input.
#[test]
fn adjoint_is_the_transposed_directional_derivative_and_matches_differences() {
    let f = me();
    initialize(&f);
    unsafe { assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK) };
    let x0 = [0.3, -0.2, 0.004, -0.002, 0.03, -0.004, 0.8, -0.3];
    let u0 = [1.1, -0.7];
    unsafe { assert_eq!(fmi3SetContinuousStates(f.c, x0.as_ptr(), 8), OK) };
    assert_eq!(set(&f, &["Um", "Ut"], &u0), OK);
    let der: Vec<String> = STATES.iter().map(|s| format!("der({s})")).collect();
    let mut unknown_names: Vec<&str> = der.iter().map(String::as_str).collect();
    unknown_names.extend([
        "pitch_rate",
        "omega_main",
        "i_tail",
        "thrust_main",
        "stored_energy",
    ]);
    let mut known_names: Vec<&str> = STATES.to_vec();
    known_names.extend(["Um", "Ut"]);
    let unknowns: Vec<u32> = unknown_names.iter().map(|n| vr(n)).collect();
    let knowns: Vec<u32> = known_names.iter().map(|n| vr(n)).collect();
    let (nu, nk) = (unknowns.len(), knowns.len());
    // J, column by column.
    let mut jac = vec![vec![0.0; nk]; nu];
    for j in 0..nk {
        let mut col = vec![0.0; nu];
        let status = unsafe {
            fmi3GetDirectionalDerivative(
                f.c,
                unknowns.as_ptr(),
                nu,
                knowns[j..].as_ptr(),
                1,
                [1.0].as_ptr(),
                1,
                col.as_mut_ptr(),
                nu,
            )
        };
        assert_eq!(status, OK, "{}", f.log.last());
        for i in 0..nu {
            jac[i][j] = col[i];
        }
    }
    let w: Vec<f64> = (0..nu)
        .map(|i| ((i * 7 + 3) % 11) as f64 / 5.0 - 1.0)
        .collect();
    let mut adjoint = vec![f64::NAN; nk];
    let status = unsafe {
        fmi3GetAdjointDerivative(
            f.c,
            unknowns.as_ptr(),
            nu,
            knowns.as_ptr(),
            nk,
            w.as_ptr(),
            nu,
            adjoint.as_mut_ptr(),
            nk,
        )
    };
    assert_eq!(status, OK, "{}", f.log.last());
    for j in 0..nk {
        let expected: f64 = (0..nu).map(|i| jac[i][j] * w[i]).sum();
        let scale: f64 = (0..nu)
            .map(|i| (jac[i][j] * w[i]).abs())
            .sum::<f64>()
            .max(1e-300);
        assert!(
            (adjoint[j] - expected).abs() <= 1e-14 * scale,
            "known {}: {} vs {expected}",
            known_names[j],
            adjoint[j]
        );
    }
    // Central differences of what the FMU reports.
    let read = |x: &[f64; 8], u: &[f64; 2]| -> Vec<f64> {
        unsafe { assert_eq!(fmi3SetContinuousStates(f.c, x.as_ptr(), 8), OK) };
        assert_eq!(set(&f, &["Um", "Ut"], u), OK);
        let mut values = vec![0.0; 8];
        unsafe {
            assert_eq!(
                fmi3GetContinuousStateDerivatives(f.c, values.as_mut_ptr(), 8),
                OK
            )
        };
        values.extend(get(&f, &unknown_names[8..]));
        values
    };
    for j in 0..nk {
        let step = 1e-6 * if j < 8 { x0[j].abs().max(1e-3) } else { 1.0 };
        let (mut xp, mut xm, mut up, mut um) = (x0, x0, u0, u0);
        if j < 8 {
            xp[j] += step;
            xm[j] -= step;
        } else {
            up[j - 8] += step;
            um[j - 8] -= step;
        }
        let (p, m) = (read(&xp, &up), read(&xm, &um));
        let column_norm = (0..nu).map(|i| jac[i][j].abs()).fold(0.0, f64::max);
        for i in 0..nu {
            let fd = (p[i] - m[i]) / (2.0 * step);
            assert!(
                (fd - jac[i][j]).abs() <= 1e-6 * column_norm.max(1e-9) + 1e-9,
                "d {} / d {}: analytic {} vs central difference {fd}",
                unknown_names[i],
                known_names[j],
                jac[i][j]
            );
        }
    }
}

#[test]
fn fmu_states_round_trip_and_refuse_the_other_standard() {
    let f = cs();
    initialize(&f);
    assert_eq!(set(&f, &["Um"], &[1.5]), OK);
    assert_eq!(step(&f, 0.0, 0.1), OK);
    let mut state: Fmi3FmuState = null_mut();
    unsafe { assert_eq!(fmi3GetFMUState(f.c, &mut state), OK) };
    assert_eq!(step(&f, 0.1, 0.1), OK);
    let after = get(&f, &STATES);
    // Restored in memory: the same step gives the same bits.
    unsafe { assert_eq!(fmi3SetFMUState(f.c, state), OK) };
    assert_eq!(step(&f, 0.1, 0.1), OK);
    assert_eq!(get(&f, &STATES), after);
    // Serialized and back.
    let mut size = 0;
    unsafe { assert_eq!(fmi3SerializedFMUStateSize(f.c, state, &mut size), OK) };
    let mut bytes = vec![0u8; size];
    unsafe {
        assert_eq!(
            fmi3SerializeFMUState(f.c, state, bytes.as_mut_ptr(), size),
            OK
        )
    };
    let mut copy: Fmi3FmuState = null_mut();
    unsafe {
        assert_eq!(
            fmi3DeserializeFMUState(f.c, bytes.as_ptr(), size, &mut copy),
            OK
        );
        assert_eq!(fmi3SetFMUState(f.c, copy), OK);
    }
    assert_eq!(step(&f, 0.1, 0.1), OK);
    assert_eq!(get(&f, &STATES), after);
    // A corrupted byte is refused.
    let mut bad = bytes.clone();
    bad[size / 2] ^= 1;
    let mut none: Fmi3FmuState = null_mut();
    unsafe {
        assert_eq!(
            fmi3DeserializeFMUState(f.c, bad.as_ptr(), size, &mut none),
            ERR
        )
    };
    unsafe { assert_eq!(fmi3Reset(f.c), OK) };
    // An FMI 2.0 instance refuses the FMI 3.0 bytes, naming the standard.
    let c2 = common::running_instance("fmi2");
    let mut s2: Fmi2FmuState = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(c2, bytes.as_ptr().cast(), size, &mut s2),
            Fmi2Status::Error
        );
        // And the FMI 3.0 instance refuses FMI 2.0 bytes.
        assert_eq!(fmi2GetFMUstate(c2, &mut s2), Fmi2Status::Ok);
        let mut n2 = 0;
        assert_eq!(fmi2SerializedFMUstateSize(c2, s2, &mut n2), Fmi2Status::Ok);
        let mut b2 = vec![0u8; n2];
        assert_eq!(
            fmi2SerializeFMUstate(c2, s2, b2.as_mut_ptr().cast(), n2),
            Fmi2Status::Ok
        );
        let mut s3: Fmi3FmuState = null_mut();
        assert_eq!(fmi3DeserializeFMUState(f.c, b2.as_ptr(), n2, &mut s3), ERR);
        assert!(
            f.log.last().contains("FMI 2.0 instance") && f.log.last().contains("FMI 3.0"),
            "{}",
            f.log.last()
        );
        fmi2FreeInstance(c2);
        // Freeing: ours is freed and NULLed, a foreign pointer refused.
        assert_eq!(fmi3FreeFMUState(f.c, &mut state), OK);
        assert!(state.is_null());
        let mut foreign = 0x1000 as Fmi3FmuState;
        assert_eq!(fmi3FreeFMUState(f.c, &mut foreign), ERR);
    }
}

#[test]
fn the_full_model_is_chosen_in_configuration_mode() {
    let model = [vr("model")];
    let full = CString::new("full").unwrap();
    let f = cs();
    unsafe {
        assert_eq!(fmi3EnterConfigurationMode(f.c), OK);
        // Only structural parameters may be set here.
        assert_eq!(set(&f, &["Um"], &[1.0]), ERR);
        assert!(
            f.log.last().contains("Configuration Mode"),
            "{}",
            f.log.last()
        );
        assert_eq!(fmi3Reset(f.c), OK);
        assert_eq!(fmi3EnterConfigurationMode(f.c), OK);
        assert_eq!(
            fmi3SetString(f.c, model.as_ptr(), 1, [full.as_ptr()].as_ptr(), 1),
            OK
        );
        assert_eq!(fmi3ExitConfigurationMode(f.c), OK);
        let mut value: Fmi3String = null();
        assert_eq!(
            fmi3GetString(f.c, model.as_ptr(), 1, &mut value, 1),
            ERR,
            "not in Instantiated"
        );
        assert_eq!(fmi3Reset(f.c), OK);
        assert_eq!(fmi3EnterConfigurationMode(f.c), OK);
        assert_eq!(
            fmi3SetString(f.c, model.as_ptr(), 1, [full.as_ptr()].as_ptr(), 1),
            OK
        );
        assert_eq!(fmi3GetString(f.c, model.as_ptr(), 1, &mut value, 1), OK);
        assert_eq!(CStr::from_ptr(value).to_str().unwrap(), "full");
        assert_eq!(fmi3ExitConfigurationMode(f.c), OK);
    }
    initialize(&f);
    assert!(f.log.last().is_empty() || !f.log.last().contains("refused"));
    assert_eq!(set(&f, &["Um"], &[1.5]), OK);
    assert_eq!(step(&f, 0.0, 0.05), OK, "{}", f.log.last());
    unsafe {
        let mut value: Fmi3String = null();
        assert_eq!(fmi3GetString(f.c, model.as_ptr(), 1, &mut value, 1), OK);
        assert_eq!(CStr::from_ptr(value).to_str().unwrap(), "full");
        // A structural parameter is fixed once initialized.
        let reduced = CString::new("reduced").unwrap();
        assert_eq!(
            fmi3SetString(f.c, model.as_ptr(), 1, [reduced.as_ptr()].as_ptr(), 1),
            ERR
        );
    }
    // Model Exchange refuses the full model (its 8 states are fixed).
    let m = me();
    unsafe {
        assert_eq!(fmi3EnterConfigurationMode(m.c), OK);
        assert_eq!(
            fmi3SetString(m.c, model.as_ptr(), 1, [full.as_ptr()].as_ptr(), 1),
            ERR
        );
        assert!(m.log.last().contains("Model Exchange"), "{}", m.log.last());
    }
}

#[test]
fn null_nan_wrong_references_types_and_lengths_are_refused() {
    let f = cs();
    initialize(&f);
    let um = [vr("Um")];
    unsafe {
        // NaN: refused, the instance in Error; Reset brings it back.
        assert_eq!(
            fmi3SetFloat64(f.c, um.as_ptr(), 1, [f64::NAN].as_ptr(), 1),
            ERR
        );
        assert!(
            f.log.last().contains("not a finite number"),
            "{}",
            f.log.last()
        );
        assert_eq!(step(&f, 0.0, 0.01), ERR);
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        // A value reference of no Float64 variable.
        let mut x = [0.0];
        assert_eq!(
            fmi3GetFloat64(f.c, [9999].as_ptr(), 1, x.as_mut_ptr(), 1),
            ERR
        );
        assert!(f.log.last().contains("9999"));
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        // A Boolean row read as Float64, and a type the FMU has none of.
        let switch = [vr("armature_inductance.enabled")];
        assert_eq!(
            fmi3GetFloat64(f.c, switch.as_ptr(), 1, x.as_mut_ptr(), 1),
            ERR
        );
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        let mut y = [0f32];
        assert_eq!(fmi3GetFloat32(f.c, um.as_ptr(), 1, y.as_mut_ptr(), 1), ERR);
        assert!(
            f.log.last().contains("no Float32 variable"),
            "{}",
            f.log.last()
        );
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        let mut i = [0i32];
        assert_eq!(fmi3GetInt32(f.c, um.as_ptr(), 1, i.as_mut_ptr(), 1), ERR);
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        // nValues that does not match.
        let mut two = [0.0; 2];
        assert_eq!(
            fmi3GetFloat64(f.c, um.as_ptr(), 1, two.as_mut_ptr(), 2),
            ERR
        );
        assert!(f.log.last().contains("nValues"), "{}", f.log.last());
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        // NULL arrays and output pointers.
        assert_eq!(fmi3GetFloat64(f.c, null(), 1, x.as_mut_ptr(), 1), ERR);
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        let (mut a, mut b, mut c) = (false, false, false);
        assert_eq!(
            fmi3DoStep(f.c, 0.0, 0.01, false, &mut a, &mut b, &mut c, null_mut()),
            ERR
        );
        assert_eq!(fmi3Reset(f.c), OK);
        initialize(&f);
        // A Boolean setter reads bytes: any non-zero byte is true.
        let byte = [2u8];
        assert_eq!(
            fmi3SetBoolean(f.c, switch.as_ptr(), 1, byte.as_ptr(), 1),
            OK
        );
        let mut on = [false];
        assert_eq!(
            fmi3GetBoolean(f.c, switch.as_ptr(), 1, on.as_mut_ptr(), 1),
            OK
        );
        assert!(on[0]);
        // An empty call of a type without variables succeeds.
        assert_eq!(fmi3GetInt8(f.c, null(), 0, null_mut(), 0), OK);
        // Clocks: none.
        let mut tick = [0u8];
        assert_eq!(fmi3GetClock(f.c, um.as_ptr(), 1, tick.as_mut_ptr()), ERR);
    }
}

#[test]
fn model_exchange_reports_the_reduced_model() {
    let f = me();
    initialize(&f);
    unsafe {
        let mut n = 0;
        assert_eq!(fmi3GetNumberOfContinuousStates(f.c, &mut n), OK);
        assert_eq!(n, 8);
        assert_eq!(fmi3GetNumberOfEventIndicators(f.c, &mut n), OK);
        assert_eq!(n, 0);
        let mut x = [0.0; 8];
        assert_eq!(fmi3GetContinuousStates(f.c, x.as_mut_ptr(), 8), OK);
        // At rest: the derivatives vanish (docs/model.md section 4's rest
        // state of zero input).
        let mut d = [1.0; 8];
        assert_eq!(
            fmi3GetContinuousStateDerivatives(f.c, d.as_mut_ptr(), 8),
            OK
        );
        assert!(d.iter().all(|v| v.abs() < 1e-9), "{d:?}");
        // The wrong number of states is refused.
        assert_eq!(fmi3GetContinuousStates(f.c, x.as_mut_ptr(), 7), ERR);
    }
}
