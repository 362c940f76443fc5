//! Hostile callers: a seeded property test that drives the exported C API
//! with random call sequences and random arguments, and checks each answer
//! against an independent model of the standard's state machine
//! (FMI 2.0 section 4.2.4) kept beside every instance.
//!
//! What is thrown at the FMU: every exported function (the Model-Exchange
//! ones too) in every state; NULL, foreign, misaligned and stale pointers
//! (components, arrays, FMU states); unknown value references and value
//! references of the wrong type; NaN, infinities, huge, zero, negative and
//! tiny step sizes and communication points; refused instantiations (NULL
//! or empty name, wrong type, wrong or NULL GUID, NULL callbacks, bad
//! resource URIs, a malformed `config.toml`); several instances at once,
//! instances freed in any state (stepping, with FMU states outstanding);
//! serialized FMU states replayed whole, truncated, extended, with one bit
//! flipped, or from another instance; one instance in ten runs the full
//! model (`model = full`, set at instantiation and after every fmi2Reset,
//! and by the random fmi2SetString calls), whose FMU states the reduced
//! model's instances must refuse and vice versa.
//!
//! What must hold after every call: the process is alive (a crash aborts
//! the test binary); the status is fmi2OK/Warning/Error only, and exactly
//! the one the model predicts (fmi2Error for a call outside its states or
//! with a refused argument, OK or Warning for a legal one); every
//! fmi2Error and fmi2Warning of an instance was explained through its
//! logger (a declared, non-NULL category); no message reports a caught
//! panic (so no panic happened inside, let alone escaped); values read
//! back are finite, fmi2LastSuccessfulTime is the model's time to the bit;
//! and after an error, the documented recovery (fmi2Reset, or
//! fmi2SetFMUstate to a state saved earlier) returns the instance to a
//! state where fmi2DoStep works again (counted, and required to happen).
//!
//! Parameters set to random values make the later life cycle uncertain
//! (the plant may refuse them): such an instance is "tainted" and its
//! ExitInitializationMode/DoStep/Get may then answer OK or Error, but no
//! other status, and it is untainted by fmi2Reset.
//!
//! Run length and seed: `TRMS_HOSTILE_CALLS` (default 240,000) and
//! `TRMS_HOSTILE_SEED` (default fixed); a failure prints the seed, the call
//! number and the last calls. The longer campaign of docs/testing.md:
//! `TRMS_HOSTILE_CALLS=10000000 TRMS_HOSTILE_SEED=7 cargo test --profile test-release -p trms-tests --test fmi2_hostile -- --nocapture`.

use std::collections::VecDeque;
use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::variables::model_description::guid;
use trms::variables::{
    table, Access, Causality, Defaults, Initial, Type, Value, Variability, Variable,
};

/// What an instance's logger saw (the logger's `componentEnvironment`).
#[derive(Default)]
struct Log {
    errors: AtomicUsize,
    warnings: AtomicUsize,
    /// A message broke a logging rule (NULL or undeclared category, NULL text).
    bad: AtomicBool,
    /// A message reported a caught panic.
    panicked: AtomicBool,
    /// The last message (for failure reports).
    last: std::sync::Mutex<String>,
}

const CATEGORIES: [&str; 4] = ["logEvents", "logStatusWarning", "logStatusError", "logAll"];

/// The test's logger: never panics (it runs inside the FMU's call).
extern "C" fn logger(
    env: Fmi2ComponentEnvironment,
    name: Fmi2String,
    status: Fmi2Status,
    category: Fmi2String,
    message: Fmi2String,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: `env` is the Log this test passed to fmi2Instantiate, alive
    // as long as the instance.
    let log = unsafe { &*(env as *const Log) };
    if name.is_null() || category.is_null() || message.is_null() {
        log.bad.store(true, Ordering::Relaxed);
        return;
    }
    // SAFETY: non-NULL C strings from the FMU, valid during the call.
    let (category, message) = unsafe { (CStr::from_ptr(category), CStr::from_ptr(message)) };
    let category = category.to_string_lossy();
    if !CATEGORIES.contains(&category.as_ref()) {
        log.bad.store(true, Ordering::Relaxed);
    }
    let text = message.to_string_lossy();
    if let Ok(mut last) = log.last.lock() {
        last.clear();
        last.push_str(&text);
    }
    if text.contains("caught panic") {
        log.panicked.store(true, Ordering::Relaxed);
    }
    match status {
        Fmi2Status::Error => log.errors.fetch_add(1, Ordering::Relaxed),
        Fmi2Status::Warning => log.warnings.fetch_add(1, Ordering::Relaxed),
        _ => 0,
    };
}

fn c_logger() -> Fmi2CallbackLogger {
    type Fixed =
        extern "C" fn(Fmi2ComponentEnvironment, Fmi2String, Fmi2Status, Fmi2String, Fmi2String);
    // SAFETY: as in tests/fmi2_api.rs: the FMU passes the 5 fixed arguments
    // only (a preformatted message), ABI-compatible on x86_64 SysV/aarch64.
    unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(logger) }
}

/// The states of section 4.2.4 an instance can be in (the model's view).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum St {
    Instantiated,
    Init,
    StepComplete,
    Terminated,
    Error,
}
use St::*;

/// The standard's table (FMI 2.0 section 4.2.4, CS), written out here
/// independently of the FMU's masks: may `f` be called in `s`?
fn allowed(f: &str, s: St) -> bool {
    match f {
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => s == Instantiated,
        "fmi2ExitInitializationMode" => s == Init,
        "fmi2DoStep" => s == StepComplete,
        "fmi2Terminate" => s == StepComplete,
        "fmi2GetReal"
        | "fmi2GetInteger"
        | "fmi2GetBoolean"
        | "fmi2GetString"
        | "fmi2GetDirectionalDerivative" => s != Instantiated,
        "fmi2SetReal"
        | "fmi2SetInteger"
        | "fmi2SetBoolean"
        | "fmi2SetString"
        | "fmi2SetRealInputDerivatives" => matches!(s, Instantiated | Init | StepComplete),
        "fmi2GetStatus"
        | "fmi2GetRealStatus"
        | "fmi2GetIntegerStatus"
        | "fmi2GetBooleanStatus"
        | "fmi2GetStringStatus" => {
            matches!(s, StepComplete | Terminated)
        }
        // Reset, SetDebugLogging, the FMU-state functions: every state.
        _ => true,
    }
}

/// Far from t = 0 (the experiments started at 1e7 s; beyond 1e8 s they are
/// refused) the solver's smallest step, relative to t, can approach what
/// an input jump needs (the armature currents' time constants): fmi2DoStep
/// may then refuse the step with a logged reason ("step size too small"),
/// which is allowed, not a crash.
fn far(t: f64) -> bool {
    t.abs() > 1e6
}

/// What the model of an instance remembers (also what a saved FMU state
/// restores).
#[derive(Clone, Copy, Debug)]
struct Model {
    state: St,
    time: f64,
    stop: Option<f64>,
    tainted: bool,
    /// `model = full` (the 61-state bond graph): a saved state restores
    /// only into an instance with the same model.
    full: bool,
}

impl Model {
    fn new() -> Model {
        Model {
            state: Instantiated,
            time: 0.0,
            stop: None,
            tainted: false,
            full: false,
        }
    }
}

struct Fmu {
    c: Fmi2Component,
    log: Box<Log>,
    logged: bool,
    model: Model,
    /// FMU states handed out, with the model they restore and their
    /// number (what the call log names them by: addresses differ between
    /// runs).
    states: Vec<(Fmi2FmuState, Model, usize)>,
    /// Addresses of FMU states already freed (stale pointers to try), with
    /// their numbers; the last [`STALE_KEPT`].
    freed: Vec<(Fmi2FmuState, usize)>,
    /// Serialized states, with the model they restore.
    bytes: Vec<(Vec<u8>, Model)>,
    /// Left the error state by a documented recovery, no step done since.
    recovering: bool,
    /// One of the campaign's full-model instances: `model = full` is set
    /// at instantiation and again after every fmi2Reset (guided calls).
    runs_full: bool,
}

/// One instance in this many runs the full model: each of its
/// initializations and restored FMU states builds the 61-state bond graph
/// (milliseconds), so one in ten takes the default campaign from 2 s to
/// 7-18 s wall (3,415 full-model steps of 56,013).
const FULL_SHARE: u32 = 10;

/// How many freed FMU-state addresses an instance keeps as stale pointers.
const STALE_KEPT: usize = 16;

/// The allowed outcomes of one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Expect {
    Ok,
    OkOrWarning,
    Warning,
    Error,
    /// A tainted instance: OK, Warning or Error.
    Any,
}

impl Expect {
    fn admits(self, s: Fmi2Status) -> bool {
        match self {
            Expect::Ok => s == Fmi2Status::Ok,
            Expect::OkOrWarning => matches!(s, Fmi2Status::Ok | Fmi2Status::Warning),
            Expect::Warning => s == Fmi2Status::Warning,
            Expect::Error => s == Fmi2Status::Error,
            Expect::Any => matches!(s, Fmi2Status::Ok | Fmi2Status::Warning | Fmi2Status::Error),
        }
    }
    /// The outcome of several values set in order (the FMU stops at the
    /// first refusal).
    fn then(self, next: Expect) -> Expect {
        use Expect::*;
        match (self, next) {
            // A definite refusal ends the call with fmi2Error, whatever
            // the values before it did.
            (Error, _) | (_, Error) => Error,
            (Any, _) | (_, Any) => Any,
            (Warning, _) | (_, Warning) => Warning,
            (OkOrWarning, _) | (_, OkOrWarning) => OkOrWarning,
            (Ok, Ok) => Ok,
        }
    }
}

/// What the model description declares, where it changes what a call
/// may answer (Model Exchange, directional derivatives).
struct Capabilities {
    model_exchange: bool,
    directional_derivatives: bool,
}

impl Capabilities {
    fn of_this_fmu() -> Capabilities {
        let xml = trms::variables::model_description::model_description_xml(
            &trms::config::Config::default(),
        )
        .unwrap();
        Capabilities {
            model_exchange: xml.contains("<ModelExchange"),
            directional_derivatives: xml.contains("providesDirectionalDerivative=\"true\""),
        }
    }
}

/// Counters for the README's table.
#[derive(Default, Debug)]
struct Tally {
    calls: usize,
    errors: usize,
    warnings: usize,
    instantiations: usize,
    refused_instantiations: usize,
    frees_while_stepping: usize,
    corrupted_states_refused: usize,
    recoveries: usize,
    steps: usize,
    /// fmi2DoStep calls that advanced a full-model instance.
    full_steps: usize,
    /// fmi2GetDirectionalDerivative calls answered fmi2OK, and how many of
    /// them by a running full model.
    directional: usize,
    full_directional: usize,
}

struct Campaign {
    rng: ChaCha8Rng,
    seed: u64,
    fmus: Vec<Fmu>,
    vars: Vec<Variable>,
    defaults: Defaults,
    guid: CString,
    history: VecDeque<String>,
    tally: Tally,
    bad_config_dir: tempfile::TempDir,
    /// A zeroed, aligned block: a "component" or "FMU state" that is not one.
    decoy: Box<[u64; 64]>,
    /// The current call passes the instance's own component (so its
    /// logger must explain an error).
    genuine: bool,
    capabilities: Capabilities,
    last_at: std::time::Instant,
    slowest: (f64, String),
    /// FMU states numbered so far.
    state_ids: usize,
    /// Every call and its status, when recorded (the reproducibility test).
    trace: Option<Vec<String>>,
}

macro_rules! check {
    ($camp:expr, $cond:expr, $($fmt:tt)*) => {
        if !$cond {
            $camp.fail(&format!($($fmt)*));
        }
    };
}

