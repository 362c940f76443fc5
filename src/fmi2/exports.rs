//! The exported C functions of FMI 2.0 (section 2.1 common, 3.2 Model
//! Exchange, 4.2 Co-Simulation), unprefixed, as `binaries/linux64/TRMS.so`
//! must export them. One binary serves both interfaces and two models:
//! fmi2Instantiate's fmuGUID chooses the model (the TRMS plant, or its PID
//! controller when the binary is packaged as `TRMS_PID.so`; see
//! [`super::model`]), its fmuType the instance's state machine, and every
//! function's mask names the interfaces it belongs to (see
//! [`super::instance`]).
//!
//! Every function: catches panics (none crosses the boundary); refuses a
//! NULL or foreign component pointer (fmi2Error; a magic number in the
//! component catches stale pointers on a best-effort basis); checks every
//! other pointer and array length; checks that the call is allowed in the
//! instance's state (a mask per function, as section 4.2.4's table); and
//! logs the reason of every error through the importer's logger.
//!
//! fmi2Boolean arguments follow C: 0 is false, anything else true.

#![allow(non_snake_case)]

use std::borrow::Cow;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::config::Config;
use crate::variables::model_description::guid;
use crate::variables::{Type, Value};

use super::error::FmuError;
use super::fmu_state::FmuStateError;
use super::instance::Instance;
use super::logging::{Category, Logger};
use super::machine::{mask, Interface, Mask, Standard};
use super::model::Model;
use super::pid::Pid;
use super::trms::Trms;
use super::types::*;

const COMPONENT_MAGIC: u64 = 0x5452_4d53_464d_4932; // "TRMSFMI2"

/// What an fmi2Component points to: an instance of one of the models.
#[repr(C)]
struct Component {
    magic: u64,
    instance: Models,
}

/// The instance of one of the binary's models (chosen by the GUID). The
/// component is allocated once per instance, so the PID's variant being
/// smaller costs nothing worth a box (and a pointer chase on every call).
#[allow(clippy::large_enum_variant)]
enum Models {
    /// The TRMS plant.
    Trms(Instance<Trms>),
    /// Its PID controller.
    Pid(Instance<Pid>),
}

/// The component behind `c`, if it is one of ours.
///
/// # Safety
/// `c` is NULL or was returned by fmi2Instantiate (a stale or foreign
/// pointer is caught by the magic number only as far as reading it is
/// possible).
unsafe fn component<'a>(c: Fmi2Component) -> Option<&'a mut Component> {
    let p = c.cast::<Component>();
    if p.is_null() || !p.is_aligned() {
        return None;
    }
    // SAFETY: per the function's contract.
    let comp = unsafe { &mut *p };
    (comp.magic == COMPONENT_MAGIC).then_some(comp)
}

/// The text of a caught panic's payload (for the logged error).
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `body` on `instance` if the call is allowed in its state (mask
/// `allowed`); an error is logged and moves the instance to the error
/// state; a panic is caught and becomes an error.
fn guard<M: Model>(
    instance: &mut Instance<M>,
    function: &'static str,
    allowed: Mask,
    body: impl FnOnce(&mut Instance<M>) -> Result<Fmi2Status, FmuError>,
) -> Fmi2Status {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if !instance.allows(allowed) {
            instance.check_state(function, allowed)?;
        }
        body(instance)
    }));
    let error = match result {
        Ok(Ok(status)) => return status,
        Ok(Err(e)) => e,
        Err(payload) => FmuError::Panic(panic_message(&*payload)),
    };
    // Logging itself cannot panic (its C strings are built without
    // failure); the catch is for the importer's callback unwinding.
    let _ = catch_unwind(AssertUnwindSafe(|| instance.fail(function, &error)));
    Fmi2Status::Error
}

