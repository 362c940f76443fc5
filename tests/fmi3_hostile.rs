//! Hostile callers of the fmi3 functions: a seeded property test that
//! drives Co-Simulation and Model-Exchange instances with random call
//! sequences and random arguments (illegal states, NULL pointers, NaN,
//! wrong value references, types and lengths, corrupted serialized
//! states), and checks each answer against an independent model of FMI
//! 3.0's state machine (section 2.3.1) kept beside every instance.
//!
//! What must hold after every call: the process is alive; the status is
//! fmi3OK, Warning or Error only, and exactly the one the model predicts;
//! every Error was explained through the logger; no message reports a
//! caught panic; values read back are finite; after an error, fmi3Reset or
//! fmi3SetFMUState to a state saved earlier brings the instance back (and
//! steps follow, counted). One seed makes the same calls with the same
//! statuses (run twice and compared).
//!
//! Run length and seed: `TRMS_HOSTILE_CALLS` (default 200,000) and
//! `TRMS_HOSTILE_SEED` (default fixed).

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use trms::fmi3::exports::*;
use trms::fmi3::types::*;
use trms::variables::model_description::guid;
use trms::variables::{table, Access, Causality, Variable};

const OK: Fmi3Status = Fmi3Status::Ok;
const WARN: Fmi3Status = Fmi3Status::Warning;
const ERR: Fmi3Status = Fmi3Status::Error;

/// The model's view of an instance's state (FMI 3.0 section 2.3.1).
#[derive(Clone, Copy, Debug, PartialEq)]
enum St {
    Instantiated,
    Configuration,
    Initialization,
    Step,
    Event,
    Continuous,
    Terminated,
    Error,
}

/// The messages of one instance: (status, text).
#[derive(Default)]
struct Log(Mutex<Vec<(Fmi3Status, String)>>);

unsafe extern "C" fn capture(
    env: Fmi3InstanceEnvironment,
    status: Fmi3Status,
    category: Fmi3String,
    message: Fmi3String,
) {
    assert!(!category.is_null() && !message.is_null());
    // SAFETY: `env` is the test's Log; the strings valid during the call.
    let log = unsafe { &*env.cast::<Log>() };
    let text = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    log.0.lock().unwrap().push((status, text));
}

fn vr(name: &str) -> u32 {
    table()
        .into_iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .value_reference
}

/// One instance and what the model expects of it.
struct Subject {
    c: Fmi3Instance,
    log: Box<Log>,
    me: bool,
    state: St,
    time: f64,
    /// FMU states handed out, with the (state, time) each holds.
    saved: Vec<(Fmi3FmuState, St, f64)>,
    /// A serialized state and the (state, time) it holds.
    bytes: Option<(Vec<u8>, St, f64)>,
    /// An error happened since the last successful step.
    had_error: bool,
}

impl Subject {
    fn new(me: bool) -> Subject {
        let log: Box<Log> = Box::default();
        let env = (&*log as *const Log).cast_mut().cast::<c_void>();
        let name = CString::new(if me { "hostile-me" } else { "hostile-cs" }).unwrap();
        let token = CString::new(guid()).unwrap();
        let c = unsafe {
            if me {
                fmi3InstantiateModelExchange(
                    name.as_ptr(),
                    token.as_ptr(),
                    null(),
                    false,
                    false,
                    env,
                    Some(capture),
                )
            } else {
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
                    env,
                    Some(capture),
                    None,
                )
            }
        };
        assert!(!c.is_null());
        Subject {
            c,
            log,
            me,
            state: St::Instantiated,
            time: 0.0,
            saved: Vec::new(),
            bytes: None,
            had_error: false,
        }
    }
}

impl Drop for Subject {
    fn drop(&mut self) {
        unsafe { fmi3FreeInstance(self.c) };
    }
}

/// What one random call was, and what the model says it must answer.
struct Outcome {
    call: String,
    status: Fmi3Status,
    expected: &'static [Fmi3Status],
    null_instance: bool,
}

/// `allowed` and the arguments valid: OK (or Warning where a clamp may
/// warn); else Error.
fn expect(ok: bool, warn: bool) -> &'static [Fmi3Status] {
    match (ok, warn) {
        (true, true) => &[OK, WARN],
        (true, false) => &[OK],
        (false, _) => &[ERR],
    }
}