impl Campaign {
    fn new(seed: u64) -> Campaign {
        let bad_config_dir = tempfile::tempdir().unwrap();
        std::fs::write(
            bad_config_dir.path().join("config.toml"),
            "[parameters\nRam = = 'x'",
        )
        .unwrap();
        Campaign {
            rng: ChaCha8Rng::seed_from_u64(seed),
            seed,
            fmus: Vec::new(),
            vars: table(),
            defaults: Defaults::new(trms::config::Config::default()),
            guid: CString::new(guid()).unwrap(),
            history: VecDeque::new(),
            tally: Tally::default(),
            bad_config_dir,
            decoy: Box::new([0; 64]),
            genuine: true,
            capabilities: Capabilities::of_this_fmu(),
            last_at: std::time::Instant::now(),
            slowest: (0.0, String::new()),
            state_ids: 0,
            trace: None,
        }
    }

    fn fail(&self, what: &str) -> ! {
        let last: Vec<&String> = self.history.iter().collect();
        panic!(
            "hostile-caller property failed at call {} with TRMS_HOSTILE_SEED={}: {what}\nlast calls (oldest first):\n  {}",
            self.tally.calls,
            self.seed,
            last.iter().map(|s| s.as_str()).collect::<Vec<_>>().join("\n  ")
        );
    }

    fn note(&mut self, what: String) {
        let now = std::time::Instant::now();
        if let Some(last) = self.history.back() {
            let dt = now.duration_since(self.last_at).as_secs_f64();
            if dt > self.slowest.0 {
                self.slowest = (dt, last.clone());
            }
        }
        self.last_at = now;
        if self.history.len() == 24 {
            self.history.pop_front();
        }
        if let Some(trace) = &mut self.trace {
            trace.push(what.clone());
        }
        self.history.push_back(what);
        self.tally.calls += 1;
    }

    /// Checks a status against the model, the logger's explanation, and
    /// moves the model to the error state on fmi2Error.
    fn judge(&mut self, k: usize, before: (usize, usize), status: Fmi2Status, expect: Expect) {
        if let Some(last) = self.trace.as_mut().and_then(|t| t.last_mut()) {
            last.push_str(" -> ");
            last.push_str(status.name());
        }
        let f = &self.fmus[k];
        check!(
            self,
            expect.admits(status),
            "{} returned {}, expected {expect:?} (instance in {:?}; last message: {})",
            self.history.back().unwrap(),
            status.name(),
            f.model.state,
            f.log.last.lock().map(|m| m.clone()).unwrap_or_default()
        );
        if f.logged && self.genuine {
            let errors = f.log.errors.load(Ordering::Relaxed);
            let warnings = f.log.warnings.load(Ordering::Relaxed);
            if status == Fmi2Status::Error {
                check!(
                    self,
                    errors > before.0,
                    "an fmi2Error without a logged reason"
                );
            }
            if status == Fmi2Status::Warning {
                check!(
                    self,
                    warnings > before.1,
                    "an fmi2Warning without a logged reason"
                );
            }
        }
        check!(
            self,
            !f.log.bad.load(Ordering::Relaxed),
            "a log message broke the rules"
        );
        check!(
            self,
            !f.log.panicked.load(Ordering::Relaxed),
            "the FMU caught a panic"
        );
        match status {
            // A foreign component reaches no instance: its state is unchanged.
            Fmi2Status::Error if !self.genuine => self.tally.errors += 1,
            Fmi2Status::Error => {
                self.tally.errors += 1;
                let f = &mut self.fmus[k];
                f.model.state = Error;
                f.recovering = false;
            }
            Fmi2Status::Warning => self.tally.warnings += 1,
            _ => {}
        }
    }

    fn counts(&self, k: usize) -> (usize, usize) {
        let log = &self.fmus[k].log;
        (
            log.errors.load(Ordering::Relaxed),
            log.warnings.load(Ordering::Relaxed),
        )
    }

    /// The component to pass for instance `k`: usually its own, sometimes
    /// NULL, a decoy (zeroed memory) or a misaligned address.
    fn component(&mut self, k: usize) -> (Fmi2Component, bool) {
        match self.rng.random_range(0..40) {
            0 => (null_mut(), false),
            1 => (self.decoy.as_mut_ptr().cast(), false),
            2 => (self.fmus[k].c.cast::<u8>().wrapping_add(1).cast(), false),
            _ => (self.fmus[k].c, true),
        }
    }