/// `guard!(c, function, mask, |inst| body)`: [`guard`] on the instance
/// behind the fmi2Component `c`, whichever model it is (the body is
/// compiled once per model, so every call is dispatched statically);
/// fmi2Error for a NULL or foreign `c`. Used inside an `unsafe` block
/// whose SAFETY comment states the caller's contract (`c` from
/// fmi2Instantiate, the pointers the body reads valid).
macro_rules! guard {
    ($c:expr, $function:expr, $allowed:expr, |$inst:pat_param| $body:expr $(,)?) => {
        match component($c) {
            None => Fmi2Status::Error,
            Some(comp) => match &mut comp.instance {
                Models::Trms(i) => guard(i, $function, $allowed, |$inst| $body),
                Models::Pid(i) => guard(i, $function, $allowed, |$inst| $body),
            },
        }
    };
}

/// An input array: empty for n = 0, else checked non-NULL, aligned and of
/// a length that can describe memory.
///
/// # Safety
/// A non-NULL `p` points to `n` valid elements (the caller's contract).
pub(crate) unsafe fn slice<'a, T>(
    p: *const T,
    n: usize,
    name: &'static str,
) -> Result<&'a [T], FmuError> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(FmuError::NullArgument(name));
    }
    if !p.is_aligned() || n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(FmuError::BadLength(name));
    }
    // SAFETY: checked non-NULL and aligned; valid per the contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// An output array, as [`slice`].
///
/// # Safety
/// As [`slice`], writable.
pub(crate) unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    name: &'static str,
) -> Result<&'a mut [T], FmuError> {
    if n == 0 {
        return Ok(&mut []);
    }
    // SAFETY: same checks as `slice`.
    unsafe { slice(p.cast_const(), n, name)? };
    // SAFETY: checked by `slice`; writable per the contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A single output pointer, checked non-NULL.
///
/// # Safety
/// A non-NULL `p` is valid for writes.
pub(crate) unsafe fn out<'a, T>(p: *mut T, name: &'static str) -> Result<&'a mut T, FmuError> {
    // SAFETY: per the contract, after the NULL check of `slice_mut`.
    Ok(unsafe { &mut slice_mut(p, 1, name)?[0] })
}