fn random_call(s: &mut Subject, rng: &mut ChaCha8Rng) -> Outcome {
    use St::*;
    let st = s.state;
    let running = matches!(st, Step | Event | Continuous);
    let c = if rng.random_bool(0.01) {
        null_mut()
    } else {
        s.c
    };
    let null_instance = c.is_null();
    // Half the calls move the life cycle on (so that instances run, fail
    // and recover often), half are any call at all.
    let pick = if rng.random_bool(0.5) {
        match st {
            Error => [6, 16][rng.random_range(0..2)],
            Instantiated => 2,
            Configuration => 1,
            Initialization => 3,
            Step => 4,
            Event => 11,
            Continuous => [12, 13, 14][rng.random_range(0..3)],
            Terminated => 6,
        }
    } else {
        rng.random_range(0..21)
    };
    if pick >= 19 {
        return derivative_call(s, c, rng, pick == 20);
    }
    // (call name, status, expected, next state if OK)
    let (call, status, ok, warn, next): (&str, Fmi3Status, bool, bool, Option<St>) = unsafe {
        match pick {
            0 => {
                let status = fmi3EnterConfigurationMode(c);
                (
                    "EnterConfigurationMode",
                    status,
                    st == Instantiated,
                    false,
                    Some(Configuration),
                )
            }
            1 => {
                let status = fmi3ExitConfigurationMode(c);
                (
                    "ExitConfigurationMode",
                    status,
                    st == Configuration,
                    false,
                    Some(Instantiated),
                )
            }
            2 => {
                let bad = rng.random_bool(0.2);
                let tol = if bad { f64::NAN } else { 1e-6 };
                let status = fmi3EnterInitializationMode(c, true, tol, 0.0, false, 0.0);
                (
                    "EnterInitializationMode",
                    status,
                    st == Instantiated && !bad,
                    false,
                    Some(Initialization),
                )
            }
            3 => {
                let status = fmi3ExitInitializationMode(c);
                let next = if s.me { Event } else { Step };
                (
                    "ExitInitializationMode",
                    status,
                    st == Initialization,
                    false,
                    Some(next),
                )
            }
            4 => {
                let kind = rng.random_range(0..5);
                let (t, h) = match kind {
                    0 => (s.time + 1.0, 0.01),
                    1 => (s.time, f64::NAN),
                    2 => (s.time, -0.01),
                    _ => (s.time, 0.01),
                };
                let null_out = rng.random_bool(0.05);
                let (mut a, mut b, mut e, mut last) = (true, true, true, f64::NAN);
                let last_ptr: *mut f64 = if null_out { null_mut() } else { &mut last };
                let status = fmi3DoStep(c, t, h, false, &mut a, &mut b, &mut e, last_ptr);
                let ok = st == Step && kind >= 3 && !null_out;
                if status == OK && !null_instance {
                    assert!(!a && !b && !e, "DoStep's outputs");
                    assert!(last.is_finite());
                    s.time = last;
                }
                ("DoStep", status, ok, false, Some(st))
            }
            5 => {
                let status = fmi3Terminate(c);
                ("Terminate", status, running, false, Some(Terminated))
            }
            6 => {
                let status = fmi3Reset(c);
                if status == OK {
                    s.time = 0.0;
                }
                ("Reset", status, true, false, Some(Instantiated))
            }
            7 => {
                let x = match rng.random_range(0..6) {
                    0 => f64::NAN,
                    1 => f64::INFINITY,
                    2 => 7.0,
                    _ => rng.random_range(-2.5..2.5),
                };
                let v = [vr("Um")];
                let status = fmi3SetFloat64(c, v.as_ptr(), 1, [x].as_ptr(), 1);
                let allowed = matches!(
                    st,
                    Instantiated | Initialization | Step | Event | Continuous
                );
                (
                    "SetFloat64(Um)",
                    status,
                    allowed && x.is_finite(),
                    x.abs() > 2.5,
                    Some(st),
                )
            }
            8 => {
                let wrong = rng.random_bool(0.2);
                let v = [if wrong { 9999 } else { vr("pitch") }];
                let n = if rng.random_bool(0.1) { 2 } else { 1 };
                let mut out = [f64::NAN; 2];
                let status = fmi3GetFloat64(c, v.as_ptr(), 1, out.as_mut_ptr(), n);
                if status == OK {
                    assert!(out[0].is_finite());
                }
                let allowed = matches!(
                    st,
                    Initialization | Step | Event | Continuous | Terminated | Error
                );
                (
                    "GetFloat64(pitch)",
                    status,
                    allowed && !wrong && n == 1,
                    false,
                    Some(st),
                )
            }
            9 => {
                let v = [vr("Um")];
                let mut out = [0i64];
                let status = fmi3GetInt64(c, v.as_ptr(), 1, out.as_mut_ptr(), 1);
                ("GetInt64", status, false, false, None)
            }
            10 => {
                let model = [vr("model")];
                let reduced = CString::new("reduced").unwrap();
                let bogus = CString::new("huge").unwrap();
                let bad = rng.random_bool(0.2);
                let value: *const c_char = if bad {
                    bogus.as_ptr()
                } else {
                    reduced.as_ptr()
                };
                let status = fmi3SetString(c, model.as_ptr(), 1, [value].as_ptr(), 1);
                (
                    "SetString(model)",
                    status,
                    matches!(st, Instantiated | Configuration) && !bad,
                    false,
                    Some(st),
                )
            }
            11 => {
                let status = fmi3EnterContinuousTimeMode(c);
                (
                    "EnterContinuousTimeMode",
                    status,
                    s.me && st == Event,
                    false,
                    Some(Continuous),
                )
            }
            12 => {
                let status = fmi3EnterEventMode(c);
                (
                    "EnterEventMode",
                    status,
                    s.me && st == Continuous,
                    false,
                    Some(Event),
                )
            }
            13 => {
                let n = if rng.random_bool(0.2) { 7 } else { 8 };
                let nan = rng.random_bool(0.1);
                let mut x = [0.1, -0.1, 0.001, 0.0, 0.02, 0.001, 0.3, -0.1];
                if nan {
                    x[3] = f64::NAN;
                }
                let status = fmi3SetContinuousStates(c, x.as_ptr(), n);
                (
                    "SetContinuousStates",
                    status,
                    s.me && st == Continuous && n == 8 && !nan,
                    false,
                    Some(st),
                )
            }
            14 => {
                let mut d = [f64::NAN; 8];
                let status = fmi3GetContinuousStateDerivatives(c, d.as_mut_ptr(), 8);
                if status == OK {
                    assert!(d.iter().all(|x| x.is_finite()));
                }
                let allowed =
                    s.me && matches!(st, Initialization | Event | Continuous | Terminated | Error);
                (
                    "GetContinuousStateDerivatives",
                    status,
                    allowed,
                    false,
                    Some(st),
                )
            }
            15 => {
                let mut p: Fmi3FmuState = null_mut();
                let status = fmi3GetFMUState(c, &mut p);
                let allowed = st != Configuration;
                if status == OK && !null_instance {
                    s.saved.push((p, st, s.time));
                }
                ("GetFMUState", status, allowed, false, Some(st))
            }
            16 => {
                // A saved state (if any), or a foreign pointer.
                let foreign = s.saved.is_empty() || rng.random_bool(0.1);
                let (p, saved_state, saved_time) = if foreign {
                    (0x10 as Fmi3FmuState, st, s.time)
                } else {
                    s.saved[rng.random_range(0..s.saved.len())]
                };
                let status = fmi3SetFMUState(c, p);
                let ok = st != Configuration && !foreign;
                if status == OK && !null_instance {
                    s.time = saved_time;
                }
                ("SetFMUState", status, ok, false, Some(saved_state))
            }
            17 => {
                // Serialize a saved state, then deserialize it whole or
                // with one bit flipped.
                let Some(&(p, saved_state, saved_time)) = s.saved.last() else {
                    let status = fmi3SerializedFMUStateSize(c, 0x10 as Fmi3FmuState, &mut 0);
                    return finish(
                        s,
                        "SerializedFMUStateSize(foreign)",
                        status,
                        expect(false, false),
                        None,
                        null_instance,
                    );
                };
                let mut size = 0;
                let status = fmi3SerializedFMUStateSize(c, p, &mut size);
                if status != OK {
                    return finish(
                        s,
                        "SerializedFMUStateSize",
                        status,
                        expect(st != Configuration, false),
                        Some(st),
                        null_instance,
                    );
                }
                let mut bytes = vec![0u8; size];
                let status = fmi3SerializeFMUState(c, p, bytes.as_mut_ptr(), size);
                assert_eq!(status, OK);
                s.bytes = Some((bytes, saved_state, saved_time));
                ("SerializeFMUState", status, true, false, Some(st))
            }
            _ => {
                let Some((mut bytes, saved_state, saved_time)) = s.bytes.clone() else {
                    let mut p: Fmi3FmuState = null_mut();
                    let status = fmi3DeserializeFMUState(c, null(), 10, &mut p);
                    return finish(
                        s,
                        "DeserializeFMUState(NULL)",
                        status,
                        expect(false, false),
                        None,
                        null_instance,
                    );
                };
                let flip = rng.random_bool(0.3);
                if flip {
                    let k = rng.random_range(0..bytes.len());
                    bytes[k] ^= 1 << rng.random_range(0..8);
                }
                let mut p: Fmi3FmuState = null_mut();
                let status = fmi3DeserializeFMUState(c, bytes.as_ptr(), bytes.len(), &mut p);
                if status == OK && !null_instance {
                    s.saved.push((p, saved_state, saved_time));
                }
                (
                    "DeserializeFMUState",
                    status,
                    st != Configuration && !flip,
                    false,
                    Some(st),
                )
            }
        }
    };
    finish(s, call, status, expect(ok, warn), next, null_instance)
}