    fn instantiate(&mut self) {
        let log = Box::<Log>::default();
        let env = &*log as *const Log as *mut c_void;
        let functions = Fmi2CallbackFunctions {
            logger: Some(c_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: env,
        };
        let silent = Fmi2CallbackFunctions {
            logger: None,
            ..functions
        };
        let name = CString::new(format!("hostile{}", self.tally.instantiations)).unwrap();
        let bad_guid = CString::new("{not-the-guid}").unwrap();
        let bad_uri = CString::new("http://example.com/resources").unwrap();
        let missing = CString::new("file:///nonexistent/trms%20resources").unwrap();
        let bad_config =
            CString::new(format!("file://{}", self.bad_config_dir.path().display())).unwrap();
        let empty = CString::new("").unwrap();
        let mut valid = true;
        let mut logged = true;
        let r = &mut self.rng;
        let name_p: *const c_char = match r.random_range(0..30) {
            0 => {
                valid = false;
                null()
            }
            1 => {
                valid = false;
                empty.as_ptr()
            }
            _ => name.as_ptr(),
        };
        let mut model_exchange = false;
        let kind = match r.random_range(0..30) {
            0 => {
                // Valid only if the FMU declares Model Exchange; such an
                // instance is freed at once (this campaign models the
                // Co-Simulation state machine).
                model_exchange = self.capabilities.model_exchange;
                valid &= model_exchange;
                fmi2_type::MODEL_EXCHANGE
            }
            1 => {
                valid = false;
                r.random_range(2..1000)
            }
            _ => fmi2_type::CO_SIMULATION,
        };
        let guid_p = match r.random_range(0..30) {
            0 => {
                valid = false;
                null()
            }
            1 => {
                valid = false;
                bad_guid.as_ptr()
            }
            _ => self.guid.as_ptr(),
        };
        let location = match r.random_range(0..30) {
            0 => {
                valid = false;
                bad_uri.as_ptr()
            }
            1 => {
                valid = false;
                bad_config.as_ptr()
            }
            2 => missing.as_ptr(),
            _ => null(),
        };
        let callbacks: *const Fmi2CallbackFunctions = match r.random_range(0..30) {
            0 => {
                valid = false;
                null()
            }
            1 => {
                logged = false;
                &silent
            }
            _ => &functions,
        };
        let logging_on = r.random_range(0..2);
        self.note(format!(
            "fmi2Instantiate(kind {kind}, valid arguments: {valid}, logger: {logged})"
        ));
        // SAFETY: every pointer is NULL or valid during the call.
        let c = unsafe {
            fmi2Instantiate(
                name_p, kind, guid_p, location, callbacks, FMI2_FALSE, logging_on,
            )
        };
        if !valid {
            check!(
                self,
                c.is_null(),
                "a refused instantiation returned an instance"
            );
            if !callbacks.is_null() && logged {
                check!(
                    self,
                    log.errors.load(Ordering::Relaxed) > 0,
                    "a refused instantiation without a logged reason"
                );
            }
            self.tally.refused_instantiations += 1;
            return;
        }
        check!(self, !c.is_null(), "a valid instantiation returned NULL");
        self.tally.instantiations += 1;
        if model_exchange {
            // SAFETY: `c` from fmi2Instantiate, not used again.
            unsafe { fmi2FreeInstance(c) };
            return;
        }
        let runs_full = self.rng.random_range(0..FULL_SHARE) == 0;
        self.fmus.push(Fmu {
            c,
            log,
            logged,
            model: Model::new(),
            states: Vec::new(),
            freed: Vec::new(),
            bytes: Vec::new(),
            recovering: false,
            runs_full,
        });
    }

    fn free(&mut self, k: usize) {
        let f = self.fmus.swap_remove(k);
        if f.model.state == StepComplete {
            self.tally.frees_while_stepping += 1;
        }
        self.note(format!(
            "fmi2FreeInstance(in {:?}, {} FMU states outstanding)",
            f.model.state,
            f.states.len()
        ));
        // SAFETY: `c` from fmi2Instantiate, never used again.
        unsafe { fmi2FreeInstance(f.c) };
    }

    /// A value reference: of a variable of the type (mostly), of another
    /// type, or of none.
    fn vr(&mut self, ty: Type) -> u32 {
        match self.rng.random_range(0..20) {
            0 => u32::MAX,
            1 => self.vars.len() as u32 + self.rng.random_range(0..1000),
            _ => {
                let of_type: Vec<u32> = self
                    .vars
                    .iter()
                    .filter(|v| v.ty == ty || self.rng.random_range(0..10) == 0)
                    .map(|v| v.value_reference)
                    .collect();
                *of_type.choose(&mut self.rng).unwrap_or(&0)
            }
        }
    }

    fn real(&mut self) -> f64 {
        let r = &mut self.rng;
        *[
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            1e308,
            -1e308,
            5e-324,
            1.0,
            -3.0,
            2.5,
            -2.5,
            2.5000000001,
            r.random_range(-3.0..3.0),
            r.random_range(-1e3..1e3),
        ]
        .choose(r)
        .unwrap()
    }

    /// The outcome of setting variable `vr` of type `ty` to `value` in state `s`.
    fn set_outcome(&self, s: St, vr: u32, ty: Type, value: Value, tainted: &mut bool) -> Expect {
        let Some(v) = self.vars.get(vr as usize).filter(|v| v.ty == ty) else {
            return Expect::Error;
        };
        let settable = match v.causality {
            Causality::Input => true,
            Causality::Parameter => match s {
                Instantiated | Init => matches!(v.initial, Some(Initial::Exact | Initial::Approx)),
                _ => v.variability == Variability::Tunable,
            },
            _ => false,
        };
        if !settable {
            return Expect::Error;
        }
        match value {
            Value::Real(x) if !x.is_finite() => Expect::Error,
            Value::Real(x) if v.causality == Causality::Input => {
                if x.abs() <= 2.5 {
                    Expect::Ok
                } else {
                    Expect::Warning
                }
            }
            Value::Real(x) => {
                if Some(Value::Real(x)) == v.start(&self.defaults) {
                    Expect::Ok
                } else {
                    *tainted = true;
                    Expect::Any
                }
            }
            Value::Boolean(b) => {
                if Some(Value::Boolean(b)) == v.start(&self.defaults) && s != StepComplete {
                    Expect::Ok
                } else {
                    *tainted = true;
                    Expect::Any
                }
            }
            // `model`: `reduced` and `full` are accepted (settable exactly
            // before initialization, by the check above); anything else
            // this campaign passes ("Full", printf directives) is no
            // model's name.
            Value::String(t) => {
                if matches!(t.to_bytes(), b"reduced" | b"full") {
                    Expect::Ok
                } else {
                    Expect::Error
                }
            }
        }
    }

    /// One random call on instance `k`.
    fn call(&mut self, k: usize) {
        let (c, real_c) = self.component(k);
        self.genuine = real_c;
        let before = self.counts(k);
        let s = self.fmus[k].model.state;
        let tainted = self.fmus[k].model.tainted;
        // Outside its states every call is fmi2Error; a foreign component too.
        let gate = |f: &str, legal: Expect| -> Expect {
            if !real_c || !allowed(f, s) {
                Expect::Error
            } else {
                legal
            }
        };
        let op = self.rng.random_range(0..100);
        let (status, expect) = match op {
            0..=2 => {
                let on = self.rng.random_range(0..2);
                let names: Vec<CString> = (0..self.rng.random_range(0..3))
                    .map(|_| {
                        let n = if self.rng.random_range(0..4) == 0 {
                            "logNothing"
                        } else {
                            CATEGORIES.choose(&mut self.rng).unwrap()
                        };
                        CString::new(n).unwrap()
                    })
                    .collect();
                let mut ptrs: Vec<*const c_char> = names.iter().map(|n| n.as_ptr()).collect();
                let mut valid = names.iter().all(|n| n.to_str() != Ok("logNothing"));
                let arr = match self.rng.random_range(0..10) {
                    0 if !ptrs.is_empty() => {
                        valid = false;
                        null()
                    }
                    1 if !ptrs.is_empty() => {
                        valid = false;
                        ptrs[0] = null();
                        ptrs.as_ptr()
                    }
                    _ => ptrs.as_ptr(),
                };
                self.note(format!(
                    "fmi2SetDebugLogging({on}, {names:?}, valid {valid})"
                ));
                // SAFETY: `arr` NULL or `ptrs.len()` valid entries (NULL or C strings).
                let st = unsafe { fmi2SetDebugLogging(c, on, ptrs.len(), arr) };
                let legal = if valid { Expect::Ok } else { Expect::Error };
                (st, gate("fmi2SetDebugLogging", legal))
            }
            3..=6 => {
                let r = &mut self.rng;
                let tol_defined = r.random_range(0..2);
                let tol = *[1e-6, 1e-4, 0.0, -1.0, f64::NAN, 1.0, 1e-13]
                    .choose(r)
                    .unwrap();
                let start = *[0.0, 0.0, 1.5, -3.0, 1e7, 1e9, f64::NAN, f64::INFINITY]
                    .choose(r)
                    .unwrap();
                let stop_defined = r.random_range(0..2);
                let stop = start + *[10.0, 0.5, -1.0, f64::NAN].choose(r).unwrap();
                // Times beyond 1e8 s are refused: the resolution of time
                // there is too coarse for the integrator's steps.
                let valid = (tol_defined == 0 || (1e-12..=1e-2).contains(&tol))
                    && start.is_finite()
                    && start.abs() <= 1e8
                    && (stop_defined == 0 || (stop.is_finite() && stop >= start && stop <= 1e8));
                self.note(format!(
                    "fmi2SetupExperiment(tol {tol_defined}:{tol}, start {start}, stop {stop_defined}:{stop})"
                ));
                // SAFETY: a component (or not) and plain values.
                let st =
                    unsafe { fmi2SetupExperiment(c, tol_defined, tol, start, stop_defined, stop) };
                let expect = gate(
                    "fmi2SetupExperiment",
                    if valid { Expect::Ok } else { Expect::Error },
                );
                if expect == Expect::Ok && st == Fmi2Status::Ok {
                    let m = &mut self.fmus[k].model;
                    m.time = start;
                    m.stop = (stop_defined != 0).then_some(stop);
                }
                (st, expect)
            }
            7..=9 => {
                self.note("fmi2EnterInitializationMode".into());
                // SAFETY: as above.
                let st = unsafe { fmi2EnterInitializationMode(c) };
                let e = gate("fmi2EnterInitializationMode", Expect::Ok);
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.state = Init;
                }
                (st, e)
            }
            10..=12 => {
                self.note("fmi2ExitInitializationMode".into());
                // SAFETY: as above.
                let st = unsafe { fmi2ExitInitializationMode(c) };
                let legal = if tainted { Expect::Any } else { Expect::Ok };
                let e = gate("fmi2ExitInitializationMode", legal);
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.state = StepComplete;
                }
                (st, e)
            }
            13 => {
                self.note("fmi2Terminate".into());
                // SAFETY: as above.
                let st = unsafe { fmi2Terminate(c) };
                let e = gate("fmi2Terminate", Expect::Ok);
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.state = Terminated;
                }
                (st, e)
            }
            14..=16 => {
                self.note(format!("fmi2Reset (from {s:?})"));
                // SAFETY: as above.
                let st = unsafe { fmi2Reset(c) };
                let e = gate("fmi2Reset", Expect::Ok);
                if st == Fmi2Status::Ok {
                    let f = &mut self.fmus[k];
                    f.recovering |= s == Error;
                    f.model = Model::new();
                }
                (st, e)
            }
            17..=26 => self.get(c, k, gate),
            27..=38 => self.set(c, k, gate),
            39..=41 => self.set_derivatives(c, k, gate),
            42..=58 => self.do_step(c, k, gate),
            59..=61 => self.statuses(c, k, gate),
            62..=63 => self.unsupported(c),
            64 if self.capabilities.directional_derivatives => self.directional(c, k, gate),
            64 => self.unsupported(c),
            65..=89 => self.fmu_state(c, k, real_c),
            _ => self.serialized(c, k, real_c),
        };
        self.judge(k, before, status, expect);
    }

    fn get(
        &mut self,
        c: Fmi2Component,
        k: usize,
        gate: impl Fn(&str, Expect) -> Expect,
    ) -> (Fmi2Status, Expect) {
        let s = self.fmus[k].model.state;
        let tainted = self.fmus[k].model.tainted;
        let ty = *[
            Type::Real,
            Type::Real,
            Type::Boolean,
            Type::Integer,
            Type::String,
        ]
        .choose(&mut self.rng)
        .unwrap();
        let n = self.rng.random_range(0..5);
        let vrs: Vec<u32> = (0..n).map(|_| self.vr(ty)).collect();
        let mut legal = if vrs
            .iter()
            .all(|&vr| self.vars.get(vr as usize).is_some_and(|v| v.ty == ty))
        {
            Expect::Ok
        } else {
            Expect::Error
        };
        // Before initialization (and in error) the outputs are computed
        // from the parameters set so far, which a tainted instance may have
        // made unacceptable.
        if tainted && legal == Expect::Ok {
            legal = Expect::Any;
        }
        let null_vr = n > 0 && self.rng.random_range(0..15) == 0;
        let null_values = n > 0 && self.rng.random_range(0..15) == 0;
        if null_vr || null_values {
            legal = Expect::Error;
        }
        let vr_p = if null_vr { null() } else { vrs.as_ptr() };
        self.note(format!(
            "fmi2Get{}({vrs:?}, NULL vr {null_vr}, NULL values {null_values}) in {s:?}",
            ty.name()
        ));
        let (f, st) = match ty {
            Type::Real => {
                let mut out = vec![f64::NAN; n];
                let p = if null_values {
                    null_mut()
                } else {
                    out.as_mut_ptr()
                };
                // SAFETY: arrays of n elements or NULL.
                let st = unsafe { fmi2GetReal(c, vr_p, n, p) };
                if st == Fmi2Status::Ok && !tainted {
                    check!(
                        self,
                        out.iter().all(|x| x.is_finite()),
                        "fmi2GetReal gave {out:?}"
                    );
                }
                ("fmi2GetReal", st)
            }
            Type::Boolean => {
                let mut out = vec![-7; n];
                let p = if null_values {
                    null_mut()
                } else {
                    out.as_mut_ptr()
                };
                // SAFETY: as above.
                let st = unsafe { fmi2GetBoolean(c, vr_p, n, p) };
                if st == Fmi2Status::Ok {
                    check!(
                        self,
                        out.iter().all(|&b| b == 0 || b == 1),
                        "fmi2GetBoolean gave {out:?}"
                    );
                }
                ("fmi2GetBoolean", st)
            }
            Type::Integer => {
                let mut out = vec![0; n];
                let p = if null_values {
                    null_mut()
                } else {
                    out.as_mut_ptr()
                };
                // SAFETY: as above.
                ("fmi2GetInteger", unsafe { fmi2GetInteger(c, vr_p, n, p) })
            }
            Type::String => {
                let mut out = vec![null(); n];
                let p = if null_values {
                    null_mut()
                } else {
                    out.as_mut_ptr()
                };
                // SAFETY: as above.
                ("fmi2GetString", unsafe { fmi2GetString(c, vr_p, n, p) })
            }
        };
        (st, gate(f, legal))
    }

    fn set(
        &mut self,
        c: Fmi2Component,
        k: usize,
        gate: impl Fn(&str, Expect) -> Expect,
    ) -> (Fmi2Status, Expect) {
        let s = self.fmus[k].model.state;
        let ty = *[
            Type::Real,
            Type::Real,
            Type::Real,
            Type::Boolean,
            Type::Integer,
            Type::String,
        ]
        .choose(&mut self.rng)
        .unwrap();
        let n = self.rng.random_range(0..4);
        let vrs: Vec<u32> = (0..n).map(|_| self.vr(ty)).collect();
        let null_vr = n > 0 && self.rng.random_range(0..15) == 0;
        let null_values = n > 0 && self.rng.random_range(0..15) == 0;
        let vr_p = if null_vr { null() } else { vrs.as_ptr() };
        let mut taint = false;
        let mut legal = Expect::Ok;
        let st;
        let f;
        match ty {
            Type::Real | Type::Boolean => {
                let values: Vec<Value> = vrs
                    .iter()
                    .map(|&vr| {
                        let start = self
                            .vars
                            .get(vr as usize)
                            .and_then(|v| v.start(&self.defaults));
                        if ty == Type::Real {
                            match start {
                                Some(Value::Real(x)) if self.rng.random_range(0..2) == 0 => {
                                    Value::Real(x)
                                }
                                _ => Value::Real(self.real()),
                            }
                        } else {
                            Value::Boolean(self.rng.random_range(0..2) == 1)
                        }
                    })
                    .collect();
                for (&vr, v) in vrs.iter().zip(&values) {
                    legal = legal.then(self.set_outcome(s, vr, ty, v.clone(), &mut taint));
                }
                self.note(format!(
                    "fmi2Set{}({vrs:?}, {values:?}, NULL vr {null_vr}, NULL values {null_values}) in {s:?}",
                    ty.name()
                ));
                if ty == Type::Real {
                    let xs: Vec<f64> = values
                        .iter()
                        .map(|v| match v {
                            Value::Real(x) => *x,
                            _ => 0.0,
                        })
                        .collect();
                    let p = if null_values { null() } else { xs.as_ptr() };
                    // SAFETY: arrays of n elements or NULL.
                    st = unsafe { fmi2SetReal(c, vr_p, n, p) };
                    f = "fmi2SetReal";
                } else {
                    let xs: Vec<Fmi2Boolean> = values
                        .iter()
                        .map(|v| i32::from(matches!(v, Value::Boolean(true))))
                        .collect();
                    let p = if null_values { null() } else { xs.as_ptr() };
                    // SAFETY: as above.
                    st = unsafe { fmi2SetBoolean(c, vr_p, n, p) };
                    f = "fmi2SetBoolean";
                }
            }
            Type::Integer => {
                legal = if n == 0 { Expect::Ok } else { Expect::Error };
                self.note(format!("fmi2SetInteger({vrs:?}) in {s:?}"));
                let xs = vec![3; n];
                let p = if null_values { null() } else { xs.as_ptr() };
                // SAFETY: as above.
                st = unsafe { fmi2SetInteger(c, vr_p, n, p) };
                f = "fmi2SetInteger";
            }
            Type::String => {
                let texts = ["%s%n%x", "reduced", "Full", "full"].map(|t| CString::new(t).unwrap());
                let picked: Vec<&CString> = (0..n)
                    .map(|_| texts.choose(&mut self.rng).unwrap())
                    .collect();
                // The values are set in order up to the first refusal: the
                // model an accepted `model` value selects stays selected.
                let mut full = self.fmus[k].model.full;
                let mut refused = false;
                for (&vr, t) in vrs.iter().zip(&picked) {
                    let value = Value::String((*t).clone().into());
                    let outcome = self.set_outcome(s, vr, ty, value, &mut taint);
                    refused |= outcome == Expect::Error;
                    if !refused {
                        full = t.to_bytes() == b"full";
                    }
                    legal = legal.then(outcome);
                }
                if !(null_vr || null_values) && gate("fmi2SetString", Expect::Ok) == Expect::Ok {
                    self.fmus[k].model.full = full;
                }
                self.note(format!("fmi2SetString({vrs:?}, {picked:?}) in {s:?}"));
                let xs: Vec<_> = picked.iter().map(|t| t.as_ptr()).collect();
                let p = if null_values { null() } else { xs.as_ptr() };
                // SAFETY: as above.
                st = unsafe { fmi2SetString(c, vr_p, n, p) };
                f = "fmi2SetString";
            }
        }
        if null_vr || null_values {
            legal = Expect::Error;
            taint = false;
        }
        let expect = gate(f, legal);
        if taint && expect != Expect::Error {
            self.fmus[k].model.tainted = true;
        }
        (st, expect)
    }

    fn set_derivatives(
        &mut self,
        c: Fmi2Component,
        k: usize,
        gate: impl Fn(&str, Expect) -> Expect,
    ) -> (Fmi2Status, Expect) {
        let s = self.fmus[k].model.state;
        let n = self.rng.random_range(0..3);
        let vrs: Vec<u32> = (0..n)
            .map(|_| {
                if self.rng.random_range(0..3) == 0 {
                    self.vr(Type::Real)
                } else {
                    self.rng.random_range(0..2)
                }
            })
            .collect();
        let orders: Vec<i32> = (0..n)
            .map(|_| *[1, 1, 1, 0, 2, -1].choose(&mut self.rng).unwrap())
            .collect();
        let values: Vec<f64> = (0..n).map(|_| self.real()).collect();
        let mut legal = Expect::Ok;
        for ((&vr, &o), &x) in vrs.iter().zip(&orders).zip(&values) {
            let input = self
                .vars
                .get(vr as usize)
                .is_some_and(|v| v.causality == Causality::Input);
            if !(input && o == 1 && x.is_finite()) {
                legal = Expect::Error;
            }
        }
        let null_vr = n > 0 && self.rng.random_range(0..15) == 0;
        if null_vr {
            legal = Expect::Error;
        }
        self.note(format!(
            "fmi2SetRealInputDerivatives({vrs:?}, {orders:?}, {values:?}, NULL vr {null_vr}) in {s:?}"
        ));
        let vr_p = if null_vr { null() } else { vrs.as_ptr() };
        // SAFETY: arrays of n elements or NULL.
        let st =
            unsafe { fmi2SetRealInputDerivatives(c, vr_p, n, orders.as_ptr(), values.as_ptr()) };
        let expect = gate("fmi2SetRealInputDerivatives", legal);
        // Absurd but finite slopes (1e308 V/s) are accepted and can make a
        // later step fail on a non-finite right-hand side (with a logged
        // reason): what follows is uncertain, as after random parameters.
        if expect == Expect::Ok && values.iter().any(|x| x.abs() > 1e6) {
            self.fmus[k].model.tainted = true;
        }
        (st, expect)
    }

    fn do_step(
        &mut self,
        c: Fmi2Component,
        k: usize,
        gate: impl Fn(&str, Expect) -> Expect,
    ) -> (Fmi2Status, Expect) {
        let m = self.fmus[k].model;
        let t = m.time;
        let tol = 1e-9 * t.abs().max(1.0);
        let r = &mut self.rng;
        let (current, current_ok) = match r.random_range(0..20) {
            0 => (f64::NAN, false),
            1 => (f64::INFINITY, false),
            2 => (t + 0.5 + t.abs() * 1e-6, false),
            3 => (t - 1.0 - t.abs() * 1e-6, false),
            4 => (t + 0.1 * tol, true),
            _ => (t, true),
        };
        let (h, h_ok) = match r.random_range(0..40) {
            0 => (0.0, false),
            1 => (-0.01, false),
            2 => (f64::NAN, false),
            3 => (f64::INFINITY, false),
            4 => (f64::NEG_INFINITY, false),
            5 => (-0.0, false),
            6 => (1e-12, true),
            // Below the resolution of time (16 ulps of max(1, |t|)): refused.
            7 => (5e-324, false),
            8 => (r.random_range(0.5..3.0), true),
            // A long step: 1000 integrator steps of the 0.1 s cap (10 for
            // the full model, whose steps cost a hundred times more).
            9 if r.random_range(0..4) == 0 => (if m.full { 1.0 } else { 100.0 }, true),
            _ => (*[1e-3, 0.01, 0.01, 0.02, 0.05].choose(r).unwrap(), true),
        };
        // A huge step (past anything one call can integrate): refused at
        // once, not after seconds of work (the test's time shows it).
        let (h, h_ok) = if r.random_range(0..50) == 0 {
            (*[1e300, 1e30, 1e6].choose(r).unwrap(), false)
        } else {
            (h, h_ok)
        };
        let past_stop = m
            .stop
            .is_some_and(|stop| t + h > stop + 1e-9 * stop.abs().max(1.0));
        let valid = current_ok && h_ok && !past_stop;
        let legal = match (valid, m.tainted || far(t)) {
            (false, _) => Expect::Error,
            (true, false) => Expect::Ok,
            (true, true) => Expect::Any,
        };
        self.note(format!(
            "fmi2DoStep({current}, {h:e}) at t = {t} in {:?}",
            m.state
        ));
        // SAFETY: a component (or not) and plain values.
        let st = unsafe { fmi2DoStep(c, current, h, FMI2_TRUE) };
        let expect = gate("fmi2DoStep", legal);
        if st == Fmi2Status::Ok && expect != Expect::Error {
            self.tally.steps += 1;
            self.tally.full_steps += usize::from(m.full);
            let f = &mut self.fmus[k];
            f.model.time = t + h;
            if f.recovering {
                f.recovering = false;
                self.tally.recoveries += 1;
            }
        }
        (st, expect)
    }

    fn statuses(
        &mut self,
        c: Fmi2Component,
        k: usize,
        gate: impl Fn(&str, Expect) -> Expect,
    ) -> (Fmi2Status, Expect) {
        let s = self.fmus[k].model.state;
        let t = self.fmus[k].model.time;
        let kind = self.rng.random_range(-1..6);
        let null_value = self.rng.random_range(0..8) == 0;
        match self.rng.random_range(0..5) {
            0 => {
                self.note(format!(
                    "fmi2GetRealStatus({kind}, NULL {null_value}) in {s:?}"
                ));
                let mut v = f64::NAN;
                let p = if null_value {
                    null_mut()
                } else {
                    &mut v as *mut f64
                };
                // SAFETY: `p` NULL or valid.
                let st = unsafe { fmi2GetRealStatus(c, kind, p) };
                let legal = if kind == fmi2_status_kind::LAST_SUCCESSFUL_TIME && !null_value {
                    Expect::Ok
                } else {
                    Expect::Error
                };
                let expect = gate("fmi2GetRealStatus", legal);
                if st == Fmi2Status::Ok && expect == Expect::Ok {
                    check!(
                        self,
                        v.to_bits() == t.to_bits(),
                        "fmi2LastSuccessfulTime {v} is not the model's time {t}"
                    );
                }
                (st, expect)
            }
            1 => {
                self.note(format!(
                    "fmi2GetBooleanStatus({kind}, NULL {null_value}) in {s:?}"
                ));
                let mut v = -1;
                let p = if null_value {
                    null_mut()
                } else {
                    &mut v as *mut i32
                };
                // SAFETY: as above.
                let st = unsafe { fmi2GetBooleanStatus(c, kind, p) };
                let legal = if kind == fmi2_status_kind::TERMINATED && !null_value {
                    Expect::Ok
                } else {
                    Expect::Error
                };
                let expect = gate("fmi2GetBooleanStatus", legal);
                if st == Fmi2Status::Ok {
                    check!(self, v == FMI2_FALSE, "fmi2Terminated = {v}");
                }
                (st, expect)
            }
            2 => {
                self.note(format!("fmi2GetStatus({kind}) in {s:?}"));
                let mut v = Fmi2Status::Ok;
                // SAFETY: as above.
                let st = unsafe { fmi2GetStatus(c, kind, &mut v) };
                (st, gate("fmi2GetStatus", Expect::Error))
            }
            3 => {
                self.note(format!("fmi2GetIntegerStatus({kind}) in {s:?}"));
                let mut v = 0;
                // SAFETY: as above.
                let st = unsafe { fmi2GetIntegerStatus(c, kind, &mut v) };
                (st, gate("fmi2GetIntegerStatus", Expect::Error))
            }
            _ => {
                self.note(format!("fmi2GetStringStatus({kind}) in {s:?}"));
                let mut v = null();
                // SAFETY: as above.
                let st = unsafe { fmi2GetStringStatus(c, kind, &mut v) };
                (st, gate("fmi2GetStringStatus", Expect::Error))
            }
        }
    }

    /// fmi2GetDirectionalDerivative with random unknowns, knowns and
    /// seeds (NaN, infinities, wrong value references, NULL arrays). The
    /// rule, written from FMI 2.0 section 2.1.9 and the model description:
    /// the unknowns are outputs or state derivatives, the knowns inputs or
    /// continuous states (only the inputs once the full model runs: it has
    /// no states of the description's), every seed finite. An accepted
    /// call with moderate seeds writes finite partial derivatives.
    fn directional(
        &mut self,
        c: Fmi2Component,
        k: usize,
        gate: impl Fn(&str, Expect) -> Expect,
    ) -> (Fmi2Status, Expect) {
        let m = self.fmus[k].model;
        let pick = |this: &mut Self, wanted: &dyn Fn(&Variable) -> bool| -> u32 {
            if this.rng.random_range(0..4) == 0 {
                return this.vr(Type::Real);
            }
            let rows: Vec<u32> = this
                .vars
                .iter()
                .filter(|v| wanted(v))
                .map(|v| v.value_reference)
                .collect();
            *rows.choose(&mut this.rng).unwrap()
        };
        let is_unknown = |v: &Variable| {
            matches!(
                v.access,
                Access::Output(_) | Access::Derivative(_) | Access::FullOutput(_)
            ) || (matches!(v.access, Access::State(_)) && v.causality == Causality::Output)
        };
        let is_known = |v: &Variable| matches!(v.access, Access::Input(_) | Access::State(_));
        let n_unknown = self.rng.random_range(0..4);
        let n_known = self.rng.random_range(0..3);
        let unknowns: Vec<u32> = (0..n_unknown).map(|_| pick(self, &is_unknown)).collect();
        let knowns: Vec<u32> = (0..n_known).map(|_| pick(self, &is_known)).collect();
        let seed: Vec<f64> = (0..n_known)
            .map(|_| {
                if self.rng.random_range(0..3) == 0 {
                    self.real()
                } else {
                    1.0
                }
            })
            .collect();
        let row = |vr: u32| self.vars.get(vr as usize).filter(|v| v.ty == Type::Real);
        // The full model runs from fmi2ExitInitializationMode until a reset.
        let running_full = m.full && matches!(m.state, StepComplete | Terminated);
        let mut legal = Expect::Ok;
        if !unknowns.iter().all(|&vr| row(vr).is_some_and(is_unknown))
            || !seed.iter().all(|x| x.is_finite())
        {
            legal = Expect::Error;
        }
        for &vr in &knowns {
            match row(vr).map(|v| v.access) {
                Some(Access::Input(_)) => {}
                Some(Access::State(_)) if !running_full => {}
                _ => legal = Expect::Error,
            }
        }
        // In error (a failed step of either model) or after random
        // parameters the instance's model is not followed here.
        if legal == Expect::Ok && (m.tainted || m.state == Error) {
            legal = Expect::Any;
        }
        let null_array = (n_unknown > 0 || n_known > 0) && self.rng.random_range(0..12) == 0;
        if null_array {
            legal = Expect::Error;
        }
        self.note(format!(
            "fmi2GetDirectionalDerivative({unknowns:?}, {knowns:?}, {seed:?}, NULL arrays {null_array}) in {:?}",
            m.state
        ));
        let mut out = vec![f64::NAN; n_unknown];
        let (u_p, k_p) = if null_array {
            (null(), null())
        } else {
            (unknowns.as_ptr(), knowns.as_ptr())
        };
        // SAFETY: arrays of their lengths (or NULL).
        let st = unsafe {
            fmi2GetDirectionalDerivative(
                c,
                u_p,
                n_unknown,
                k_p,
                n_known,
                seed.as_ptr(),
                out.as_mut_ptr(),
            )
        };
        let expect = gate("fmi2GetDirectionalDerivative", legal);
        if st == Fmi2Status::Ok {
            self.tally.directional += 1;
            self.tally.full_directional += usize::from(running_full);
        }
        if st == Fmi2Status::Ok && expect == Expect::Ok && seed.iter().all(|x| x.abs() <= 1e6) {
            check!(
                self,
                out.iter().all(|x| x.is_finite()),
                "fmi2GetDirectionalDerivative wrote {out:?}"
            );
        }
        (st, expect)
    }

    /// Functions this FMU does not provide: fmi2Error in every state.
    fn unsupported(&mut self, c: Fmi2Component) -> (Fmi2Status, Expect) {
        let mut x = [0.0; 8];
        let vrs = [0u32, 1, 2];
        // fmi2GetDirectionalDerivative only where the FMU does not provide it.
        let which = loop {
            let w = self.rng.random_range(0..8);
            if w != 1 || !self.capabilities.directional_derivatives {
                break w;
            }
        };
        self.note(format!("unsupported function #{which}"));
        // SAFETY: every pointer valid for the sizes given (or NULL).
        let st = unsafe {
            match which {
                0 => fmi2CancelStep(c),
                1 => fmi2GetDirectionalDerivative(
                    c,
                    vrs.as_ptr(),
                    1,
                    vrs.as_ptr(),
                    1,
                    x.as_ptr(),
                    x.as_mut_ptr(),
                ),
                2 => fmi2GetRealOutputDerivatives(c, vrs.as_ptr(), 1, [1].as_ptr(), x.as_mut_ptr()),
                3 => fmi2EnterEventMode(c),
                4 => fmi2SetTime(c, 1.0),
                5 => fmi2GetDerivatives(c, x.as_mut_ptr(), 8),
                6 => fmi2SetContinuousStates(c, null(), 8),
                _ => fmi2GetEventIndicators(c, null_mut(), usize::MAX),
            }
        };
        (st, Expect::Error)
    }

    /// A pointer to pass as an fmi2FMUstate: one of ours (mostly), one of
    /// another instance, a stale (freed) one, the decoy, or NULL; and the
    /// model it restores if it is one of ours now.
    ///
    /// The choice depends on the random stream only, never on addresses:
    /// a freed address the allocator has since reused for a live state of
    /// this instance is passed as the decoy instead (both are refused as
    /// not this instance's), so the same seed makes the same calls with the
    /// same answers whatever the allocator does. The label names the
    /// pointer in the call log by number.
    fn state_arg(&mut self, k: usize) -> (Fmi2FmuState, Option<Model>, String) {
        let (p, label) = match self.rng.random_range(0..12) {
            0 => (null_mut(), "NULL".to_string()),
            1 => (self.decoy.as_mut_ptr().cast(), "the decoy".to_string()),
            2 => {
                let j = self.rng.random_range(0..self.fmus.len());
                match self.fmus[j].states.choose(&mut self.rng) {
                    Some(&(p, _, id)) => (p, format!("state #{id} of instance {j}")),
                    None => (null_mut(), "NULL".to_string()),
                }
            }
            3 => match self.fmus[k].freed.choose(&mut self.rng).copied() {
                Some((p, id)) if self.fmus[k].states.iter().any(|s| s.0 == p) => {
                    (self.decoy.as_mut_ptr().cast(), format!("stale state #{id}"))
                }
                Some((p, id)) => (p, format!("stale state #{id}")),
                None => (null_mut(), "NULL".to_string()),
            },
            _ => match self.fmus[k].states.choose(&mut self.rng) {
                Some(&(p, _, id)) => (p, format!("state #{id}")),
                None => (null_mut(), "NULL".to_string()),
            },
        };
        // Ours if it is among the live states of this instance now.
        let model = self.fmus[k]
            .states
            .iter()
            .find(|(q, _, _)| *q == p)
            .map(|(_, m, _)| *m);
        (p, model, label)
    }

    /// A number for a new FMU state.
    fn next_state_id(&mut self) -> usize {
        self.state_ids += 1;
        self.state_ids
    }

    fn fmu_state(&mut self, c: Fmi2Component, k: usize, real_c: bool) -> (Fmi2Status, Expect) {
        let m = self.fmus[k].model;
        match self.rng.random_range(0..8) {
            0..=2 => {
                // Into a fresh slot (mostly), over one of ours, over a
                // foreign one, or a NULL slot pointer.
                let choice = self.rng.random_range(0..10);
                let (mut slot, ours, label) = match choice {
                    0..=5 => (null_mut(), None, "NULL".to_string()),
                    _ => self.state_arg(k),
                };
                let null_slot = self.rng.random_range(0..20) == 0;
                let legal = if null_slot || (!slot.is_null() && ours.is_none()) {
                    Expect::Error
                } else {
                    Expect::Ok
                };
                self.note(format!(
                    "fmi2GetFMUstate(slot {label}, NULL slot {null_slot}) in {:?}",
                    m.state
                ));
                let p = if null_slot {
                    null_mut()
                } else {
                    &mut slot as *mut Fmi2FmuState
                };
                // SAFETY: `p` NULL or a valid slot.
                let st = unsafe { fmi2GetFMUstate(c, p) };
                let expect = if real_c { legal } else { Expect::Error };
                if st == Fmi2Status::Ok && expect == Expect::Ok {
                    let id = self.next_state_id();
                    let f = &mut self.fmus[k];
                    match f.states.iter_mut().find(|(q, _, _)| *q == slot) {
                        Some(entry) => entry.1 = m,
                        None => f.states.push((slot, m, id)),
                    }
                }
                (st, expect)
            }
            3..=5 => {
                let (p, ours, label) = self.state_arg(k);
                self.note(format!(
                    "fmi2SetFMUstate({label}, ours {}) in {:?}",
                    ours.is_some(),
                    m.state
                ));
                // SAFETY: `p` is only compared with the instance's own states.
                let st = unsafe { fmi2SetFMUstate(c, p) };
                // A state saved with the other model is refused.
                let expect = if real_c && ours.is_some_and(|o| o.full == m.full) {
                    Expect::Ok
                } else {
                    Expect::Error
                };
                if st == Fmi2Status::Ok && expect == Expect::Ok {
                    let f = &mut self.fmus[k];
                    f.recovering |= m.state == Error;
                    f.model = ours.unwrap();
                }
                (st, expect)
            }
            _ => {
                let (p, ours, label) = self.state_arg(k);
                let mut slot = p;
                let null_slot = self.rng.random_range(0..10) == 0;
                self.note(format!(
                    "fmi2FreeFMUstate({label}, ours {}, NULL slot {null_slot})",
                    ours.is_some()
                ));
                let arg = if null_slot {
                    null_mut()
                } else {
                    &mut slot as *mut Fmi2FmuState
                };
                // SAFETY: `arg` NULL or a valid slot.
                let st = unsafe { fmi2FreeFMUstate(c, arg) };
                let legal = if null_slot || p.is_null() || ours.is_some() {
                    Expect::Ok
                } else {
                    Expect::Error
                };
                let expect = if real_c { legal } else { Expect::Error };
                if st == Fmi2Status::Ok && ours.is_some() && !null_slot && real_c {
                    check!(self, slot.is_null(), "fmi2FreeFMUstate left the slot set");
                    let f = &mut self.fmus[k];
                    if let Some(i) = f.states.iter().position(|(q, _, _)| *q == p) {
                        let (_, _, id) = f.states.remove(i);
                        if f.freed.len() == STALE_KEPT {
                            f.freed.remove(0);
                        }
                        f.freed.push((p, id));
                    }
                }
                (st, expect)
            }
        }
    }

    fn serialized(&mut self, c: Fmi2Component, k: usize, real_c: bool) -> (Fmi2Status, Expect) {
        if self.rng.random_range(0..2) == 0 {
            // Size and serialize one of ours (or a foreign pointer).
            let (p, ours, label) = self.state_arg(k);
            let mut size = 0usize;
            let null_size = self.rng.random_range(0..20) == 0;
            self.note(format!(
                "fmi2SerializedFMUstateSize({label}, ours {})",
                ours.is_some()
            ));
            let sp = if null_size {
                null_mut()
            } else {
                &mut size as *mut usize
            };
            let before = self.counts(k);
            // SAFETY: `sp` NULL or valid; `p` compared only.
            let st = unsafe { fmi2SerializedFMUstateSize(c, p, sp) };
            let expect = if real_c && ours.is_some() && !null_size {
                Expect::Ok
            } else {
                Expect::Error
            };
            self.judge(k, before, st, expect);
            if st != Fmi2Status::Ok || expect != Expect::Ok {
                return (Fmi2Status::Ok, Expect::Ok);
            }
            let short = self.rng.random_range(0..10) == 0;
            let null_buffer = self.rng.random_range(0..20) == 0;
            let mut buf = vec![0u8; size + 16];
            let n = if short {
                size - 1
            } else {
                size + self.rng.random_range(0..16)
            };
            self.note(format!(
                "fmi2SerializeFMUstate(size {n} of {size}, NULL {null_buffer})"
            ));
            let bp = if null_buffer {
                null_mut()
            } else {
                buf.as_mut_ptr().cast::<Fmi2Byte>()
            };
            // SAFETY: `bp` NULL or valid for n <= size + 16 bytes.
            let st = unsafe { fmi2SerializeFMUstate(c, p, bp, n) };
            let expect = if short || null_buffer {
                Expect::Error
            } else {
                Expect::Ok
            };
            if st == Fmi2Status::Ok && expect == Expect::Ok {
                check!(
                    self,
                    buf[size..].iter().all(|&b| b == 0),
                    "fmi2SerializeFMUstate wrote past its size"
                );
                buf.truncate(size);
                let f = &mut self.fmus[k];
                if f.bytes.len() > 16 {
                    f.bytes.swap_remove(0);
                }
                f.bytes.push((buf, ours.unwrap()));
            }
            return (st, expect);
        }
        // Deserialize: whole, or corrupted; ours or another instance's.
        let j = self.rng.random_range(0..self.fmus.len());
        let Some((bytes, model)) = self.fmus[j].bytes.choose(&mut self.rng).cloned() else {
            self.note("fmi2DeSerializeFMUstate(garbage)".into());
            let junk: Vec<u8> = (0..self.rng.random_range(0..64))
                .map(|_| self.rng.random())
                .collect();
            let mut slot = null_mut();
            // SAFETY: `junk` valid for its length.
            let st =
                unsafe { fmi2DeSerializeFMUstate(c, junk.as_ptr().cast(), junk.len(), &mut slot) };
            return (st, Expect::Error);
        };
        let mut data = bytes.clone();
        let how = self.rng.random_range(0..6);
        let intact = match how {
            0 => {
                let n = self.rng.random_range(0..data.len());
                data.truncate(n);
                false
            }
            1 => {
                let bit = self.rng.random_range(0..data.len() * 8);
                data[bit / 8] ^= 1 << (bit % 8);
                false
            }
            2 => {
                data.extend((0..self.rng.random_range(1..9)).map(|_| self.rng.random::<u8>()));
                false
            }
            _ => true,
        };
        let null_slot = self.rng.random_range(0..20) == 0;
        self.note(format!(
            "fmi2DeSerializeFMUstate({} bytes of {}, corruption {how}, from instance {j} of {k}, NULL slot {null_slot})",
            data.len(),
            bytes.len()
        ));
        let mut slot = null_mut();
        let sp = if null_slot {
            null_mut()
        } else {
            &mut slot as *mut Fmi2FmuState
        };
        // SAFETY: `data` valid for its length; `sp` NULL or valid.
        let st = unsafe { fmi2DeSerializeFMUstate(c, data.as_ptr().cast(), data.len(), sp) };
        let expect = if real_c && intact && !null_slot {
            Expect::Ok
        } else {
            Expect::Error
        };
        if !intact && real_c && st == Fmi2Status::Error {
            self.tally.corrupted_states_refused += 1;
        }
        if st == Fmi2Status::Ok && expect == Expect::Ok {
            let id = self.next_state_id();
            self.fmus[k].states.push((slot, model, id));
        }
        (st, expect)
    }

    /// A call a well-behaved master would make next (so the random calls
    /// meet every state, not only the error state): the life cycle, steps
    /// with inputs, and the documented ways out of the error state.
    fn guided(&mut self, k: usize) {
        self.genuine = true;
        let c = self.fmus[k].c;
        let before = self.counts(k);
        let m = self.fmus[k].model;
        let pick = self.rng.random_range(0..10);
        let (status, expect) = match m.state {
            Instantiated if self.fmus[k].runs_full && !m.full => {
                self.note("guided fmi2SetString(model = full)".into());
                let full = CString::new("full").unwrap();
                let p = full.as_ptr();
                let vr = self.vars.iter().position(|v| v.name == "model").unwrap() as u32;
                // SAFETY: arrays of 1.
                let st = unsafe { fmi2SetString(c, &vr, 1, &p) };
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.full = true;
                }
                (st, Expect::Ok)
            }
            Instantiated if pick == 0 => {
                let stop = m.time + [0.5, 10.0][self.rng.random_range(0..2)];
                self.note(format!(
                    "guided fmi2SetupExperiment(1e-6, {}, {stop})",
                    m.time
                ));
                // SAFETY: a genuine component and plain values.
                let st =
                    unsafe { fmi2SetupExperiment(c, FMI2_TRUE, 1e-6, m.time, FMI2_TRUE, stop) };
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.stop = Some(stop);
                }
                (st, Expect::Ok)
            }
            Instantiated => {
                self.note("guided fmi2EnterInitializationMode".into());
                // SAFETY: as above.
                let st = unsafe { fmi2EnterInitializationMode(c) };
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.state = Init;
                }
                (st, Expect::Ok)
            }
            Init => {
                self.note("guided fmi2ExitInitializationMode".into());
                // SAFETY: as above.
                let st = unsafe { fmi2ExitInitializationMode(c) };
                if st == Fmi2Status::Ok {
                    self.fmus[k].model.state = StepComplete;
                }
                (st, if m.tainted { Expect::Any } else { Expect::Ok })
            }
            StepComplete if pick < 3 => {
                let u = [
                    self.rng.random_range(-2.5..2.5),
                    self.rng.random_range(-2.5..2.5),
                ];
                self.note(format!("guided fmi2SetReal(Um, Ut = {u:?})"));
                // SAFETY: arrays of 2.
                let st = unsafe { fmi2SetReal(c, [0u32, 1].as_ptr(), 2, u.as_ptr()) };
                (st, Expect::Ok)
            }
            StepComplete => {
                let h = [0.005, 0.01, 0.02][self.rng.random_range(0..3)];
                let stop = m.stop.unwrap_or(f64::INFINITY);
                if m.time + h > stop + 1e-9 * stop.abs().max(1.0) {
                    self.note("guided fmi2Terminate at the stop time".into());
                    // SAFETY: as above.
                    let st = unsafe { fmi2Terminate(c) };
                    if st == Fmi2Status::Ok {
                        self.fmus[k].model.state = Terminated;
                    }
                    (st, Expect::Ok)
                } else {
                    self.note(format!("guided fmi2DoStep({}, {h})", m.time));
                    // SAFETY: as above.
                    let st = unsafe { fmi2DoStep(c, m.time, h, FMI2_FALSE) };
                    if st == Fmi2Status::Ok {
                        self.tally.steps += 1;
                        self.tally.full_steps += usize::from(m.full);
                        let f = &mut self.fmus[k];
                        f.model.time = m.time + h;
                        if f.recovering {
                            f.recovering = false;
                            self.tally.recoveries += 1;
                        }
                    }
                    let uncertain = m.tainted || far(m.time);
                    (st, if uncertain { Expect::Any } else { Expect::Ok })
                }
            }
            Error => {
                // fmi2SetFMUstate to a saved state that is not in error, if
                // there is one (half of the time), else fmi2Reset.
                let earlier = self.fmus[k]
                    .states
                    .iter()
                    .filter(|(_, s, _)| s.state != Error && s.full == m.full)
                    .copied()
                    .collect::<Vec<_>>();
                match earlier.choose(&mut self.rng) {
                    Some(&(p, saved, id)) if pick < 5 => {
                        self.note(format!(
                            "guided fmi2SetFMUstate(state #{id}) to leave the error state"
                        ));
                        // SAFETY: one of the instance's states.
                        let st = unsafe { fmi2SetFMUstate(c, p) };
                        if st == Fmi2Status::Ok {
                            let f = &mut self.fmus[k];
                            f.model = saved;
                            f.recovering = true;
                        }
                        (st, Expect::Ok)
                    }
                    _ => {
                        self.note("guided fmi2Reset to leave the error state".into());
                        // SAFETY: as above.
                        let st = unsafe { fmi2Reset(c) };
                        if st == Fmi2Status::Ok {
                            let f = &mut self.fmus[k];
                            f.model = Model::new();
                            f.recovering = true;
                        }
                        (st, Expect::Ok)
                    }
                }
            }
            Terminated => {
                self.note("guided fmi2Reset after fmi2Terminate".into());
                // SAFETY: as above.
                let st = unsafe { fmi2Reset(c) };
                if st == Fmi2Status::Ok {
                    self.fmus[k].model = Model::new();
                }
                (st, Expect::Ok)
            }
        };
        self.judge(k, before, status, expect);
    }

    fn run(&mut self, calls: usize) {
        while self.tally.calls < calls {
            if self.fmus.is_empty() || (self.fmus.len() < 4 && self.rng.random_range(0..200) == 0) {
                self.instantiate();
                continue;
            }
            let k = self.rng.random_range(0..self.fmus.len());
            match self.rng.random_range(0..1000) {
                0 => self.free(k),
                1 => {
                    // Calls with a NULL component to functions outside the
                    // guard's body too.
                    self.note("fmi2FreeInstance(NULL), version, platform".into());
                    // SAFETY: NULL is allowed and ignored.
                    unsafe { fmi2FreeInstance(null_mut()) };
                    // SAFETY: static strings.
                    let v = unsafe { CStr::from_ptr(fmi2GetVersion()) };
                    check!(self, v.to_bytes() == b"2.0", "fmi2GetVersion");
                }
                2..=599 => self.guided(k),
                _ => self.call(k),
            }
        }
        while !self.fmus.is_empty() {
            self.free(0);
        }
    }
}

