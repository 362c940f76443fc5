//! The exported FMI 2.0 functions, called directly from the rlib (they are
//! plain Rust `extern "C"` functions): the life cycle, every illegal call
//! sequence, NULL pointers, bad value references, refused instantiations,
//! input checks, DoStep checks, FMU states (bit-exact), serialization
//! (bit-exact, corruption and truncation refused), independent instances
//! (also on two threads), and the logging rules.
//!
//! The test logger: Rust cannot define a C-variadic function on stable, so
//! it is a non-variadic `extern "C" fn` with the 5 fixed arguments, cast to
//! the variadic logger type. On x86_64 System V (and aarch64) the fixed
//! arguments of a variadic call are passed exactly as for a non-variadic
//! one, and the FMU always passes a preformatted message with no variadic
//! argument, so the callee sees the right 5 arguments.

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};

use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::variables::model_description::guid;
use trms::variables::table;

mod common;
use common::{capturing_callbacks, Log, Message};

fn vr(name: &str) -> u32 {
    table()
        .into_iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .value_reference
}

struct Fmu {
    c: Fmi2Component,
    log: Box<Log>,
}

// SAFETY: an instance may be used from another thread (never concurrently).
unsafe impl Send for Fmu {}

const OK: Fmi2Status = Fmi2Status::Ok;
const ERR: Fmi2Status = Fmi2Status::Error;

fn instantiate_with(
    name: &str,
    kind: i32,
    guid: &str,
    resources: Option<&str>,
) -> (Fmi2Component, Box<Log>) {
    let log: Box<Log> = Box::default();
    let callbacks = capturing_callbacks(&log);
    let name = CString::new(name).unwrap();
    let guid = CString::new(guid).unwrap();
    let res = resources.map(|r| CString::new(r).unwrap());
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            kind,
            guid.as_ptr(),
            res.as_ref().map_or(null(), |r| r.as_ptr()),
            &callbacks,
            FMI2_FALSE,
            FMI2_FALSE,
        )
    };
    (c, log)
}

impl Fmu {
    fn new() -> Fmu {
        let (c, log) = instantiate_with("trms", fmi2_type::CO_SIMULATION, &guid(), None);
        assert!(!c.is_null());
        Fmu { c, log }
    }

    fn running(stop: Option<f64>) -> Fmu {
        let f = Fmu::new();
        f.start(stop);
        f
    }

    fn start(&self, stop: Option<f64>) {
        unsafe {
            assert_eq!(
                fmi2SetupExperiment(
                    self.c,
                    FMI2_TRUE,
                    1e-6,
                    0.0,
                    stop.is_some() as i32,
                    stop.unwrap_or(0.0)
                ),
                OK
            );
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
            assert_eq!(fmi2ExitInitializationMode(self.c), OK);
        }
    }

    fn set(&self, name: &str, x: f64) -> Fmi2Status {
        unsafe { fmi2SetReal(self.c, &vr(name), 1, &x) }
    }

    fn set_bool(&self, name: &str, b: bool) -> Fmi2Status {
        let v = b as Fmi2Boolean;
        unsafe { fmi2SetBoolean(self.c, &vr(name), 1, &v) }
    }

    fn get(&self, name: &str) -> f64 {
        let mut x = f64::NAN;
        assert_eq!(
            unsafe { fmi2GetReal(self.c, &vr(name), 1, &mut x) },
            OK,
            "get {name}"
        );
        x
    }

    fn outputs(&self) -> Vec<u64> {
        let vrs: Vec<u32> = (2..14).collect();
        let mut x = vec![0.0; vrs.len()];
        assert_eq!(
            unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), x.as_mut_ptr()) },
            OK
        );
        x.iter().map(|v| v.to_bits()).collect()
    }

    fn step(&self, t: f64, h: f64) -> Fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, FMI2_TRUE) }
    }

    /// Steps `n` times by `h` from `t0`, returning the outputs after each.
    fn run(&self, t0: f64, h: f64, n: usize) -> Vec<Vec<u64>> {
        (0..n)
            .map(|k| {
                assert_eq!(self.step(t0 + k as f64 * h, h), OK);
                self.outputs()
            })
            .collect()
    }

    fn messages(&self) -> Vec<Message> {
        self.log.lock().unwrap().clone()
    }

    fn last(&self) -> Message {
        self.messages().last().cloned().expect("a message")
    }

    fn clear(&self) {
        self.log.lock().unwrap().clear();
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

#[test]
fn platform_and_version() {
    let s = |p| unsafe { CStr::from_ptr(p) }.to_str().unwrap();
    assert_eq!(s(fmi2GetTypesPlatform()), "default");
    assert_eq!(s(fmi2GetVersion()), "2.0");
}

#[test]
fn full_life_cycle_and_reset_reproduce() {
    let f = Fmu::new();
    let run = |f: &Fmu| {
        f.start(Some(2.0));
        assert_eq!(f.set("Um", 1.2), OK);
        let out = f.run(0.0, 0.01, 200);
        assert_eq!(unsafe { fmi2Terminate(f.c) }, OK);
        // Get* works in terminated.
        assert!(f.get("pitch").is_finite());
        out
    };
    let first = run(&f);
    let pitch = f64::from_bits(first.last().unwrap()[0]);
    assert!(
        pitch > f.get("rest_pitch") + 0.01,
        "main thrust lifts the beam: {pitch}"
    );
    assert_eq!(unsafe { fmi2Reset(f.c) }, OK);
    assert_eq!(run(&f), first, "reset returns to the same start");
}

#[test]
fn initial_values_in_initialization_mode() {
    let f = Fmu::new();
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
    }
    let rest = f.get("rest_pitch");
    assert!((rest + 0.6737).abs() < 1e-3);
    assert_eq!(f.get("pitch"), rest);
    assert_eq!(f.get("yaw"), 0.0);
    assert_eq!(f.set_bool("start_at_rest", false), OK);
    assert_eq!(f.set("initial_pitch", 0.1), OK);
    assert_eq!(f.set("initial_yaw", -0.2), OK);
    assert_eq!(f.get("pitch"), 0.1);
    assert_eq!(unsafe { fmi2ExitInitializationMode(f.c) }, OK);
    assert_eq!(f.get("yaw"), -0.2);
}

fn assert_illegal(f: &Fmu, status: Fmi2Status, function: &str, state: &str) {
    assert_eq!(status, ERR, "{function} in {state}");
    let m = f.last();
    assert_eq!(m.status, ERR);
    assert_eq!(m.category, "logStatusError");
    assert_eq!(
        m.text,
        format!("Illegal call sequence: {function} is not allowed in state {state}")
    );
}