/// A C string argument as UTF-8 text (lossy), or None if NULL.
///
/// # Safety
/// A non-NULL `s` is NUL-terminated.
pub(crate) unsafe fn text(s: Fmi2String) -> Option<String> {
    // SAFETY: per the contract.
    (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
}

// ---------------------------------------------------------------------
// Inquire platform and version (section 2.1.4)
// ---------------------------------------------------------------------

/// fmi2GetTypesPlatform: "default".
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> Fmi2String {
    TYPES_PLATFORM.as_ptr()
}

/// fmi2GetVersion: "2.0".
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> Fmi2String {
    VERSION.as_ptr()
}

/// fmi2SetDebugLogging (section 2.1.5): see [`Logger::set_debug_logging`].
///
/// # Safety
/// FMI 2.0 calling contract: `c` from fmi2Instantiate, `categories` an
/// array of `n` C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: the caller's contract, forwarded.
    unsafe {
        guard!(c, "fmi2SetDebugLogging", mask::ANY, |inst| {
            let pointers = slice(categories, n, "categories")?;
            let mut names = Vec::with_capacity(n);
            for &p in pointers {
                names.push(text(p).ok_or(FmuError::NullArgument("categories[i]"))?);
            }
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            inst.logger
                .set_debug_logging(logging_on != FMI2_FALSE, &names)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

// ---------------------------------------------------------------------
// Creation and destruction (section 2.1.5)
// ---------------------------------------------------------------------

/// The directory of a `fmuResourceLocation` URI: `file:///abs/path`,
/// `file://localhost/abs/path`, `file:/abs/path` (percent-escapes
/// decoded), or a plain absolute path, which some importers pass.
pub fn resource_directory(uri: &str) -> Result<PathBuf, String> {
    let path = if let Some(rest) = uri.strip_prefix("file://") {
        let rest = rest.strip_prefix("localhost").unwrap_or(rest);
        if !rest.starts_with('/') {
            return Err(format!(
                "resource location '{uri}': only local file URIs are supported"
            ));
        }
        rest
    } else if let Some(rest) = uri.strip_prefix("file:") {
        rest
    } else if uri.starts_with('/') {
        uri
    } else {
        return Err(format!(
            "resource location '{uri}' is no file URI (file:///absolute/path)"
        ));
    };
    let bytes = path.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        if bytes[k] == b'%' {
            let hex = bytes
                .get(k + 1..k + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            let byte = hex.and_then(|h| u8::from_str_radix(h, 16).ok());
            let Some(byte) = byte else {
                return Err(format!(
                    "resource location '{uri}': bad percent-escape at byte {k}"
                ));
            };
            decoded.push(byte);
            k += 3;
        } else {
            decoded.push(bytes[k]);
            k += 1;
        }
    }
    let text = String::from_utf8(decoded)
        .map_err(|_| format!("resource location '{uri}' is not UTF-8 once decoded"))?;
    Ok(PathBuf::from(text))
}

/// The defaults of a new instance: `<resources>/config.toml` if present.
fn resource_config(location: Option<&str>, logger: &Logger) -> Result<Config, FmuError> {
    let Some(location) = location else {
        logger.info(
            Category::Events,
            "no fmuResourceLocation: default parameters",
        );
        return Ok(Config::default());
    };
    let dir = resource_directory(location).map_err(FmuError::InvalidArgument)?;
    config_in_directory(Some(dir), logger)
}

/// The defaults of a new instance from a resources directory (fmi3's
/// resourcePath is one): `config.toml` there if present, else (also with
/// no directory) the default parameters.
pub(crate) fn config_in_directory(
    dir: Option<PathBuf>,
    logger: &Logger,
) -> Result<Config, FmuError> {
    let Some(dir) = dir else {
        logger.info(Category::Events, "no resource path: default parameters");
        return Ok(Config::default());
    };
    let file = dir.join("config.toml");
    if !file.is_file() {
        logger.info(
            Category::Events,
            &format!("no {}: default parameters", file.display()),
        );
        return Ok(Config::default());
    }
    let config = Config::load(&file)?;
    logger.info(
        Category::Events,
        &format!("parameters from {}", file.display()),
    );
    Ok(config)
}

/// fmi2Instantiate (section 2.1.5): checks the name, the type
/// (Model Exchange or Co-Simulation), the GUID and the callbacks, reads the resources'
/// configuration; NULL (with a logged reason) on any refusal.
///
/// # Safety
/// FMI 2.0 calling contract: strings NUL-terminated or NULL, `functions`
/// NULL or valid during the call.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(|| {
        if functions.is_null() || !functions.is_aligned() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL and valid during the call (contract); copied.
        let callbacks = unsafe { *functions };
        // SAFETY: the strings per the contract.
        let (name, given_guid, location) = unsafe {
            (
                text(instance_name),
                text(fmu_guid),
                text(fmu_resource_location),
            )
        };
        let logger = Logger::new(
            callbacks.logger,
            callbacks.component_environment,
            name.as_deref().unwrap_or("TRMS"),
            logging_on != FMI2_FALSE,
        );
        let refuse = |why: String| {
            logger.error(&format!("fmi2Instantiate: {why}"));
            std::ptr::null_mut()
        };
        match name.as_deref() {
            None => return refuse("instanceName is NULL".into()),
            Some("") => return refuse("instanceName is empty".into()),
            Some(_) => {}
        }
        let interface = match fmu_type {
            fmi2_type::CO_SIMULATION => Interface::CoSimulation,
            fmi2_type::MODEL_EXCHANGE => Interface::ModelExchange,
            other => {
                return refuse(format!(
                    "fmuType {other} is neither fmi2ModelExchange nor fmi2CoSimulation"
                ))
            }
        };
        // The GUID chooses the model: this binary is TRMS.so and, renamed,
        // TRMS_PID.so (one library, two model descriptions).
        let (trms, pid) = (guid(), super::pid::variables::guid());
        let instance = match given_guid {
            None => return refuse("fmuGUID is NULL".into()),
            Some(g) if g == trms => {
                let config = match resource_config(location.as_deref(), &logger) {
                    Ok(c) => c,
                    Err(e) => return refuse(e.to_string()),
                };
                logger.info(Category::Events, "fmi2Instantiate: instantiated (TRMS)");
                Models::Trms(Instance::new(
                    logger,
                    interface,
                    Standard::Fmi2,
                    Trms::new(config, interface),
                ))
            }
            Some(g) if g == pid => {
                if interface != Interface::CoSimulation {
                    return refuse(format!(
                        "fmuType {fmu_type}: the TRMS_PID model has no Model-Exchange interface (Co-Simulation only)"
                    ));
                }
                logger.info(Category::Events, "fmi2Instantiate: instantiated (TRMS_PID)");
                Models::Pid(Instance::new(
                    logger,
                    Interface::CoSimulation,
                    Standard::Fmi2,
                    Pid::default(),
                ))
            }
            Some(g) => {
                return refuse(format!(
                    "fmuGUID '{g}' is neither the GUID of TRMS ('{trms}') nor of TRMS_PID ('{pid}')"
                ))
            }
        };
        let component = Box::new(Component {
            magic: COMPONENT_MAGIC,
            instance,
        });
        Box::into_raw(component).cast::<c_void>()
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// fmi2FreeInstance: frees the instance and every FMU state it handed out.
///
/// # Safety
/// `c` from fmi2Instantiate, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    // SAFETY: per the contract.
    if let Some(comp) = unsafe { component(c) } {
        comp.magic = 0;
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: `c` came from Box::into_raw in fmi2Instantiate and is
            // freed once (its magic is cleared above).
            drop(unsafe { Box::from_raw(c.cast::<Component>()) });
        }));
    }
}