#[test]
fn random_call_sequences_never_crash_and_answer_as_the_standard_says() {
    let seed = std::env::var("TRMS_HOSTILE_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5452_4d53);
    let calls = std::env::var("TRMS_HOSTILE_CALLS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(240_000);
    let started = std::time::Instant::now();
    let mut campaign = Campaign::new(seed);
    campaign.run(calls);
    let t = &campaign.tally;
    println!("slowest call: {:?}", campaign.slowest);
    println!(
        "hostile callers, seed {seed}: {} calls in {:.1} s: {} fmi2Error, {} fmi2Warning, {} steps ({} of the full model), {} directional derivatives ({} of the full model), {} instances ({} refused), {} freed while stepping, {} corrupted states refused, {} recoveries after an error",
        t.calls,
        started.elapsed().as_secs_f64(),
        t.errors,
        t.warnings,
        t.steps,
        t.full_steps,
        t.directional,
        t.full_directional,
        t.instantiations,
        t.refused_instantiations,
        t.frees_while_stepping,
        t.corrupted_states_refused,
        t.recoveries
    );
    // The campaign reached what it is meant to exercise.
    assert!(t.calls >= calls);
    let scale = calls / 10_000;
    assert!(t.steps >= 100 * scale, "{t:?}");
    assert!(t.full_steps >= 10 * scale, "{t:?}");
    assert!(
        t.directional >= scale && t.full_directional * 10 >= scale,
        "{t:?}"
    );
    assert!(t.recoveries >= scale, "{t:?}");
    assert!(t.corrupted_states_refused >= scale, "{t:?}");
    assert!(
        t.frees_while_stepping >= 1 && t.refused_instantiations >= 1,
        "{t:?}"
    );
}

/// The campaign is reproducible from its seed: two runs of one seed, on
/// two threads at once (so the allocator hands out different addresses
/// for instances and FMU states), make the same calls, naming the same
/// FMU states, and get the same statuses.
#[test]
fn one_seed_makes_the_same_calls_with_the_same_statuses() {
    let seed = std::env::var("TRMS_HOSTILE_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5452_4d53);
    let calls = 40_000;
    let run = move || {
        let mut campaign = Campaign::new(seed);
        campaign.trace = Some(Vec::new());
        campaign.run(calls);
        campaign.trace.unwrap_or_default()
    };
    let first = std::thread::spawn(run);
    let second = std::thread::spawn(run);
    let (a, b) = (first.join().unwrap(), second.join().unwrap());
    if let Some(i) = (0..a.len().min(b.len())).find(|&i| a[i] != b[i]) {
        panic!(
            "seed {seed}: call {i} differs between two runs:\n  {}\n  {}",
            a[i], b[i]
        );
    }
    assert_eq!(
        a.len(),
        b.len(),
        "seed {seed}: the runs made different numbers of calls"
    );
    assert!(a.len() >= calls, "{} calls logged", a.len());
    // The log records statuses, and FMU states by number (never an address).
    assert!(a.iter().filter(|c| c.ends_with("-> fmi2Error")).count() > calls / 100);
    assert!(a.iter().any(|c| c.contains("stale state #")));
    assert!(
        !a.iter().any(|c| c.contains("0x")),
        "an address in the call log"
    );
}

/// The same hostile caller against the PID model (TRMS_PID.fmu: the same
/// binary, chosen by its GUID): random call sequences over its C API with
/// random arguments, each answer checked against a model of the standard's
/// state machine ([`allowed`]) and of the PID's own rules, written here
/// from its model description's declarations: every variable a Real;
/// inputs settable with any finite value; the tunable parameters with
/// Kp, Ki, Kd >= 0, Tf, Tt, u_max > 0 and u0 finite; outputs and locals
/// never settable; no input derivatives, no directional derivatives, no
/// Model Exchange (every such call fmi2Error with a reason); fmi2DoStep
/// refused for a non-finite or non-positive step, one that does not move
/// the time, a wrong communication point or one past the stop time. A
/// value set above 1e150 in magnitude "taints" the instance (the terms may
/// overflow: DoStep, ExitInitializationMode and Get may then answer OK or
/// Error, with a logged reason) until fmi2Reset; so does one below 1e-150
/// (a tracking time of 1e-309 s makes the anti-windup term infinite).
mod pid_campaign {
    use super::*;
    use trms::fmi2::pid::variables::{guid as pid_guid, table as pid_table, Access, Field};

    struct Pid {
        c: Fmi2Component,
        log: Box<Log>,
        model: Model,
        states: Vec<(Fmi2FmuState, Model)>,
        bytes: Vec<(Vec<u8>, Model)>,
        recovering: bool,
    }

    pub struct PidCampaign {
        rng: ChaCha8Rng,
        seed: u64,
        fmus: Vec<Pid>,
        vars: Vec<trms::fmi2::pid::variables::Variable>,
        guid: CString,
        history: VecDeque<String>,
        pub tally: Tally,
        decoy: Box<[u64; 64]>,
    }

    impl PidCampaign {
        pub fn new(seed: u64) -> PidCampaign {
            PidCampaign {
                rng: ChaCha8Rng::seed_from_u64(seed),
                seed,
                fmus: Vec::new(),
                vars: pid_table(),
                guid: CString::new(pid_guid()).unwrap(),
                history: VecDeque::new(),
                tally: Tally::default(),
                decoy: Box::new([0; 64]),
            }
        }

        fn fail(&self, what: &str) -> ! {
            let last: Vec<&str> = self.history.iter().map(String::as_str).collect();
            panic!(
                "PID hostile-caller property failed at call {} with TRMS_HOSTILE_SEED={}: {what}\nlast calls (oldest first):\n  {}",
                self.tally.calls,
                self.seed,
                last.join("\n  ")
            );
        }

        fn note(&mut self, what: String) {
            if self.history.len() == 24 {
                self.history.pop_front();
            }
            self.history.push_back(what);
            self.tally.calls += 1;
        }

        fn instantiate(&mut self) {
            let log = Box::<Log>::default();
            let functions = Fmi2CallbackFunctions {
                logger: Some(c_logger()),
                allocate_memory: None,
                free_memory: None,
                step_finished: None,
                component_environment: &*log as *const Log as *mut c_void,
            };
            let name = CString::new("pid").unwrap();
            let me = self.rng.random_range(0..20) == 0;
            let kind = if me {
                fmi2_type::MODEL_EXCHANGE
            } else {
                fmi2_type::CO_SIMULATION
            };
            self.note(format!("fmi2Instantiate(TRMS_PID, kind {kind})"));
            self.tally.instantiations += 1;
            // SAFETY: every pointer valid during the call.
            let c = unsafe {
                fmi2Instantiate(
                    name.as_ptr(),
                    kind,
                    self.guid.as_ptr(),
                    null(),
                    &functions,
                    FMI2_FALSE,
                    FMI2_FALSE,
                )
            };
            if me {
                self.tally.refused_instantiations += 1;
                check!(self, c.is_null(), "a Model-Exchange TRMS_PID instance");
                check!(
                    self,
                    log.errors.load(Ordering::Relaxed) == 1,
                    "the refusal was not logged"
                );
                return;
            }
            check!(
                self,
                !c.is_null(),
                "fmi2Instantiate(TRMS_PID) returned NULL"
            );
            self.fmus.push(Pid {
                c,
                log,
                model: Model::new(),
                states: Vec::new(),
                bytes: Vec::new(),
                recovering: false,
            });
        }

        fn free(&mut self, k: usize) {
            let f = self.fmus.swap_remove(k);
            self.note(format!("fmi2FreeInstance (in {:?})", f.model.state));
            if f.model.state == StepComplete {
                self.tally.frees_while_stepping += 1;
            }
            // SAFETY: the instance's own component, not used afterwards.
            unsafe { fmi2FreeInstance(f.c) };
        }

        /// A random value: mostly ordinary, sometimes non-finite, huge,
        /// negative or zero.
        fn value(&mut self) -> f64 {
            match self.rng.random_range(0..40) {
                0 => f64::NAN,
                1 => f64::INFINITY,
                2 => -f64::INFINITY,
                3 => 1e308 * if self.rng.random() { 1.0 } else { -1.0 },
                4 => 0.0,
                5 => -self.rng.random_range(0.0..10.0),
                6 => f64::MIN_POSITIVE / 4.0,
                _ => self.rng.random_range(-3.0..10.0),
            }
        }

        /// What setting `vr` to `x` gives (None: unknown reference).
        fn expect_set(&self, vr: u32, x: f64) -> (Expect, bool) {
            let Some(v) = self.vars.get(vr as usize) else {
                return (Expect::Error, false);
            };
            if !x.is_finite() {
                return (Expect::Error, false);
            }
            let ok = match v.access {
                Access::Input(_) | Access::Gain(_, Field::U0) => true,
                Access::Gain(_, Field::Kp | Field::Ki | Field::Kd) => x >= 0.0,
                Access::Gain(_, Field::Tf | Field::Tt) | Access::Limit => x > 0.0,
                Access::Command(_) | Access::Integral(_) | Access::Derivative(_) => false,
            };
            if ok {
                // Huge values, and tiny ones (a tracking time of 1e-309 s
                // divides), may overflow the terms later.
                (
                    Expect::Ok,
                    x.abs() > 1e150 || (x != 0.0 && x.abs() < 1e-150),
                )
            } else {
                (Expect::Error, false)
            }
        }

        fn judge(&mut self, k: usize, errors_before: usize, status: Fmi2Status, expect: Expect) {
            let f = &self.fmus[k];
            check!(
                self,
                expect.admits(status),
                "{} returned {}, expected {expect:?} (instance in {:?}; last message: {})",
                self.history.back().unwrap(),
                status.name(),
                f.model.state,
                f.log.last.lock().map(|m| m.clone()).unwrap_or_default()
            );
            check!(
                self,
                !f.log.bad.load(Ordering::Relaxed) && !f.log.panicked.load(Ordering::Relaxed),
                "a log message broke the rules or reported a caught panic"
            );
            if status == Fmi2Status::Error {
                check!(
                    self,
                    f.log.errors.load(Ordering::Relaxed) > errors_before,
                    "an fmi2Error without a logged reason"
                );
                self.tally.errors += 1;
                let f = &mut self.fmus[k];
                f.model.state = Error;
                f.recovering = false;
            }
        }

        fn call(&mut self, k: usize) {
            let c = self.fmus[k].c;
            let m = self.fmus[k].model;
            let before = self.fmus[k].log.errors.load(Ordering::Relaxed);
            let any = |e: Expect| if m.tainted { Expect::Any } else { e };
            let gate = |f: &str, e: Expect| {
                if allowed(f, m.state) {
                    e
                } else {
                    Expect::Error
                }
            };
            let (status, expect) = match self.rng.random_range(0..16) {
                0 => {
                    let stop = self.rng.random_range(0..3) == 0;
                    let (start, stop_t) = (0.0, if stop { 0.5 } else { 0.0 });
                    self.note(format!("fmi2SetupExperiment(0, stop {stop})"));
                    // SAFETY: the instance's component.
                    let s = unsafe {
                        fmi2SetupExperiment(c, FMI2_FALSE, 0.0, start, stop as i32, stop_t)
                    };
                    let e = gate("fmi2SetupExperiment", Expect::Ok);
                    if s == Fmi2Status::Ok {
                        let f = &mut self.fmus[k].model;
                        f.time = start;
                        f.stop = stop.then_some(stop_t);
                    }
                    (s, e)
                }
                1 => {
                    self.note("fmi2EnterInitializationMode".into());
                    // SAFETY: as above.
                    let s = unsafe { fmi2EnterInitializationMode(c) };
                    if s == Fmi2Status::Ok {
                        self.fmus[k].model.state = Init;
                    }
                    (s, gate("fmi2EnterInitializationMode", Expect::Ok))
                }
                2 => {
                    self.note("fmi2ExitInitializationMode".into());
                    // SAFETY: as above.
                    let s = unsafe { fmi2ExitInitializationMode(c) };
                    if s == Fmi2Status::Ok {
                        self.fmus[k].model.state = StepComplete;
                    }
                    (s, gate("fmi2ExitInitializationMode", any(Expect::Ok)))
                }
                3..=5 => {
                    let h = match self.rng.random_range(0..12) {
                        0 => f64::NAN,
                        1 => 0.0,
                        2 => -0.01,
                        3 => f64::INFINITY,
                        4 => 1e-300,
                        5 => self.rng.random_range(1e-6..1.0),
                        _ => 0.01,
                    };
                    let t = match self.rng.random_range(0..15) {
                        0 => m.time + 1.0,
                        1 => f64::NAN,
                        _ => m.time,
                    };
                    self.note(format!("fmi2DoStep({t}, {h:e})"));
                    // SAFETY: as above.
                    let s = unsafe { fmi2DoStep(c, t, h, FMI2_TRUE) };
                    let tol = 1e-9 * m.time.abs().max(1.0);
                    let legal = h.is_finite()
                        && h > 0.0
                        && m.time + h > m.time
                        && (t - m.time).abs() <= tol
                        && m.stop
                            .is_none_or(|stop| m.time + h <= stop + 1e-9 * stop.abs().max(1.0));
                    let e = gate(
                        "fmi2DoStep",
                        if legal {
                            any(Expect::Ok)
                        } else {
                            Expect::Error
                        },
                    );
                    if s == Fmi2Status::Ok {
                        self.tally.steps += 1;
                        let f = &mut self.fmus[k];
                        f.model.time = m.time + h;
                        if f.recovering {
                            self.tally.recoveries += 1;
                            f.recovering = false;
                        }
                    }
                    (s, e)
                }
                6 => {
                    self.note("fmi2Terminate".into());
                    // SAFETY: as above.
                    let s = unsafe { fmi2Terminate(c) };
                    if s == Fmi2Status::Ok {
                        self.fmus[k].model.state = Terminated;
                    }
                    (s, gate("fmi2Terminate", Expect::Ok))
                }
                7 => {
                    self.note("fmi2Reset".into());
                    // SAFETY: as above.
                    let s = unsafe { fmi2Reset(c) };
                    if s == Fmi2Status::Ok {
                        let f = &mut self.fmus[k];
                        f.recovering = f.model.state == Error;
                        f.model = Model::new();
                    }
                    (s, Expect::Ok)
                }
                8 | 9 => {
                    let n = self.rng.random_range(0..4);
                    let vrs: Vec<u32> = (0..n)
                        .map(|_| self.rng.random_range(0..self.vars.len() as u32 + 2))
                        .collect();
                    let xs: Vec<f64> = (0..n).map(|_| self.value()).collect();
                    let mut e = Expect::Ok;
                    let mut taint = false;
                    for (&vr, &x) in vrs.iter().zip(&xs) {
                        let (one, t) = self.expect_set(vr, x);
                        e = e.then(one);
                        taint |= t && e == Expect::Ok;
                        if e == Expect::Error {
                            break;
                        }
                    }
                    self.note(format!("fmi2SetReal({vrs:?}, {xs:?})"));
                    // SAFETY: arrays of n elements.
                    let s = unsafe { fmi2SetReal(c, vrs.as_ptr(), n, xs.as_ptr()) };
                    if s == Fmi2Status::Ok && taint {
                        self.fmus[k].model.tainted = true;
                    }
                    (s, gate("fmi2SetReal", e))
                }
                10 => {
                    let n = self.rng.random_range(0..4);
                    let vrs: Vec<u32> = (0..n)
                        .map(|_| self.rng.random_range(0..self.vars.len() as u32 + 2))
                        .collect();
                    let mut out = vec![f64::NAN; n];
                    self.note(format!("fmi2GetReal({vrs:?})"));
                    // SAFETY: arrays of n elements.
                    let s = unsafe { fmi2GetReal(c, vrs.as_ptr(), n, out.as_mut_ptr()) };
                    let known = vrs.iter().all(|&v| (v as usize) < self.vars.len());
                    if s == Fmi2Status::Ok && !m.tainted {
                        check!(
                            self,
                            out.iter().all(|x| x.is_finite()),
                            "fmi2GetReal read {out:?}"
                        );
                    }
                    let e = if known {
                        any(Expect::Ok)
                    } else {
                        Expect::Error
                    };
                    (s, gate("fmi2GetReal", e))
                }
                11 => {
                    let vr = [0u32];
                    let (order, x) = ([1], [1.0]);
                    self.note(
                        "fmi2SetRealInputDerivatives / GetDirectionalDerivative / ME / Boolean"
                            .into(),
                    );
                    let which = self.rng.random_range(0..4);
                    // SAFETY: valid arrays of one element.
                    let s = unsafe {
                        match which {
                            0 => fmi2SetRealInputDerivatives(
                                c,
                                vr.as_ptr(),
                                1,
                                order.as_ptr(),
                                x.as_ptr(),
                            ),
                            1 => {
                                let mut d = [0.0];
                                fmi2GetDirectionalDerivative(
                                    c,
                                    vr.as_ptr(),
                                    1,
                                    vr.as_ptr(),
                                    1,
                                    x.as_ptr(),
                                    d.as_mut_ptr(),
                                )
                            }
                            2 => fmi2EnterEventMode(c),
                            _ => {
                                let b = [FMI2_TRUE];
                                fmi2SetBoolean(c, vr.as_ptr(), 1, b.as_ptr())
                            }
                        }
                    };
                    (s, Expect::Error)
                }
                12 => {
                    let mut t = f64::NAN;
                    self.note("fmi2GetRealStatus(fmi2LastSuccessfulTime)".into());
                    // SAFETY: a valid output.
                    let s = unsafe {
                        fmi2GetRealStatus(c, fmi2_status_kind::LAST_SUCCESSFUL_TIME, &mut t)
                    };
                    if s == Fmi2Status::Ok {
                        check!(
                            self,
                            t.to_bits() == m.time.to_bits(),
                            "fmi2LastSuccessfulTime {t} is not the model's {}",
                            m.time
                        );
                    }
                    (s, gate("fmi2GetRealStatus", Expect::Ok))
                }
                13 => {
                    let mut state: Fmi2FmuState = null_mut();
                    self.note("fmi2GetFMUstate".into());
                    // SAFETY: a valid slot.
                    let s = unsafe { fmi2GetFMUstate(c, &mut state) };
                    if s == Fmi2Status::Ok {
                        self.fmus[k].states.push((state, m));
                    }
                    (s, Expect::Ok)
                }
                14 => self.restore(k, c, m),
                _ => self.bytes(k, c, m),
            };
            self.judge(k, before, status, expect);
        }

        /// fmi2SetFMUstate to a state of this instance (or the decoy).
        fn restore(&mut self, k: usize, c: Fmi2Component, m: Model) -> (Fmi2Status, Expect) {
            let f = &self.fmus[k];
            if f.states.is_empty() || self.rng.random_range(0..10) == 0 {
                self.note("fmi2SetFMUstate(decoy)".into());
                let _ = m;
                // SAFETY: the decoy is never dereferenced (not one of ours).
                let s = unsafe { fmi2SetFMUstate(c, self.decoy.as_mut_ptr().cast()) };
                return (s, Expect::Error);
            }
            let j = self.rng.random_range(0..f.states.len());
            let (p, saved) = f.states[j];
            if self.rng.random_range(0..4) == 0 {
                self.note("fmi2FreeFMUstate".into());
                let mut q = p;
                // SAFETY: one of this instance's states, freed once.
                let s = unsafe { fmi2FreeFMUstate(c, &mut q) };
                self.fmus[k].states.swap_remove(j);
                return (s, Expect::Ok);
            }
            self.note(format!("fmi2SetFMUstate (saved in {:?})", saved.state));
            // SAFETY: one of this instance's states.
            let s = unsafe { fmi2SetFMUstate(c, p) };
            if s == Fmi2Status::Ok {
                let f = &mut self.fmus[k];
                f.recovering = m.state == Error && saved.state != Error;
                f.model = saved;
            }
            (s, Expect::Ok)
        }

        /// Serializes a state, or deserializes bytes (whole, truncated,
        /// extended, or with one bit flipped) and restores them.
        fn bytes(&mut self, k: usize, c: Fmi2Component, m: Model) -> (Fmi2Status, Expect) {
            let f = &self.fmus[k];
            if !f.states.is_empty() && (f.bytes.is_empty() || self.rng.random()) {
                let (p, saved) = f.states[self.rng.random_range(0..f.states.len())];
                self.note("fmi2SerializedFMUstateSize + fmi2SerializeFMUstate".into());
                let mut size = 0usize;
                // SAFETY: a state of this instance, a valid size slot.
                let s = unsafe { fmi2SerializedFMUstateSize(c, p, &mut size) };
                if s != Fmi2Status::Ok {
                    return (s, Expect::Ok);
                }
                let mut buf = vec![0u8; size];
                // SAFETY: `size` writable bytes.
                let s = unsafe { fmi2SerializeFMUstate(c, p, buf.as_mut_ptr().cast(), size) };
                if s == Fmi2Status::Ok {
                    self.fmus[k].bytes.push((buf, saved));
                }
                return (s, Expect::Ok);
            }
            let Some((data, saved)) = f.bytes.last().cloned() else {
                self.note("fmi2DeSerializeFMUstate(empty)".into());
                let mut state: Fmi2FmuState = null_mut();
                // SAFETY: a NULL buffer of size 0 is refused by name.
                let s = unsafe { fmi2DeSerializeFMUstate(c, null(), 0, &mut state) };
                return (s, Expect::Error);
            };
            let mut bad = data.clone();
            let how = self.rng.random_range(0..4);
            match how {
                0 => bad.truncate(self.rng.random_range(0..data.len())),
                1 => bad.push(0),
                2 => {
                    let bit = self.rng.random_range(0..8 * data.len());
                    bad[bit / 8] ^= 1 << (bit % 8);
                }
                _ => {}
            }
            let whole = how == 3;
            self.note(format!("fmi2DeSerializeFMUstate (whole: {whole})"));
            let mut state: Fmi2FmuState = null_mut();
            // SAFETY: `bad.len()` readable bytes, a valid slot.
            let s =
                unsafe { fmi2DeSerializeFMUstate(c, bad.as_ptr().cast(), bad.len(), &mut state) };
            if !whole {
                if s == Fmi2Status::Error {
                    self.tally.corrupted_states_refused += 1;
                }
                return (s, Expect::Error);
            }
            if s == Fmi2Status::Ok {
                self.fmus[k].states.push((state, saved));
            }
            let _ = m;
            (s, Expect::Ok)
        }

        pub fn run(&mut self, calls: usize) {
            while self.tally.calls < calls {
                if self.fmus.is_empty()
                    || (self.fmus.len() < 3 && self.rng.random_range(0..300) == 0)
                {
                    self.instantiate();
                    continue;
                }
                let k = self.rng.random_range(0..self.fmus.len());
                match self.rng.random_range(0..500) {
                    0 => self.free(k),
                    1 => {
                        self.note("fmi2DoStep(NULL)".into());
                        // SAFETY: NULL is refused.
                        let s = unsafe { fmi2DoStep(null_mut(), 0.0, 0.01, FMI2_TRUE) };
                        check!(self, s == Fmi2Status::Error, "NULL component");
                    }
                    2..=200 => self.guided(k),
                    _ => self.call(k),
                }
            }
            while !self.fmus.is_empty() {
                self.free(0);
            }
        }

        /// Moves an instance along the life cycle (so that steps happen):
        /// out of the error state by a reset, into stepComplete, a step.
        fn guided(&mut self, k: usize) {
            let c = self.fmus[k].c;
            let m = self.fmus[k].model;
            let before = self.fmus[k].log.errors.load(Ordering::Relaxed);
            let (s, e) = match m.state {
                Error | Terminated => {
                    self.note("guided fmi2Reset".into());
                    // SAFETY: the instance's component.
                    let s = unsafe { fmi2Reset(c) };
                    if s == Fmi2Status::Ok {
                        let f = &mut self.fmus[k];
                        f.recovering = m.state == Error;
                        f.model = Model::new();
                    }
                    (s, Expect::Ok)
                }
                Instantiated => {
                    self.note("guided fmi2EnterInitializationMode".into());
                    // SAFETY: as above.
                    let s = unsafe { fmi2EnterInitializationMode(c) };
                    if s == Fmi2Status::Ok {
                        self.fmus[k].model.state = Init;
                    }
                    (s, Expect::Ok)
                }
                Init => {
                    self.note("guided fmi2ExitInitializationMode".into());
                    // SAFETY: as above.
                    let s = unsafe { fmi2ExitInitializationMode(c) };
                    if s == Fmi2Status::Ok {
                        self.fmus[k].model.state = StepComplete;
                    }
                    (s, if m.tainted { Expect::Any } else { Expect::Ok })
                }
                StepComplete => {
                    let h = 0.01;
                    let legal = m.stop.is_none_or(|stop| m.time + h <= stop + 1e-9);
                    self.note(format!("guided fmi2DoStep({}, {h})", m.time));
                    // SAFETY: as above.
                    let s = unsafe { fmi2DoStep(c, m.time, h, FMI2_TRUE) };
                    if s == Fmi2Status::Ok {
                        self.tally.steps += 1;
                        let f = &mut self.fmus[k];
                        f.model.time = m.time + h;
                        if f.recovering {
                            self.tally.recoveries += 1;
                            f.recovering = false;
                        }
                    }
                    let e = match (legal, m.tainted) {
                        (false, _) => Expect::Error,
                        (true, true) => Expect::Any,
                        (true, false) => Expect::Ok,
                    };
                    (s, e)
                }
            };
            self.judge(k, before, s, e);
        }
    }
}

#[test]
fn random_call_sequences_on_the_pid_model_answer_as_the_standard_says() {
    let seed = std::env::var("TRMS_HOSTILE_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5049_4400);
    let calls = std::env::var("TRMS_HOSTILE_PID_CALLS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    let started = std::time::Instant::now();
    let mut campaign = pid_campaign::PidCampaign::new(seed);
    campaign.run(calls);
    let t = &campaign.tally;
    println!(
        "hostile callers on TRMS_PID, seed {seed}: {} calls in {:.1} s: {} fmi2Error, {} steps, {} instances ({} refused), {} freed while stepping, {} corrupted states refused, {} recoveries",
        t.calls,
        started.elapsed().as_secs_f64(),
        t.errors,
        t.steps,
        t.instantiations,
        t.refused_instantiations,
        t.frees_while_stepping,
        t.corrupted_states_refused,
        t.recoveries
    );
    let scale = calls / 10_000;
    assert!(t.steps >= 100 * scale, "{t:?}");
    assert!(t.recoveries >= scale, "{t:?}");
    assert!(t.corrupted_states_refused >= scale, "{t:?}");
    assert!(
        t.refused_instantiations >= 1 && t.frees_while_stepping >= 1,
        "{t:?}"
    );
}