/// fmi3GetDirectionalDerivative (or, `adjoint`, fmi3GetAdjointDerivative)
/// with random unknowns, knowns and seeds: valid in Initialization, Event,
/// Continuous-Time and Step Mode, Terminated and Error (FMI 3.0 section
/// 2.3.1), with outputs or state derivatives as unknowns, inputs or
/// continuous states as knowns, finite seeds and nSeed/nSensitivity equal
/// to the lengths they stand for (nKnowns and nUnknowns, swapped for the
/// adjoint). An accepted call writes finite sensitivities.
fn derivative_call(
    s: &mut Subject,
    c: Fmi3Instance,
    rng: &mut ChaCha8Rng,
    adjoint: bool,
) -> Outcome {
    use St::*;
    let rows = table();
    let pick = |rng: &mut ChaCha8Rng, wanted: &dyn Fn(&Variable) -> bool| -> u32 {
        if rng.random_bool(0.2) {
            return [9999, u32::MAX, vr("Jmrz"), vr("Um"), vr("pitch")][rng.random_range(0..5)];
        }
        let fit: Vec<u32> = rows
            .iter()
            .filter(|v| wanted(v))
            .map(|v| v.value_reference)
            .collect();
        fit[rng.random_range(0..fit.len())]
    };
    let unknown = |v: &Variable| {
        matches!(
            v.access,
            Access::Output(_) | Access::Derivative(_) | Access::FullOutput(_)
        ) || (matches!(v.access, Access::State(_)) && v.causality == Causality::Output)
    };
    let known = |v: &Variable| matches!(v.access, Access::Input(_) | Access::State(_));
    let row = |vr: u32| rows.iter().find(|v| v.value_reference == vr);
    let unknowns: Vec<u32> = (0..rng.random_range(0..4))
        .map(|_| pick(rng, &unknown))
        .collect();
    let knowns: Vec<u32> = (0..rng.random_range(0..3))
        .map(|_| pick(rng, &known))
        .collect();
    let (n_seed, n_sensitivity) = if adjoint {
        (unknowns.len(), knowns.len())
    } else {
        (knowns.len(), unknowns.len())
    };
    let mut seed: Vec<f64> = (0..n_seed)
        .map(|_| {
            if rng.random_bool(0.1) {
                f64::NAN
            } else {
                rng.random_range(-1.0..1.0)
            }
        })
        .collect();
    let wrong_length = rng.random_bool(0.1);
    let n_seed_passed = if wrong_length { n_seed + 1 } else { n_seed };
    seed.push(0.0);
    let mut out = vec![f64::NAN; n_sensitivity + 1];
    let valid = unknowns.iter().all(|&r| row(r).is_some_and(unknown))
        && knowns.iter().all(|&r| row(r).is_some_and(known))
        && seed[..n_seed].iter().all(|x| x.is_finite())
        && !wrong_length;
    let allowed = matches!(
        s.state,
        Initialization | Event | Continuous | Step | Terminated | Error
    );
    // SAFETY: arrays at least as long as the lengths passed.
    let status = unsafe {
        let f = if adjoint {
            fmi3GetAdjointDerivative
        } else {
            fmi3GetDirectionalDerivative
        };
        f(
            c,
            unknowns.as_ptr(),
            unknowns.len(),
            knowns.as_ptr(),
            knowns.len(),
            seed.as_ptr(),
            n_seed_passed,
            out.as_mut_ptr(),
            n_sensitivity,
        )
    };
    if status == OK && !c.is_null() {
        assert!(
            out[..n_sensitivity].iter().all(|x| x.is_finite()),
            "sensitivities {out:?}"
        );
    }
    // In Error the instance may hold no point to differentiate at.
    let expected: &'static [Fmi3Status] = match (allowed && valid, s.state) {
        (true, Error) => &[OK, ERR],
        (ok, _) => expect(ok, false),
    };
    let call = if adjoint {
        "GetAdjointDerivative"
    } else {
        "GetDirectionalDerivative"
    };
    let null_instance = c.is_null();
    let state = s.state;
    finish(s, call, status, expected, Some(state), null_instance)
}