// ---------------------------------------------------------------------
// Initialization, termination, reset (section 2.1.6)
// ---------------------------------------------------------------------

/// fmi2SetupExperiment: tolerance (if defined, in [1e-12, 1e-2]), start
/// and stop time.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: Fmi2Real,
    start_time: Fmi2Real,
    stop_time_defined: Fmi2Boolean,
    stop_time: Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SetupExperiment", mask::INSTANTIATED, |inst| {
            inst.setup_experiment(
                (tolerance_defined != FMI2_FALSE).then_some(tolerance),
                start_time,
                (stop_time_defined != FMI2_FALSE).then_some(stop_time),
            )
        })
    }
}

/// fmi2EnterInitializationMode.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2EnterInitializationMode", mask::INSTANTIATED, |m| {
            m.enter_initialization_mode()
        })
    }
}

/// fmi2ExitInitializationMode: builds the simulation.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2ExitInitializationMode", mask::INITIALIZATION, |m| {
            m.exit_initialization_mode()
        })
    }
}

/// fmi2Terminate.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { guard!(c, "fmi2Terminate", mask::TERMINATE, |m| m.terminate()) }
}

/// fmi2Reset: back to instantiated with the instance's defaults.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { guard!(c, "fmi2Reset", mask::ANY, |m| m.reset()) }
}

// ---------------------------------------------------------------------
// Getting and setting variable values (section 2.1.7)
// ---------------------------------------------------------------------

unsafe fn get<T>(
    c: Fmi2Component,
    function: &'static str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    ty: Type,
    convert: impl Fn(Value) -> T,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, function, mask::GET, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            inst.get(vrs, ty, &mut |k, v| out[k] = convert(v))?;
            Ok(Fmi2Status::Ok)
        })
    }
}

unsafe fn set<T: Copy>(
    c: Fmi2Component,
    function: &'static str,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const T,
    ty: Type,
    convert: impl Fn(T) -> Value,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, function, mask::SET, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            inst.set(function, vrs, ty, &mut values.iter().map(|&v| convert(v)))
        })
    }
}