#[test]
fn illegal_call_sequences() {
    let f = Fmu::new();
    unsafe {
        assert_illegal(&f, f.step(0.0, 0.1), "fmi2DoStep", "instantiated");
        // After an error only Reset, FreeInstance, SetFMUstate, Get*, SetDebugLogging.
        assert_illegal(
            &f,
            fmi2EnterInitializationMode(f.c),
            "fmi2EnterInitializationMode",
            "error",
        );
        assert_eq!(fmi2SetDebugLogging(f.c, FMI2_TRUE, 0, null()), OK);
        assert_eq!(fmi2Reset(f.c), OK);
        assert_illegal(
            &f,
            fmi2ExitInitializationMode(f.c),
            "fmi2ExitInitializationMode",
            "instantiated",
        );
        fmi2Reset(f.c);
        let mut x = 0.0;
        assert_illegal(
            &f,
            fmi2GetReal(f.c, &vr("pitch"), 1, &mut x),
            "fmi2GetReal",
            "instantiated",
        );
        fmi2Reset(f.c);
        assert_illegal(&f, fmi2Terminate(f.c), "fmi2Terminate", "instantiated");
        fmi2Reset(f.c);
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
        assert_illegal(
            &f,
            fmi2EnterInitializationMode(f.c),
            "fmi2EnterInitializationMode",
            "initializationMode",
        );
        fmi2Reset(f.c);
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
        assert_illegal(
            &f,
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2SetupExperiment",
            "initializationMode",
        );
        fmi2Reset(f.c);
        f.start(None);
        assert_illegal(
            &f,
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2SetupExperiment",
            "stepComplete",
        );
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(fmi2Terminate(f.c), OK);
        assert_illegal(&f, f.step(0.0, 0.1), "fmi2DoStep", "terminated");
        assert_illegal(&f, fmi2Terminate(f.c), "fmi2Terminate", "error");
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(fmi2CancelStep(f.c), ERR);
        assert!(f.last().text.contains("not in stepInProgress"));
        // Usable again after Reset.
        assert_eq!(fmi2Reset(f.c), OK);
        f.start(None);
        assert_eq!(f.step(0.0, 0.01), OK);
    }
}

#[test]
fn null_pointers_and_lengths() {
    unsafe {
        assert_eq!(fmi2DoStep(null_mut(), 0.0, 0.1, 0), ERR);
        assert_eq!(fmi2Reset(null_mut()), ERR);
        assert_eq!(fmi2SetDebugLogging(null_mut(), 1, 0, null()), ERR);
        assert_eq!(fmi2GetReal(null_mut(), null(), 0, null_mut()), ERR);
        assert_eq!(fmi2GetFMUstate(null_mut(), null_mut()), ERR);
        fmi2FreeInstance(null_mut());
        let f = Fmu::running(None);
        // nvr = 0 with NULL arrays is fine.
        assert_eq!(fmi2GetReal(f.c, null(), 0, null_mut()), OK);
        assert_eq!(fmi2SetReal(f.c, null(), 0, null()), OK);
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(f.c, null(), 1, &mut x), ERR);
        assert!(f.last().text.contains("'vr' is NULL"), "{:?}", f.last());
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(fmi2GetReal(f.c, &vr("pitch"), 1, null_mut()), ERR);
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 2, null()), ERR);
        fmi2Reset(f.c);
        let cats = [null::<c_char>()];
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, cats.as_ptr()), ERR);
        fmi2Reset(f.c);
        assert_eq!(fmi2GetFMUstate(f.c, null_mut()), ERR);
        fmi2Reset(f.c);
        assert_eq!(fmi2SetFMUstate(f.c, null_mut()), ERR);
        fmi2Reset(f.c);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(f.c, null_mut(), &mut size), ERR);
        fmi2Reset(f.c);
        let mut s: Fmi2FmuState = null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(f.c, null(), 10, &mut s), ERR);
        fmi2Reset(f.c);
        f.start(None);
        let mut b = 0;
        assert_eq!(
            fmi2GetRealStatus(f.c, fmi2_status_kind::LAST_SUCCESSFUL_TIME, null_mut()),
            ERR
        );
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(
            fmi2GetBooleanStatus(f.c, fmi2_status_kind::TERMINATED, &mut b),
            OK
        );
        assert_eq!(b, FMI2_FALSE);
    }
}

#[test]
fn bad_value_references_and_unsettable_variables() {
    let f = Fmu::running(None);
    unsafe {
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(f.c, &9999, 1, &mut x), ERR);
        assert!(f
            .last()
            .text
            .contains("value reference 9999 names no Real variable"));
        fmi2Reset(f.c);
        f.start(None);
        let mut b = 0;
        assert_eq!(fmi2GetBoolean(f.c, &vr("pitch"), 1, &mut b), ERR);
        fmi2Reset(f.c);
        f.start(None);
        let mut i = 0;
        assert_eq!(fmi2GetInteger(f.c, &0, 1, &mut i), ERR);
        fmi2Reset(f.c);
        f.start(None);
        let mut s: Fmi2String = null();
        assert_eq!(fmi2GetString(f.c, &0, 1, &mut s), ERR);
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(f.set("pitch", 1.0), ERR, "outputs are never set");
        fmi2Reset(f.c);
        f.start(None);
        assert_eq!(f.set("Ram", 7.0), ERR, "fixed parameter in stepComplete");
        assert!(f.last().text.contains("only inputs and tunable parameters"));
        fmi2Reset(f.c);
        assert_eq!(f.set("rest_pitch", 0.0), ERR, "calculatedParameter");
        fmi2Reset(f.c);
        assert_eq!(f.set("Ram", 0.0), ERR, "Positive parameter refuses 0");
        assert!(f.last().text.contains("Ram"));
        fmi2Reset(f.c);
        assert_eq!(f.set("tolerance", 0.5), ERR);
        fmi2Reset(f.c);
        assert_eq!(f.set("Ram", 7.0), OK);
        f.start(None);
        assert_eq!(f.get("Ram"), 7.0);
        // Tunable effect switch in stepComplete.
        assert_eq!(f.set_bool("armature_inductance.enabled", false), OK);
        assert_eq!(f.step(0.0, 0.01), OK);
    }
}