/// Records a call's outcome and moves the model: to `next` on success, to
/// Error on failure; a NULL instance changes nothing.
fn finish(
    s: &mut Subject,
    call: &str,
    status: Fmi3Status,
    expected: &'static [Fmi3Status],
    next: Option<St>,
    null_instance: bool,
) -> Outcome {
    let expected = if null_instance { &[ERR][..] } else { expected };
    if !null_instance {
        if status == ERR {
            s.state = St::Error;
        } else if let Some(n) = next {
            s.state = n;
        }
    }
    Outcome {
        call: call.to_string(),
        status,
        expected,
        null_instance,
    }
}

/// What a campaign did: the statuses in order, the recoveries from an
/// error to a step, the directional and adjoint derivatives answered OK.
struct Tally {
    statuses: Vec<Fmi3Status>,
    recovered: usize,
    derivatives: usize,
}

/// A campaign of `calls` calls from `seed`.
fn campaign(seed: u64, calls: usize) -> Tally {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut subjects = [Subject::new(false), Subject::new(true)];
    let mut statuses = Vec::with_capacity(calls);
    let mut recovered = 0;
    let mut derivatives = 0;
    let mut history: Vec<String> = Vec::new();
    for n in 0..calls {
        let k = rng.random_range(0..2);
        let s = &mut subjects[k];
        let errors_before = s.log.0.lock().unwrap().len();
        let o = random_call(s, &mut rng);
        history.push(format!(
            "{n}: {} {} -> {:?}",
            if s.me { "ME" } else { "CS" },
            o.call,
            o.status
        ));
        if history.len() > 12 {
            history.remove(0);
        }
        assert!(
            o.expected.contains(&o.status),
            "seed {seed}, call {n}: {} answered {:?}, the model expects {:?}; last calls:\n{}\nlast message: {:?}",
            o.call,
            o.status,
            o.expected,
            history.join("\n"),
            s.log.0.lock().unwrap().last()
        );
        {
            let log = s.log.0.lock().unwrap();
            assert!(
                log.iter().all(|(_, m)| !m.contains("caught panic")),
                "a panic was caught: {:?}",
                log.last()
            );
            // Every error of an instance is explained (a NULL instance
            // has no logger).
            if o.status == ERR && !o.null_instance {
                assert!(log.len() > errors_before, "unlogged error of {}", o.call);
            }
        }
        if o.status == ERR && !o.null_instance {
            s.had_error = true;
        }
        if o.call == "DoStep" && o.status == OK && s.had_error {
            // Stepping again after an error: the recovery worked.
            recovered += 1;
            s.had_error = false;
        }
        if o.call.ends_with("Derivative") && o.status == OK {
            derivatives += 1;
        }
        // Keep the logs short.
        s.log.0.lock().unwrap().clear();
        statuses.push(o.status);
    }
    Tally {
        statuses,
        recovered,
        derivatives,
    }
}