fn as_boolean(v: Value) -> Fmi2Boolean {
    match v {
        Value::Boolean(b) => Fmi2Boolean::from(b),
        // As above: a Boolean row gives a Boolean.
        Value::Real(x) => Fmi2Boolean::from(x != 0.0),
        Value::String(_) => FMI2_FALSE,
    }
}

/// fmi2GetReal.
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetReal", mask::GET, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            inst.get_reals(vrs, out)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2GetInteger (this FMU has no Integer variable).
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: forwarded contract. No row has type Integer, so any vr fails
    // before a value is converted.
    unsafe { get(c, "fmi2GetInteger", vr, nvr, value, Type::Integer, |_| 0) }
}

/// fmi2GetBoolean.
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        get(
            c,
            "fmi2GetBoolean",
            vr,
            nvr,
            value,
            Type::Boolean,
            as_boolean,
        )
    }
}

/// fmi2GetString (the String variable is `model`): the pointers handed
/// out are static C strings, valid for ever.
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: forwarded contract. A String row gives a borrowed static
    // (`ModelKind::c_name`), so the pointer outlives the call.
    unsafe {
        get(
            c,
            "fmi2GetString",
            vr,
            nvr,
            value,
            Type::String,
            |v| match v {
                Value::String(Cow::Borrowed(s)) => s.as_ptr(),
                _ => std::ptr::null(),
            },
        )
    }
}

/// fmi2SetReal.
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SetReal", mask::SET, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            inst.set_reals("fmi2SetReal", vrs, values)
        })
    }
}

/// fmi2SetInteger (this FMU has no Integer variable).
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: forwarded contract; no row has type Integer.
    unsafe {
        set(c, "fmi2SetInteger", vr, nvr, value, Type::Integer, |x| {
            Value::Real(f64::from(x))
        })
    }
}

/// fmi2SetBoolean.
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        set(c, "fmi2SetBoolean", vr, nvr, value, Type::Boolean, |b| {
            Value::Boolean(b != FMI2_FALSE)
        })
    }
}

/// fmi2SetString (the String variable is `model`): each string is
/// copied during the call; a NULL string reads as empty (and is refused
/// as no model's name).
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements, each a NUL-terminated
/// string or NULL.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: forwarded contract; non-NULL strings are NUL-terminated.
    unsafe {
        set(c, "fmi2SetString", vr, nvr, value, Type::String, |p| {
            Value::String(Cow::Owned(if p.is_null() {
                CString::default()
            } else {
                CStr::from_ptr(p).to_owned()
            }))
        })
    }
}

// ---------------------------------------------------------------------
// FMU state (section 2.1.8)
// ---------------------------------------------------------------------

/// fmi2GetFMUstate: a copy of the instance's state; reuses `*state` if it
/// is one of this instance's.
///
/// # Safety
/// FMI 2.0 contract: `state` valid for reads and writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetFMUstate", mask::ANY, |inst| {
            inst.get_fmu_state(out(state, "FMUstate")?)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2SetFMUstate: restores a state this instance saved.
///
/// # Safety
/// `c` from fmi2Instantiate (`state` is never dereferenced unless it is
/// one of this instance's).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SetFMUstate", mask::ANY, |inst| {
            if state.is_null() {
                return Err(FmuError::NullArgument("FMUstate"));
            }
            inst.set_fmu_state(state)
        })
    }
}