#[test]
fn refused_instantiations() {
    let ok = guid();
    let cs = fmi2_type::CO_SIMULATION;
    let (c, log) = instantiate_with("x", cs, "{00000000-0000-0000-0000-000000000000}", None);
    assert!(c.is_null());
    assert!(log.lock().unwrap()[0]
        .text
        .contains("is neither the GUID of TRMS"));
    let (c, _) = instantiate_with("", cs, &ok, None);
    assert!(c.is_null());
    let (c, _) = instantiate_with("x", 7, &ok, None);
    assert!(c.is_null());
    let (c, _) = instantiate_with("x", cs, &ok, Some("http://example.com/resources"));
    assert!(c.is_null());
    unsafe {
        assert!(fmi2Instantiate(null(), cs, null(), null(), null(), 0, 0).is_null());
    }
    // Resources: a config is loaded, a malformed one refused, none is fine.
    let dir = std::env::temp_dir().join(format!("trms fmi2 test {}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let uri = format!("file://{}", dir.display().to_string().replace(' ', "%20"));
    std::fs::write(dir.join("config.toml"), "[parameters]\nRam = 7.5\n").unwrap();
    let (c, _) = instantiate_with("x", cs, &ok, Some(&uri));
    assert!(!c.is_null());
    let f = Fmu {
        c,
        log: Box::default(),
    };
    unsafe { fmi2EnterInitializationMode(f.c) };
    assert_eq!(f.get("Ram"), 7.5);
    std::fs::write(dir.join("config.toml"), "[parameters]\nRam = -1\n").unwrap();
    let (c, log) = instantiate_with("x", cs, &ok, Some(&uri));
    assert!(c.is_null());
    assert!(log.lock().unwrap()[0].text.contains("Ram"));
    std::fs::remove_file(dir.join("config.toml")).unwrap();
    let (c, _) = instantiate_with("x", cs, &ok, Some(&uri));
    assert!(!c.is_null());
    unsafe { fmi2FreeInstance(c) };
    let (c, _) = instantiate_with("x", cs, &ok, Some("file:///nonexistent/resources"));
    assert!(!c.is_null());
    unsafe { fmi2FreeInstance(c) };
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn non_finite_refused_and_out_of_range_clamped() {
    let f = Fmu::running(None);
    assert_eq!(f.set("Um", 1.0), OK);
    assert_eq!(f.set("Um", f64::NAN), ERR);
    assert!(f.last().text.contains("'Um' = NaN is refused"));
    assert_eq!(f.get("Um"), 1.0, "last valid value kept");
    unsafe { fmi2Reset(f.c) };
    assert_eq!(f.set("K1", f64::INFINITY), ERR);
    unsafe { fmi2Reset(f.c) };
    f.start(None);
    f.clear();
    assert_eq!(f.set("Ut", 3.0), Fmi2Status::Warning);
    let m = f.last();
    assert_eq!(
        (m.status, m.category.as_str()),
        (Fmi2Status::Warning, "logStatusWarning")
    );
    assert!(m.text.contains("clamped to 2.5 V"), "{}", m.text);
    assert_eq!(f.get("Ut"), 2.5);
    assert_eq!(
        f.step(0.0, 0.01),
        OK,
        "a warning does not stop the simulation"
    );
}

#[test]
fn do_step_checks() {
    let f = Fmu::running(Some(1.0));
    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(f.step(0.0, h), ERR, "h = {h}");
        unsafe { fmi2Reset(f.c) };
        f.start(Some(1.0));
    }
    assert_eq!(f.step(0.5, 0.1), ERR, "wrong communication point");
    assert!(f.last().text.contains("is not the FMU's time"));
    unsafe { fmi2Reset(f.c) };
    f.start(Some(1.0));
    assert_eq!(f.step(0.0, 1.5), ERR, "past stopTime");
    assert!(f.last().text.contains("stopTime"));
    unsafe { fmi2Reset(f.c) };
    f.start(Some(1.0));
    // A master accumulating t += h (rounding) reaches the stop time.
    let mut t = 0.0;
    for _ in 0..10 {
        assert_eq!(f.step(t, 0.1), OK, "t = {t}");
        t += 0.1;
    }
    assert!((f.get("yaw")).is_finite());
    let mut last = 0.0;
    unsafe { fmi2GetRealStatus(f.c, fmi2_status_kind::LAST_SUCCESSFUL_TIME, &mut last) };
    assert!((last - 1.0).abs() < 1e-12);
    assert_eq!(f.step(t, 0.1), ERR, "past stopTime");
    unsafe {
        fmi2Reset(f.c);
        let mut s = OK;
        f.start(None);
        assert_eq!(
            fmi2GetStatus(f.c, fmi2_status_kind::DO_STEP_STATUS, &mut s),
            ERR
        );
    }
}

/// Pitch and yaw after 400 steps of `h` from `t0`, Um jumping between 0
/// and 2 V every 100 steps (the input jumps that need the integrator's
/// smallest steps), or the failing status and message.
fn jumps_from(t0: f64, h: f64) -> Result<[f64; 2], (Fmi2Status, String)> {
    jumps_with("reduced", t0, h)
}

/// [`jumps_from`] with the structural parameter `model` set to `model`.
fn jumps_with(model: &str, t0: f64, h: f64) -> Result<[f64; 2], (Fmi2Status, String)> {
    let f = Fmu::new();
    let text = CString::new(model).unwrap();
    let p = text.as_ptr();
    assert_eq!(unsafe { fmi2SetString(f.c, &vr("model"), 1, &p) }, OK);
    unsafe {
        let st = fmi2SetupExperiment(f.c, FMI2_TRUE, 1e-6, t0, FMI2_FALSE, 0.0);
        if st != OK {
            return Err((st, f.last().text));
        }
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
        assert_eq!(fmi2ExitInitializationMode(f.c), OK);
    }
    for k in 0..400 {
        assert_eq!(f.set("Um", if (k / 100) % 2 == 1 { 2.0 } else { 0.0 }), OK);
        let st = f.step(t0 + k as f64 * h, h);
        if st != OK {
            return Err((st, f.last().text));
        }
    }
    Ok([f.get("pitch"), f.get("yaw")])
}

/// The model is time-invariant, so an experiment run just below 1e8 s
/// (the largest time the FMU integrates to) follows the trajectory of one
/// started at 0 (to the integrator's tolerance: the resolution of time
/// there is 1.5e-8 s); beyond 1e8 s (where input jumps once failed inside
/// the solver, "step size too small") the start time and any step ending
/// there are refused up front with the reason.
#[test]
fn far_times_integrate_up_to_1e8_s_and_are_refused_beyond() {
    for h in [1e-2, 1e-3] {
        let near = jumps_from(0.0, h).expect("from t = 0");
        // 4 s of steps ending just below the bound.
        let far = jumps_from(1e8 - 5.0, h).expect("from t = 1e8 - 5 s");
        for (a, b) in near.iter().zip(far) {
            assert!(
                (a - b).abs() < 1e-5,
                "h = {h}: {near:?} from 0, {far:?} from 1e8 - 5 s"
            );
        }
    }
    for t0 in [1e9, -5e8, 1e300] {
        let (st, text) = jumps_from(t0, 1e-2).expect_err("refused");
        assert_eq!(st, ERR);
        assert!(
            text.contains("startTime") && text.contains("resolution of time"),
            "{text}"
        );
    }
    let (st, text) = jumps_from(1e8 - 1.0, 1e-2).expect_err("a step past 1e8 s");
    assert_eq!(st, ERR);
    assert!(text.contains("the step's end"), "{text}");
}

/// Setting the held inputs again at every step (what a master does) is
/// recognised as no change: the trajectory is bit-identical to setting
/// them once. A held value outside the amplifiers' range warns again
/// each time it is set, and NaN after a held value is still refused.
#[test]
fn an_unchanged_input_set_again_changes_nothing() {
    let once = Fmu::running(None);
    assert_eq!(once.set("Um", 1.2), OK);
    let every = Fmu::running(None);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for k in 0..200 {
        let t = k as f64 * 1e-3;
        assert_eq!(
            unsafe { fmi2SetReal(every.c, [0, 1].as_ptr(), 2, [1.2, 0.0].as_ptr()) },
            OK
        );
        assert_eq!(once.step(t, 1e-3), OK);
        assert_eq!(every.step(t, 1e-3), OK);
        a.push(once.outputs());
        b.push(every.outputs());
    }
    assert_eq!(a, b);
    assert!(
        f64::from_bits(a[199][0]) != f64::from_bits(a[0][0]),
        "the pitch moves"
    );
    for _ in 0..2 {
        every.clear();
        assert_eq!(every.set("Ut", 3.0), Fmi2Status::Warning);
        assert!(every.last().text.contains("clamped"), "{:?}", every.last());
    }
    assert_eq!(every.set("Ut", 0.0), OK);
    assert_eq!(every.set("Ut", f64::NAN), ERR);
}

#[test]
fn setup_experiment_tolerance() {
    let f = Fmu::new();
    unsafe {
        assert_eq!(fmi2SetupExperiment(f.c, FMI2_TRUE, 0.1, 0.0, 0, 0.0), ERR);
        fmi2Reset(f.c);
        assert_eq!(fmi2SetupExperiment(f.c, FMI2_TRUE, 1e-8, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(f.c), OK);
        assert_eq!(f.get("tolerance"), 1e-8);
    }
}

#[test]
fn input_derivatives() {
    let held = Fmu::running(None);
    let ramp = Fmu::running(None);
    let (um, order, slope) = (vr("Um"), 1, 2.0);
    unsafe {
        assert_eq!(
            fmi2SetRealInputDerivatives(ramp.c, &um, 1, &order, &slope),
            OK
        );
        let a = held.run(0.0, 0.1, 3);
        let b = ramp.run(0.0, 0.1, 3);
        assert_ne!(a, b);
        assert!(
            (ramp.get("Um") - 0.6).abs() < 1e-12,
            "the ramp went on: {}",
            ramp.get("Um")
        );
        // A new SetReal resets the slope.
        assert_eq!(ramp.set("Um", 0.0), OK);
        ramp.run(0.3, 0.1, 1);
        assert_eq!(ramp.get("Um"), 0.0);
        assert_eq!(
            fmi2SetRealInputDerivatives(ramp.c, &um, 1, &2, &slope),
            ERR,
            "order 2"
        );
        fmi2Reset(ramp.c);
        ramp.start(None);
        assert_eq!(
            fmi2SetRealInputDerivatives(ramp.c, &vr("pitch"), 1, &order, &slope),
            ERR
        );
        fmi2Reset(ramp.c);
        ramp.start(None);
        let mut x = 0.0;
        assert_eq!(
            fmi2GetRealOutputDerivatives(ramp.c, &vr("pitch"), 1, &1, &mut x),
            ERR
        );
        fmi2Reset(ramp.c);
        ramp.start(None);
        // A parameter is no known of a directional derivative.
        let (unknown, known, seed) = (vr("pitch_rate"), vr("Ram"), 1.0);
        let mut dv = 0.0;
        assert_eq!(
            fmi2GetDirectionalDerivative(ramp.c, &unknown, 1, &known, 1, &seed, &mut dv),
            ERR
        );
    }
}

#[test]
fn fmu_state_restores_bit_exact() {
    let f = Fmu::running(None);
    f.set("Um", 1.5);
    f.set("Ut", -1.0);
    f.run(0.0, 0.05, 20);
    let mut s: Fmi2FmuState = null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(f.c, &mut s), OK);
        assert!(!s.is_null());
        let first = f.run(1.0, 0.05, 40);
        assert_eq!(fmi2SetFMUstate(f.c, s), OK);
        assert_eq!(
            f.run(1.0, 0.05, 40),
            first,
            "same trajectory to the last bit"
        );
        // Reusing the state's memory.
        let old = s;
        assert_eq!(fmi2GetFMUstate(f.c, &mut s), OK);
        assert_eq!(s, old);
        // SetFMUstate leaves the error state.
        assert_eq!(f.step(0.0, 0.05), ERR);
        assert_eq!(fmi2SetFMUstate(f.c, s), OK);
        assert_eq!(f.step(3.0, 0.05), OK);
        // A pointer that is not ours, NULL frees.
        let mut foreign = 0u64;
        assert_eq!(
            fmi2SetFMUstate(f.c, &mut foreign as *mut u64 as *mut c_void),
            ERR
        );
        fmi2Reset(f.c);
        let mut null_state: Fmi2FmuState = null_mut();
        assert_eq!(fmi2FreeFMUstate(f.c, &mut null_state), OK);
        assert_eq!(fmi2FreeFMUstate(f.c, null_mut()), OK);
        assert_eq!(fmi2FreeFMUstate(f.c, &mut s), OK);
        assert!(s.is_null());
    }
}

/// The serialized current state; with `short_buffer`, also checks that a
/// buffer one byte too short is refused (which leaves the instance in
/// error).
fn serialize_checked(f: &Fmu, short_buffer: bool) -> Vec<u8> {
    unsafe {
        let mut s: Fmi2FmuState = null_mut();
        assert_eq!(fmi2GetFMUstate(f.c, &mut s), OK);
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(f.c, s, &mut size), OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(
            fmi2SerializeFMUstate(f.c, s, bytes.as_mut_ptr().cast(), size),
            OK
        );
        if short_buffer {
            assert_eq!(
                fmi2SerializeFMUstate(f.c, s, bytes.as_mut_ptr().cast(), size - 1),
                ERR
            );
        }
        assert_eq!(
            fmi2FreeFMUstate(f.c, &mut s),
            OK,
            "FreeFMUstate allowed in error"
        );
        bytes
    }
}

fn serialize(f: &Fmu) -> Vec<u8> {
    serialize_checked(f, true)
}

fn deserialize(f: &Fmu, bytes: &[u8]) -> Fmi2Status {
    unsafe {
        let mut s: Fmi2FmuState = null_mut();
        let status = fmi2DeSerializeFMUstate(f.c, bytes.as_ptr().cast(), bytes.len(), &mut s);
        if status == OK {
            assert_eq!(fmi2SetFMUstate(f.c, s), OK);
            assert_eq!(fmi2FreeFMUstate(f.c, &mut s), OK);
        }
        status
    }
}

#[test]
fn serialized_state_restores_in_a_fresh_instance() {
    let f = Fmu::running(None);
    f.set("Um", 1.0);
    f.set_bool("rotor_drag.enabled", false);
    f.run(0.0, 0.1, 10);
    let bytes = serialize(&f);
    unsafe { fmi2Reset(f.c) };
    f.start(None);
    f.set("Um", 1.0);
    f.set_bool("rotor_drag.enabled", false);
    f.run(0.0, 0.1, 10);
    let expected = f.run(1.0, 0.1, 10);
    let g = Fmu::new();
    assert_eq!(deserialize(&g, &bytes), OK);
    assert_eq!(
        g.run(1.0, 0.1, 10),
        expected,
        "bit-exact in another instance"
    );
    // Every single corrupted byte and every truncation is refused.
    let h = Fmu::new();
    for k in 0..bytes.len() {
        let mut b = bytes.clone();
        b[k] ^= 0x5a;
        assert_eq!(deserialize(&h, &b), ERR, "byte {k} flipped");
        unsafe { fmi2Reset(h.c) };
    }
    for n in 0..bytes.len() {
        assert_eq!(deserialize(&h, &bytes[..n]), ERR, "truncated to {n}");
        unsafe { fmi2Reset(h.c) };
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(deserialize(&h, &longer), ERR);
    // A state saved before initialization restores too.
    let i = Fmu::new();
    i.set("Ram", 7.25);
    let early = serialize(&i);
    assert_eq!(deserialize(&h, &early), OK);
    unsafe { fmi2EnterInitializationMode(h.c) };
    assert_eq!(h.get("Ram"), 7.25);
}

#[test]
fn instances_are_independent_also_on_threads() {
    let a = Fmu::new();
    let b = Fmu::new();
    assert_eq!(b.set("Cmtp", 2.4e-5), OK);
    a.start(None);
    b.start(None);
    for f in [&a, &b] {
        f.set("Um", 1.0);
    }
    let ra = a.run(0.0, 0.1, 10);
    let rb = b.run(0.0, 0.1, 10);
    assert_ne!(ra, rb);
    let threads: Vec<_> = [None, Some(2.4e-5)]
        .into_iter()
        .map(|cmtp| {
            std::thread::spawn(move || {
                let f = Fmu::new();
                if let Some(c) = cmtp {
                    f.set("Cmtp", c);
                }
                f.start(None);
                f.set("Um", 1.0);
                f.run(0.0, 0.1, 10)
            })
        })
        .collect();
    let results: Vec<_> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(results, [ra, rb]);
}

#[test]
fn logging_rules() {
    let f = Fmu::new();
    unsafe {
        let cat = CString::new("logNothing 50%").unwrap();
        let cats = [cat.as_ptr()];
        assert_eq!(fmi2SetDebugLogging(f.c, FMI2_TRUE, 1, cats.as_ptr()), ERR);
        let m = f.last();
        assert_eq!(m.category, "logStatusError");
        assert!(
            m.text.contains("logNothing 50%%"),
            "percent doubled: {}",
            m.text
        );
        assert!(!m.text.replace("%%", "").contains('%'));
        fmi2Reset(f.c);
        // Events are logged only with debug logging on.
        f.clear();
        f.start(None);
        assert!(f.messages().is_empty(), "{:?}", f.messages());
        fmi2Reset(f.c);
        let ev = CString::new("logEvents").unwrap();
        let cats = [ev.as_ptr()];
        assert_eq!(fmi2SetDebugLogging(f.c, FMI2_TRUE, 1, cats.as_ptr()), OK);
        f.clear();
        f.start(None);
        let m = f.messages();
        assert!(
            !m.is_empty()
                && m.iter()
                    .all(|m| m.category == "logEvents" && m.status == OK)
        );
        // Errors are logged even with debug logging off.
        assert_eq!(fmi2SetDebugLogging(f.c, FMI2_FALSE, 0, null()), OK);
        f.clear();
        assert_eq!(f.step(5.0, 0.1), ERR);
        assert_eq!(f.messages().len(), 1);
    }
}

#[test]
fn model_exchange_functions_refuse_in_co_simulation() {
    let f = Fmu::running(None);
    unsafe {
        assert_eq!(fmi2SetTime(f.c, 0.0), ERR);
        assert!(f
            .last()
            .text
            .contains("fmi2SetTime is not a function of Co-Simulation instances"));
        assert_eq!(fmi2EnterEventMode(f.c), ERR);
        assert_eq!(fmi2GetDerivatives(f.c, null_mut(), 0), ERR);
        assert_eq!(fmi2NewDiscreteStates(null_mut(), null_mut()), ERR);
    }
}

/// The structural parameter `model` and the full 61-state model behind the
/// C API: where `model` may be set, its values, Model Exchange's refusal,
/// the full model's outputs against physics and against the independent
/// reduced model, FMU states of the full model and their cross-restore.
mod full_model {
    use super::*;
    use trms::fmi2::full_model::equivalent_state;
    use trms::plant::{Effects, Inputs, Parameters, Plant};

    fn set_model(f: &Fmu, value: &str) -> Fmi2Status {
        let text = CString::new(value).unwrap();
        let p = text.as_ptr();
        unsafe { fmi2SetString(f.c, &vr("model"), 1, &p) }
    }

    /// The serialized current state, the instance left running.
    fn bytes_of(f: &Fmu) -> Vec<u8> {
        serialize_checked(f, false)
    }

    fn get_model(f: &Fmu) -> String {
        let mut p: Fmi2String = null();
        assert_eq!(unsafe { fmi2GetString(f.c, &vr("model"), 1, &mut p) }, OK);
        unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_owned()
    }

    /// A Co-Simulation instance running the full model from rest.
    fn full() -> Fmu {
        let f = Fmu::new();
        assert_eq!(set_model(&f, "full"), OK);
        f.start(None);
        f
    }

    #[test]
    fn model_is_settable_before_initialization_only() {
        let f = Fmu::new();
        assert_eq!(set_model(&f, "full"), OK, "instantiated");
        unsafe { assert_eq!(fmi2EnterInitializationMode(f.c), OK) };
        assert_eq!(get_model(&f), "full");
        assert_eq!(set_model(&f, "reduced"), OK, "initializationMode");
        assert_eq!(get_model(&f), "reduced");
        assert_eq!(set_model(&f, "full"), OK);
        unsafe { assert_eq!(fmi2ExitInitializationMode(f.c), OK) };
        assert_eq!(get_model(&f), "full");
        f.clear();
        assert_eq!(set_model(&f, "reduced"), ERR, "fixed: not in stepComplete");
        let m = f.last();
        assert!(
            m.text
                .contains("'model' cannot be set in state stepComplete"),
            "{}",
            m.text
        );
        // Reset returns to the default.
        unsafe { assert_eq!(fmi2Reset(f.c), OK) };
        unsafe { assert_eq!(fmi2EnterInitializationMode(f.c), OK) };
        assert_eq!(get_model(&f), "reduced");
    }

    #[test]
    fn unknown_values_and_null_are_refused_by_name() {
        for bad in ["Full", "", "full ", "%s%n", "reduced\u{e9}"] {
            let f = Fmu::new();
            assert_eq!(set_model(&f, bad), ERR, "{bad:?}");
            let m = f.last();
            assert_eq!(m.status, ERR);
            assert!(
                m.text.contains("it must be 'reduced' or 'full'"),
                "{}",
                m.text
            );
        }
        let f = Fmu::new();
        let p: Fmi2String = null();
        assert_eq!(unsafe { fmi2SetString(f.c, &vr("model"), 1, &p) }, ERR);
        // A String value reference that is no String variable.
        let f = Fmu::new();
        let text = CString::new("full").unwrap();
        let p = text.as_ptr();
        assert_eq!(unsafe { fmi2SetString(f.c, &vr("Um"), 1, &p) }, ERR);
    }

    #[test]
    fn model_exchange_refuses_the_full_model_at_once() {
        let (c, log) = instantiate_with("me", fmi2_type::MODEL_EXCHANGE, &guid(), None);
        let f = Fmu { c, log };
        assert_eq!(set_model(&f, "reduced"), OK);
        assert_eq!(set_model(&f, "full"), ERR);
        let m = f.last();
        assert!(
            m.text.contains("refused in Model Exchange") && m.text.contains("61"),
            "{}",
            m.text
        );
    }

    #[test]
    fn full_model_outputs_follow_physics_and_the_reduced_model() {
        let p = Parameters::default();
        // Independently of the bond graph: the pivot pad carries the
        // whole TRMS's weight, deflecting by M g / Cp (docs/model.md section 7,
        // Cp = 1e5 N/m), downwards.
        let mass =
            trms::plant::beam::support_beam_mass(&p) + p.mcb + p.mb + p.mm + p.mmr + p.mt + p.mtr;
        let f = full();
        let r = Fmu::running(None);
        assert_eq!(r.get("roll"), 0.0, "the reduced model has no roll");
        assert_eq!(r.get("pivot_deflection_z"), 0.0);
        assert_eq!(f.get("pitch"), r.get("pitch"), "the same rest pitch");
        // stored_energy means the same in both (gravity included): at rest
        // the full model adds only the pads' static energy, about
        // (M g)^2 / (2 Cp) per pad chain, a few mJ.
        let (ef, er) = (f.get("stored_energy"), r.get("stored_energy"));
        assert!(er.abs() > 0.1, "the reduced rest potential {er} J");
        assert!((ef - er).abs() < 1e-2, "full {ef} J, reduced {er} J");
        f.run(0.0, 0.01, 100);
        r.run(0.0, 0.01, 100);
        let dz = f.get("pivot_deflection_z");
        assert!(
            (dz + mass * p.g / 1e5).abs() < 1e-3 * mass * p.g / 1e5,
            "pivot deflection {dz} m, weight / Cp = {} m",
            mass * p.g / 1e5
        );
        assert!(f.get("pivot_deflection_x").abs() < 1e-3 * dz.abs());
        // A main-motor step: both models lift the beam; over 3 s they
        // agree within the pads' compliance (gap table of
        // docs/benchmarks.md: 1.7e-3 rad over 60 s with the bond-graph paper's pads).
        for g in [&f, &r] {
            assert_eq!(g.set("Um", 1.2), OK);
        }
        let (mut gap, mut roll) = (0.0f64, 0.0f64);
        for k in 0..300 {
            let t = 1.0 + 0.01 * k as f64;
            assert_eq!(f.step(t, 0.01), OK, "{:?}", f.messages());
            assert_eq!(r.step(t, 0.01), OK);
            gap = gap.max((f.get("pitch") - r.get("pitch")).abs());
            gap = gap.max((f.get("yaw") - r.get("yaw")).abs());
            roll = roll.max(f.get("roll").abs());
        }
        assert!(r.get("pitch") > r.get("rest_pitch") + 0.05);
        assert!(gap < 1e-3, "full vs reduced {gap} rad");
        // The rotational pads (10 N m/rad) give way under the rotors'
        // torques (about 1e-3 N m): a small, non-zero roll.
        assert!(roll > 1e-7 && roll < 1e-2, "roll {roll} rad");
        for name in [
            "omega_main",
            "i_main",
            "thrust_main",
            "electrical_power",
            "stored_energy",
        ] {
            let (a, b) = (f.get(name), r.get(name));
            assert!(
                (a - b).abs() < 2e-2 * b.abs(),
                "{name}: full {a}, reduced {b}"
            );
        }
    }

    #[test]
    fn equivalent_state_inverts_the_reduced_outputs() {
        // For the reduced model's own outputs the equivalent state is the
        // state they came from: the inversion of the beam's flows and the
        // rotor junctions is exact.
        for bits in [0, u16::MAX >> 6, 0b1_0000_0001] {
            let Ok(effects) = Effects::from_bits(bits) else {
                continue;
            };
            let plant = Plant::new(Parameters::default(), effects).unwrap();
            let mut x = plant.state_at_rest(0.3, -0.2);
            for (k, v) in [0.03, -0.02, 0.05, -0.004, 0.7, -0.3]
                .into_iter()
                .enumerate()
            {
                x[2 + k] = v;
            }
            let u = Inputs { um: 1.0, ut: -0.5 };
            let y = equivalent_state(&plant, &plant.outputs(&x, &u));
            for k in 0..6 {
                assert!((y[k] - x[k]).abs() < 1e-12, "effects {bits:b}, state {k}");
            }
        }
    }

    #[test]
    fn full_model_state_round_trip_is_bit_exact() {
        let f = full();
        assert_eq!(f.set("Um", 1.1), OK);
        assert_eq!(f.set("Ut", -0.4), OK);
        f.run(0.0, 0.01, 20);
        let mut s: Fmi2FmuState = null_mut();
        unsafe { assert_eq!(fmi2GetFMUstate(f.c, &mut s), OK) };
        let bytes = bytes_of(&f);
        let roll = |f: &Fmu| {
            (0..20)
                .map(|k| {
                    assert_eq!(f.set("Um", 1.1 + 0.01 * k as f64), OK);
                    let t = 0.2 + 0.01 * k as f64;
                    assert_eq!(f.step(t, 0.01), OK, "{:?}", f.messages());
                    ["pitch", "yaw", "roll", "pivot_deflection_y", "i_main"]
                        .map(|n| f.get(n).to_bits())
                })
                .collect::<Vec<_>>()
        };
        let expected = roll(&f);
        unsafe { assert_eq!(fmi2SetFMUstate(f.c, s), OK) };
        assert_eq!(roll(&f), expected, "SetFMUstate");
        let g = Fmu::new();
        assert_eq!(set_model(&g, "full"), OK);
        assert_eq!(deserialize(&g, &bytes), OK);
        assert_eq!(get_model(&g), "full");
        assert_eq!(roll(&g), expected, "deserialized in a fresh instance");
        unsafe { assert_eq!(fmi2FreeFMUstate(f.c, &mut s), OK) };
    }

    #[test]
    fn a_state_of_one_model_is_refused_by_the_other() {
        let f = full();
        f.run(0.0, 0.01, 5);
        let full_bytes = bytes_of(&f);
        let r = Fmu::running(None);
        r.run(0.0, 0.01, 5);
        let reduced_bytes = bytes_of(&r);
        let refused = |g: &Fmu, bytes: &[u8], saved: &str, running: &str| unsafe {
            let mut s: Fmi2FmuState = null_mut();
            assert_eq!(
                fmi2DeSerializeFMUstate(g.c, bytes.as_ptr().cast(), bytes.len(), &mut s),
                OK
            );
            assert_eq!(fmi2SetFMUstate(g.c, s), ERR);
            let m = g.last();
            assert!(
                m.text.contains(&format!(
                    "saved with model = {saved}, this instance has model = {running}"
                )),
                "{}",
                m.text
            );
            assert_eq!(fmi2FreeFMUstate(g.c, &mut s), OK);
        };
        refused(&Fmu::running(None), &full_bytes, "full", "reduced");
        refused(&full(), &reduced_bytes, "reduced", "full");
        // The same instance: a state saved before `model` was set.
        let g = Fmu::new();
        let mut s: Fmi2FmuState = null_mut();
        unsafe { assert_eq!(fmi2GetFMUstate(g.c, &mut s), OK) };
        assert_eq!(set_model(&g, "full"), OK);
        unsafe { assert_eq!(fmi2SetFMUstate(g.c, s), ERR) };
    }

    #[test]
    fn the_armature_switch_is_refused_with_a_reason() {
        let g = full();
        assert_eq!(g.set_bool("armature_inductance.enabled", false), ERR);
        assert!(g
            .last()
            .text
            .contains("armature_inductance cannot be switched"));
        // Another switch rebuilds the graph and keeps the 61 states.
        let h = full();
        assert_eq!(h.set("Um", 1.0), OK);
        h.run(0.0, 0.01, 10);
        let pitch = h.get("pitch");
        assert_eq!(h.set_bool("rotor_drag.enabled", false), OK);
        assert_eq!(h.get("pitch"), pitch, "state carried over");
        assert_eq!(h.step(0.1, 0.01), OK);
    }

    /// A full-model instance with the pads of `factor` times the
    /// bond-graph paper's (the FMU's parameters), and `armature_inductance`
    /// as given, run 0.5 s under commands that change at every step (so
    /// that no internal step reaches past the last communication point:
    /// setting an input then leaves the state where it is).
    fn full_after_a_manoeuvre(factor: f64, inductance: bool) -> Fmu {
        let f = Fmu::new();
        assert_eq!(set_model(&f, "full"), OK);
        drive(&f, factor, inductance);
        f
    }

    /// Sets the pads and the armature switch of a fresh instance, starts
    /// it and drives it 0.5 s (see [`full_after_a_manoeuvre`]).
    fn drive(f: &Fmu, factor: f64, inductance: bool) {
        for (name, paper) in [
            ("Cp_translational", 1e5),
            ("Rp_translational", 1.0),
            ("Cp_rotational", 10.0),
            ("Rp_rotational", 0.01),
        ] {
            assert_eq!(f.set(name, paper * factor), OK, "{name}");
        }
        assert_eq!(f.set_bool("armature_inductance.enabled", inductance), OK);
        f.start(None);
        for k in 0..50 {
            let t = 0.01 * k as f64;
            assert_eq!(f.set("Um", 1.2 + 0.3 * t), OK);
            assert_eq!(f.set("Ut", -0.8 + 0.2 * t), OK);
            assert_eq!(f.step(t, 0.01), OK, "{:?}", f.messages());
        }
    }

    /// The unknowns a Co-Simulation master may ask for: every output and
    /// every state derivative.
    fn unknowns() -> Vec<u32> {
        table()
            .into_iter()
            .filter(|v| {
                matches!(v.causality, trms::variables::Causality::Output)
                    || v.name.starts_with("der(")
            })
            .map(|v| v.value_reference)
            .collect()
    }

    fn directional(f: &Fmu, unknowns: &[u32], known: &str, seed: f64) -> Vec<f64> {
        let mut out = vec![f64::NAN; unknowns.len()];
        let status = unsafe {
            fmi2GetDirectionalDerivative(
                f.c,
                unknowns.as_ptr(),
                unknowns.len(),
                &vr(known),
                1,
                &seed,
                out.as_mut_ptr(),
            )
        };
        assert_eq!(status, OK, "{:?}", f.messages());
        out
    }

    fn read(f: &Fmu, vrs: &[u32]) -> Vec<f64> {
        let mut out = vec![f64::NAN; vrs.len()];
        assert_eq!(
            unsafe { fmi2GetReal(f.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) },
            OK
        );
        out
    }

    /// Central differences of the unknowns in `known`, through fmi2SetReal
    /// of the input (the state held: no step between the reads).
    fn central_difference(f: &Fmu, unknowns: &[u32], known: &str, h: f64) -> Vec<f64> {
        let u0 = f.get(known);
        assert_eq!(f.set(known, u0 + h), OK);
        let plus = read(f, unknowns);
        assert_eq!(f.set(known, u0 - h), OK);
        let minus = read(f, unknowns);
        assert_eq!(f.set(known, u0), OK);
        plus.iter()
            .zip(&minus)
            .map(|(p, m)| (p - m) / (2.0 * h))
            .collect()
    }

    #[test]
    fn directional_derivatives_of_the_full_model_match_central_differences() {
        let names: Vec<String> = unknowns()
            .iter()
            .map(|&vr| table()[vr as usize].name.clone())
            .collect();
        for inductance in [true, false] {
            let f = full_after_a_manoeuvre(1.0, inductance);
            let unknowns = unknowns();
            let mut non_zero = 0;
            for known in ["Um", "Ut"] {
                let exact = directional(&f, &unknowns, known, 1.0);
                let fd = central_difference(&f, &unknowns, known, 1e-4);
                let scale = fd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for ((name, e), d) in names.iter().zip(&exact).zip(&fd) {
                    assert!(
                        (e - d).abs() <= 1e-6 * d.abs() + 1e-10 * scale,
                        "inductance {inductance}, d {name} / d {known}: exact {e}, central {d}"
                    );
                    non_zero += usize::from(e.abs() > 1e-8 * scale);
                }
                // The seed scales the result (the map is linear).
                let doubled = directional(&f, &unknowns, known, -2.0);
                for (a, b) in exact.iter().zip(&doubled) {
                    assert!((b + 2.0 * a).abs() <= 1e-12 * a.abs().max(1e-300));
                }
            }
            // The electrical power and the armatures' rates at least (and
            // the currents with quasi-static armatures): not only zeros.
            assert!(
                non_zero >= 4,
                "inductance {inductance}: {non_zero} non-zero"
            );
        }
    }

    #[test]
    fn directional_derivatives_refuse_state_knowns_and_clamp() {
        let f = full_after_a_manoeuvre(1.0, true);
        let der = vr("der(h_m)");
        let mut out = 0.0;
        let status = unsafe {
            fmi2GetDirectionalDerivative(f.c, &der, 1, &vr("p_theta"), 1, &1.0, &mut out)
        };
        assert_eq!(status, ERR);
        assert!(
            f.last()
                .text
                .contains("the knowns are the inputs Um and Ut"),
            "{}",
            f.last().text
        );
        // A command beyond the amplifiers' range is clamped: no derivative.
        let g = full_after_a_manoeuvre(1.0, true);
        assert_eq!(g.set("Um", 3.0), Fmi2Status::Warning);
        let unknowns = unknowns();
        assert!(directional(&g, &unknowns, "Um", 1.0)
            .iter()
            .all(|&d| d == 0.0));
        assert!(directional(&g, &unknowns, "Ut", 1.0)
            .iter()
            .any(|&d| d != 0.0));
    }

    #[test]
    fn full_model_derivatives_converge_to_the_reduced_models_as_the_pads_stiffen() {
        let unknowns = unknowns();
        let gap = |factor: f64| {
            let f = full_after_a_manoeuvre(factor, false);
            let r = Fmu::new();
            drive(&r, factor, false);
            let mut worst = 0.0f64;
            for known in ["Um", "Ut"] {
                let a = directional(&f, &unknowns, known, 1.0);
                let b = directional(&r, &unknowns, known, 1.0);
                let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (x, y) in a.iter().zip(&b) {
                    worst = worst.max((x - y).abs() / scale);
                }
            }
            worst
        };
        let (paper, stiff) = (gap(1.0), gap(100.0));
        // Measured: 4.5e-5 with the paper's pads, 1e-7 with pads 100 times
        // stiffer (the integrators' tolerance, rtol 1e-6, from there on).
        assert!(stiff < 1e-6, "pads x100: {stiff}");
        assert!(stiff < paper / 10.0, "paper's pads {paper}, x100 {stiff}");
    }

    #[test]
    fn input_ramps_of_the_full_model_follow_the_reduced_models() {
        // Um ramped at 1 V/s from 0.5 V (slope set before initialization),
        // Ut at -0.5 V/s from t = 0.5 s, 1 s of 10 ms steps, pads 100
        // times the paper's; then a new fmi2SetReal holds Um again.
        let order = 1;
        let run = |model: &str| {
            let f = Fmu::new();
            assert_eq!(set_model(&f, model), OK);
            for (name, paper) in [
                ("Cp_translational", 1e5),
                ("Rp_translational", 1.0),
                ("Cp_rotational", 10.0),
                ("Rp_rotational", 0.01),
            ] {
                assert_eq!(f.set(name, 100.0 * paper), OK);
            }
            assert_eq!(f.set("Um", 0.5), OK);
            unsafe {
                assert_eq!(
                    fmi2SetRealInputDerivatives(f.c, &vr("Um"), 1, &order, &1.0),
                    OK
                );
            }
            f.start(None);
            for k in 0..100 {
                if k == 50 {
                    unsafe {
                        assert_eq!(
                            fmi2SetRealInputDerivatives(f.c, &vr("Ut"), 1, &order, &-0.5),
                            OK
                        );
                    }
                }
                assert_eq!(f.step(0.01 * k as f64, 0.01), OK, "{:?}", f.messages());
            }
            assert!(
                (f.get("Um") - 1.5).abs() < 1e-12,
                "Um ramped to {}",
                f.get("Um")
            );
            assert!(
                (f.get("Ut") + 0.25).abs() < 1e-12,
                "Ut ramped to {}",
                f.get("Ut")
            );
            let ramped = ["pitch", "yaw", "omega_main", "omega_tail"].map(|n| f.get(n));
            assert_eq!(f.set("Um", 1.0), OK);
            for k in 0..10 {
                assert_eq!(f.step(1.0 + 0.01 * k as f64, 0.01), OK);
            }
            assert_eq!(f.get("Um"), 1.0, "a new value holds Um");
            assert!((f.get("Ut") + 0.3).abs() < 1e-12, "Ut keeps its slope");
            ramped
        };
        let (full, reduced) = (run("full"), run("reduced"));
        for (k, name) in ["pitch", "yaw", "omega_main", "omega_tail"]
            .iter()
            .enumerate()
        {
            let gap = (full[k] - reduced[k]).abs();
            // Measured: 1.3e-7 rad in pitch, 1.2e-6 rad in yaw, 2e-5 rad/s
            // in the rotor speeds.
            assert!(
                gap < 1e-5 * reduced[k].abs().max(1.0),
                "{name}: full {}, reduced {}",
                full[k],
                reduced[k]
            );
        }
    }

    #[test]
    fn pad_parameters_are_validated_and_shape_the_full_model() {
        // The bond-graph paper's values (docs/model.md section 7).
        for (name, paper) in [
            ("Cp_translational", 1e5),
            ("Rp_translational", 1.0),
            ("Cp_rotational", 10.0),
            ("Rp_rotational", 0.01),
        ] {
            for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                let f = Fmu::new();
                assert_eq!(f.set(name, bad), ERR, "{name} = {bad}");
                let m = f.last();
                assert!(m.text.contains(name), "{}", m.text);
                assert!(
                    m.text.contains("> 0") || m.text.contains("not a finite number"),
                    "{}",
                    m.text
                );
                // In the error state now, where Get* is allowed: unchanged.
                assert_eq!(f.get(name), paper, "{name} after the refusal");
            }
        }
        // Independently of the bond graph: the pivot pad carries the
        // TRMS's weight, so twice the stiffness halves its static
        // deflection M g / Cp.
        let p = Parameters::default();
        let mass =
            trms::plant::beam::support_beam_mass(&p) + p.mcb + p.mb + p.mm + p.mmr + p.mt + p.mtr;
        let f = Fmu::new();
        assert_eq!(set_model(&f, "full"), OK);
        assert_eq!(f.set("Cp_translational", 2e5), OK);
        f.start(None);
        f.run(0.0, 0.01, 100);
        let dz = f.get("pivot_deflection_z");
        let expected = -mass * p.g / 2e5;
        assert!(
            (dz - expected).abs() < 1e-3 * expected.abs(),
            "{dz} m, {expected} m"
        );
        // Fixed: not settable while running; saved in FMU states.
        assert_eq!(f.set("Cp_translational", 3e5), ERR);
        let bytes = bytes_of(&f);
        let g = Fmu::new();
        assert_eq!(set_model(&g, "full"), OK);
        assert_eq!(deserialize(&g, &bytes), OK);
        assert_eq!(g.get("Cp_translational"), 2e5);
        assert_eq!(g.get("pivot_deflection_z"), dz);
    }

    /// As `far_times_integrate_up_to_1e8_s_and_are_refused_beyond`, with
    /// the full model: just below 1e8 s its trajectory under input jumps
    /// is the one from t = 0 (time-invariant), and beyond, the start time
    /// and a step ending there are refused with the reason.
    #[test]
    fn far_times_with_the_full_model_integrate_up_to_1e8_s_and_are_refused_beyond() {
        let near = jumps_with("full", 0.0, 1e-2).expect("from t = 0");
        let far = jumps_with("full", 1e8 - 5.0, 1e-2).expect("from t = 1e8 - 5 s");
        for (a, b) in near.iter().zip(far) {
            assert!(
                (a - b).abs() < 1e-5,
                "{near:?} from 0, {far:?} from 1e8 - 5 s"
            );
        }
        let (st, text) = jumps_with("full", 1e9, 1e-2).expect_err("refused");
        assert_eq!(st, ERR);
        assert!(
            text.contains("startTime 1e9 s is refused")
                && text.contains("resolution of time")
                && text.contains("start the experiment nearer t = 0"),
            "{text}"
        );
        let (st, text) = jumps_with("full", 1e8 - 1.0, 1e-2).expect_err("a step past 1e8 s");
        assert_eq!(st, ERR);
        assert!(text.contains("the step's end"), "{text}");
    }
}