fn calls() -> usize {
    std::env::var("TRMS_HOSTILE_CALLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000)
}

fn seed() -> u64 {
    std::env::var("TRMS_HOSTILE_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5452_4d53_0003)
}

#[test]
fn random_fmi3_call_sequences_answer_as_the_state_machine_says() {
    let Tally {
        statuses,
        recovered,
        derivatives,
    } = campaign(seed(), calls());
    assert!(
        recovered > 10,
        "only {recovered} recoveries from an error to a step"
    );
    assert!(
        derivatives * 1000 > statuses.len(),
        "only {derivatives} derivatives answered"
    );
    eprintln!(
        "{} calls: {} OK, {} Warning, {} Error, {recovered} recoveries from an error to a step, {derivatives} directional or adjoint derivatives answered",
        statuses.len(),
        statuses.iter().filter(|&&s| s == OK).count(),
        statuses.iter().filter(|&&s| s == WARN).count(),
        statuses.iter().filter(|&&s| s == ERR).count()
    );
    // The campaign reached both outcomes in quantity (it is not vacuous).
    let ok = statuses.iter().filter(|&&s| s == OK).count();
    let err = statuses.iter().filter(|&&s| s == ERR).count();
    assert!(
        ok > statuses.len() / 5 && err > statuses.len() / 10,
        "ok {ok}, error {err}"
    );
}

#[test]
fn one_seed_makes_the_same_fmi3_calls_with_the_same_statuses() {
    let n = calls().min(20_000);
    assert_eq!(campaign(seed(), n).statuses, campaign(seed(), n).statuses);
}