/// fmi2FreeFMUstate: NULL (or `*state` NULL) is a no-op; `*state` is set
/// to NULL.
///
/// # Safety
/// FMI 2.0 contract: `state` NULL or valid for reads and writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2FreeFMUstate", mask::ANY, |inst| {
            if state.is_null() || (*state).is_null() {
                return Ok(Fmi2Status::Ok);
            }
            let p = *state;
            if !inst.free_fmu_state(p) {
                return Err(FmuStateError::Foreign(p as usize).into());
            }
            *state = std::ptr::null_mut();
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2SerializedFMUstateSize.
///
/// # Safety
/// FMI 2.0 contract: `size` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SerializedFMUstateSize", mask::ANY, |inst| {
            let size = out(size, "size")?;
            *size = inst.serialize_fmu_state(state)?.len();
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2SerializeFMUstate: writes the bytes (`size` must be at least
/// fmi2SerializedFMUstateSize's answer).
///
/// # Safety
/// FMI 2.0 contract: `bytes` valid for `size` writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SerializeFMUstate", mask::ANY, |inst| {
            let data = inst.serialize_fmu_state(state)?;
            if bytes.is_null() {
                return Err(FmuError::NullArgument("serializedState"));
            }
            if size < data.len() {
                return Err(FmuError::InvalidArgument(format!(
                    "size {size} is too small: the state needs {} bytes (fmi2SerializedFMUstateSize)",
                    data.len()
                )));
            }
            let target = slice_mut(bytes.cast::<u8>(), data.len(), "serializedState")?;
            target.copy_from_slice(&data);
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2DeSerializeFMUstate: checks the bytes and returns a new state.
///
/// # Safety
/// FMI 2.0 contract: `bytes` valid for `size` reads, `state` for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    bytes: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2DeSerializeFMUstate", mask::ANY, |inst| {
            let slot = out(state, "FMUstate")?;
            if bytes.is_null() {
                return Err(FmuError::NullArgument("serializedState"));
            }
            let data = slice(bytes.cast::<u8>(), size, "serializedState")?;
            *slot = inst.deserialize_fmu_state(data)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2GetDirectionalDerivative (section 2.1.9): see
/// [`Instance::directional_derivative`]. Both interfaces.
///
/// # Safety
/// FMI 2.0 contract: arrays of `n_unknown` and `n_known` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    v_unknown_ref: *const Fmi2ValueReference,
    n_unknown: usize,
    v_known_ref: *const Fmi2ValueReference,
    n_known: usize,
    dv_known: *const Fmi2Real,
    dv_unknown: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(
            c,
            "fmi2GetDirectionalDerivative",
            mask::DIRECTIONAL,
            |inst| {
                let unknowns = slice(v_unknown_ref, n_unknown, "vUnknown_ref")?;
                let knowns = slice(v_known_ref, n_known, "vKnown_ref")?;
                let seed = slice(dv_known, n_known, "dvKnown")?;
                let out = slice_mut(dv_unknown, n_unknown, "dvUnknown")?;
                inst.model
                    .directional_derivative(unknowns, knowns, seed, out)?;
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

// ---------------------------------------------------------------------
// Co-Simulation (section 4.2)
// ---------------------------------------------------------------------

/// fmi2SetRealInputDerivatives: order 1 for Um and Ut (a ramp over the
/// coming step).
///
/// # Safety
/// FMI 2.0 contract: arrays of `nvr` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    order: *const Fmi2Integer,
    value: *const Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(
            c,
            "fmi2SetRealInputDerivatives",
            mask::SET_INPUT_DERIVATIVES,
            |inst| {
                let vrs = slice(vr, nvr, "vr")?;
                let orders = slice(order, nvr, "order")?;
                let values = slice(value, nvr, "value")?;
                inst.model.set_input_derivatives(vrs, orders, values)?;
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

/// fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const Fmi2Integer,
    _value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(
            c,
            "fmi2GetRealOutputDerivatives",
            mask::GET_OUTPUT_DERIVATIVES,
            |_| Err(FmuError::Unsupported("maxOutputDerivativeOrder is 0")),
        )
    }
}

/// fmi2DoStep (section 4.2.2): see [`Instance::do_step`].
/// `noSetFMUStatePriorToCurrentPoint` is ignored (saved states stay valid).
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: Fmi2Real,
    communication_step_size: Fmi2Real,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2DoStep", mask::STEP_COMPLETE, |inst| {
            inst.do_step(current_communication_point, communication_step_size)
        })
    }
}

/// fmi2CancelStep: the FMU is never in stepInProgress.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2CancelStep", mask::CANCEL, |_| {
            Err(FmuError::InvalidArgument(
                "not in stepInProgress: fmi2DoStep is synchronous, there is no step to cancel"
                    .into(),
            ))
        })
    }
}

const PENDING_ONLY: &str =
    "this status is defined only after fmi2DoStep returned fmi2Pending, which this FMU never does";

/// fmi2GetStatus: only defined after fmi2Pending (never returned).
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetStatus", mask::STATUS, |_| {
            Err(match kind {
                fmi2_status_kind::DO_STEP_STATUS | fmi2_status_kind::PENDING_STATUS => {
                    FmuError::InvalidArgument(PENDING_ONLY.into())
                }
                k => FmuError::InvalidArgument(format!(
                    "status kind {k} is not one of fmi2GetStatus"
                )),
            })
        })
    }
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime.
///
/// # Safety
/// FMI 2.0 contract: `value` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetRealStatus", mask::STATUS, |inst| {
            if kind != fmi2_status_kind::LAST_SUCCESSFUL_TIME {
                return Err(FmuError::InvalidArgument(format!(
                    "status kind {kind} is not one of fmi2GetRealStatus (fmi2LastSuccessfulTime)"
                )));
            }
            *out(value, "value")? = inst.last_successful_time();
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2GetIntegerStatus: no status kind is of type Integer.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut Fmi2Integer,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetIntegerStatus", mask::STATUS, |_| {
            Err(FmuError::InvalidArgument(format!(
                "status kind {kind}: FMI 2.0 defines no Integer status"
            )))
        })
    }
}

/// fmi2GetBooleanStatus: fmi2Terminated (always false: the model never
/// ends the simulation itself).
///
/// # Safety
/// FMI 2.0 contract: `value` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetBooleanStatus", mask::STATUS, |_| {
            if kind != fmi2_status_kind::TERMINATED {
                return Err(FmuError::InvalidArgument(format!(
                    "status kind {kind} is not one of fmi2GetBooleanStatus (fmi2Terminated)"
                )));
            }
            *out(value, "value")? = FMI2_FALSE;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2GetStringStatus: only fmi2PendingStatus, only after fmi2Pending.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut Fmi2String,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetStringStatus", mask::STATUS, |_| {
            Err(FmuError::InvalidArgument(
                if kind == fmi2_status_kind::PENDING_STATUS {
                    PENDING_ONLY.into()
                } else {
                    format!(
                        "status kind {kind} is not one of fmi2GetStringStatus (fmi2PendingStatus)"
                    )
                },
            ))
        })
    }
}

// ---------------------------------------------------------------------
// Model Exchange (section 3.2)
// ---------------------------------------------------------------------

/// fmi2EnterEventMode.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2EnterEventMode", mask::EVENT_OR_CONTINUOUS, |m| {
            m.enter_event_mode()
        })
    }
}

/// fmi2NewDiscreteStates: the model has no events; the event info says
/// that nothing needs an update and no time event is defined.
///
/// # Safety
/// FMI 2.0 contract: `event_info` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: Fmi2Component,
    event_info: *mut Fmi2EventInfo,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2NewDiscreteStates", mask::EVENT, |inst| {
            let slot = out(event_info, "fmi2EventInfo")?;
            let info = inst.new_discrete_states();
            let b = |x: bool| if x { FMI2_TRUE } else { FMI2_FALSE };
            *slot = Fmi2EventInfo {
                new_discrete_states_needed: b(info.new_discrete_states_needed),
                terminate_simulation: b(info.terminate_simulation),
                nominals_of_continuous_states_changed: b(info.nominals_changed),
                values_of_continuous_states_changed: b(info.values_changed),
                next_event_time_defined: b(info.next_event_time.is_some()),
                next_event_time: info.next_event_time.unwrap_or(0.0),
            };
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2EnterContinuousTimeMode.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2EnterContinuousTimeMode", mask::EVENT, |m| {
            m.enter_continuous_time_mode()
        })
    }
}

/// fmi2CompletedIntegratorStep: never asks for event mode or termination.
///
/// # Safety
/// FMI 2.0 contract: both flags valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: Fmi2Component,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
    enter_event_mode: *mut Fmi2Boolean,
    terminate_simulation: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2CompletedIntegratorStep", mask::CONTINUOUS, |inst| {
            let enter = out(enter_event_mode, "enterEventMode")?;
            let terminate = out(terminate_simulation, "terminateSimulation")?;
            let (e, t) = inst.completed_integrator_step();
            *enter = Fmi2Boolean::from(e);
            *terminate = Fmi2Boolean::from(t);
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2SetTime.
///
/// # Safety
/// `c` from fmi2Instantiate.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: Fmi2Component, time: Fmi2Real) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SetTime", mask::EVENT_OR_CONTINUOUS, |inst| {
            inst.model.set_time(time)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2SetContinuousStates: all eight states, finite, or nothing.
///
/// # Safety
/// FMI 2.0 contract: `x` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: Fmi2Component,
    x: *const Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2SetContinuousStates", mask::CONTINUOUS, |inst| {
            if x.is_null() {
                return Err(FmuError::NullArgument("x"));
            }
            inst.model.set_continuous_states(slice(x, nx, "x")?)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// An ME output array of `n` elements that must not be NULL (even for
/// a wrong `n`, which the instance then refuses by name).
///
/// # Safety
/// As [`slice_mut`].
unsafe fn states_out<'a>(
    p: *mut Fmi2Real,
    n: usize,
    name: &'static str,
) -> Result<&'a mut [f64], FmuError> {
    if p.is_null() {
        return Err(FmuError::NullArgument(name));
    }
    // SAFETY: per the contract.
    unsafe { slice_mut(p, n, name) }
}

/// fmi2GetDerivatives.
///
/// # Safety
/// FMI 2.0 contract: `derivatives` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: Fmi2Component,
    derivatives: *mut Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetDerivatives", mask::GET_DERIVATIVES, |inst| {
            inst.model
                .get_derivatives(states_out(derivatives, nx, "derivatives")?)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2GetEventIndicators: the model has none (ni must be 0).
///
/// # Safety
/// `c` from fmi2Instantiate (`event_indicators` is never written).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: Fmi2Component,
    _event_indicators: *mut Fmi2Real,
    ni: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetEventIndicators", mask::GET_STATES, |inst| {
            inst.check_event_indicators(ni)
        })
    }
}

/// fmi2GetContinuousStates.
///
/// # Safety
/// FMI 2.0 contract: `x` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: Fmi2Component,
    x: *mut Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(c, "fmi2GetContinuousStates", mask::GET_STATES, |inst| {
            inst.model.get_continuous_states(states_out(x, nx, "x")?)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi2GetNominalsOfContinuousStates: the `nominal` attributes of the
/// model description.
///
/// # Safety
/// FMI 2.0 contract: `x_nominal` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: Fmi2Component,
    x_nominal: *mut Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard!(
            c,
            "fmi2GetNominalsOfContinuousStates",
            mask::NOMINALS,
            |inst| {
                inst.model
                    .get_nominals(states_out(x_nominal, nx, "x_nominal")?)?;
                Ok(Fmi2Status::Ok)
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::resource_directory;
    use std::path::PathBuf;

    #[test]
    fn resource_uris() {
        let p = |s: &str| resource_directory(s);
        assert_eq!(
            p("file:///tmp/a%20b/resources"),
            Ok(PathBuf::from("/tmp/a b/resources"))
        );
        assert_eq!(p("file://localhost/tmp/r"), Ok(PathBuf::from("/tmp/r")));
        assert_eq!(p("file:/tmp/r/"), Ok(PathBuf::from("/tmp/r/")));
        assert_eq!(p("/tmp/r"), Ok(PathBuf::from("/tmp/r")));
        assert!(p("http://example.com/r").is_err());
        assert!(p("file://server/share").is_err());
        assert!(p("file:///tmp/%zz").is_err());
        assert!(p("file:///tmp/%2").is_err());
    }
}
