//! The exported C functions of FMI 3.0 (section 2.3, common functions;
//! 3.2, Model Exchange; 4.2, Co-Simulation; the Scheduled-Execution
//! instantiation refused), as `binaries/x86_64-linux/TRMS.so` must export
//! them: every function of `fmi3Functions.h`. They are a second face of
//! the instance the fmi2 functions drive ([`Instance`] of the TRMS model,
//! [`Trms`]): the same plant, simulation, variable table (the same value
//! references), settability rule, FMU states and directional derivatives.
//!
//! Every function: catches panics (none crosses the boundary); refuses a
//! NULL or foreign instance pointer (fmi3Error; a magic number, another
//! than the fmi2 component's, catches stale pointers and fmi2 components
//! on a best-effort basis); checks every other pointer and array length
//! (nValues must equal nValueReferences: every variable is a scalar);
//! checks that the call is allowed in the instance's state (a mask per
//! function, [`super::mask`]); and logs the reason of every error through
//! the importer's logMessage callback.
//!
//! Types: the table's Real rows are Float64, its Boolean rows Boolean and
//! `model` a String; the getters and setters of the other types (Float32,
//! the integers, Binary, Clock) refuse every value reference with that
//! reason, as do the clock functions (no clocks).

#![allow(non_snake_case)]

use std::borrow::Cow;
use std::ffi::CString;
use std::os::raw::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::fmi2::error::FmuError;
use crate::fmi2::exports::{config_in_directory, out, panic_message, slice, slice_mut, text};
use crate::fmi2::instance::Instance;
use crate::fmi2::logging::{Category, Logger};
use crate::fmi2::machine::{Interface, MachineState, Mask, Standard};
use crate::fmi2::model::Model;
use crate::fmi2::state_calls;
use crate::fmi2::trms::Trms;
use crate::fmi2::types::Fmi2Status;
use crate::variables::model_description::guid;
use crate::variables::{Type, Value, TIME_VALUE_REFERENCE};

use super::mask;
use super::types::*;

const INSTANCE_MAGIC: u64 = 0x5452_4d53_464d_4933; // "TRMSFMI3"

/// What an fmi3Instance points to.
#[repr(C)]
struct Component {
    magic: u64,
    instance: Instance<Trms>,
}

/// The component behind `c`, if it is one of ours.
///
/// # Safety
/// `c` is NULL or was returned by fmi3Instantiate* (a stale or foreign
/// pointer is caught by the magic number only as far as reading it is
/// possible).
unsafe fn component<'a>(c: Fmi3Instance) -> Option<&'a mut Component> {
    let p = c.cast::<Component>();
    if p.is_null() || !p.is_aligned() {
        return None;
    }
    // SAFETY: per the function's contract.
    let comp = unsafe { &mut *p };
    (comp.magic == INSTANCE_MAGIC).then_some(comp)
}

/// Runs `body` on the instance behind `c` if the call is allowed in its
/// state; an error is logged and moves the instance to the error state.
///
/// # Safety
/// As [`component`].
unsafe fn guard(
    c: Fmi3Instance,
    function: &'static str,
    allowed: Mask,
    body: impl FnOnce(&mut Instance<Trms>) -> Result<Fmi2Status, FmuError>,
) -> Fmi3Status {
    // SAFETY: per the function's contract.
    let Some(comp) = (unsafe { component(c) }) else {
        return Fmi3Status::Error;
    };
    let instance = &mut comp.instance;
    let result = catch_unwind(AssertUnwindSafe(|| {
        if !instance.allows(allowed) {
            instance.check_state(function, allowed)?;
        }
        body(instance)
    }));
    let error = match result {
        Ok(Ok(status)) => return Fmi3Status::from(status),
        Ok(Err(e)) => e,
        Err(payload) => FmuError::Panic(panic_message(&*payload)),
    };
    // The catch is for the importer's callback unwinding.
    let _ = catch_unwind(AssertUnwindSafe(|| instance.fail(function, &error)));
    Fmi3Status::Error
}

/// Refuses an nValues other than nValueReferences (every variable of this
/// FMU is a scalar).
fn check_values(n_value_references: usize, n_values: usize) -> Result<(), FmuError> {
    if n_values != n_value_references {
        return Err(FmuError::InvalidArgument(format!(
            "nValues = {n_values} is refused: every variable of this FMU is a scalar, so it must equal nValueReferences = {n_value_references}"
        )));
    }
    Ok(())
}

/// Refuses a Get of a row that is no structural parameter in
/// (Re)Configuration Mode, where only those have values (FMI 3.0 section
/// 2.3.1: the model's structure is being changed).
fn check_gettable(inst: &Instance<Trms>, vrs: &[u32]) -> Result<(), FmuError> {
    if !matches!(
        inst.machine(),
        MachineState::ConfigurationMode | MachineState::ReconfigurationMode
    ) {
        return Ok(());
    }
    let rows = inst.model.variables();
    match vrs
        .iter()
        .filter_map(|&vr| rows.get(vr as usize))
        .find(|v| !v.is_structural())
    {
        Some(v) => Err(FmuError::InvalidArgument(format!(
            "'{}' cannot be read in {}: only structural parameters can be read there",
            v.name,
            inst.state_name()
        ))),
        None => Ok(()),
    }
}

/// A getter or setter of a type no row has: the state is checked, then
/// the first value reference refused with that reason (an empty call
/// succeeds).
///
/// # Safety
/// FMI 3.0 contract: `vr` an array of `nvr` elements.
unsafe fn no_rows(
    c: Fmi3Instance,
    function: &'static str,
    allowed: Mask,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    ty: &'static str,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, function, allowed, |_| {
            match slice(vr, nvr, "valueReferences")?.first() {
                Some(&vr) => Err(FmuError::UnknownValueReference { vr, ty }),
                None => Ok(Fmi2Status::Ok),
            }
        })
    }
}

// ---------------------------------------------------------------------
// Version, logging, instantiation (section 2.3.1)
// ---------------------------------------------------------------------

/// fmi3GetVersion: "3.0".
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const std::os::raw::c_char {
    VERSION.as_ptr()
}

/// fmi3SetDebugLogging: see [`Logger::set_debug_logging`].
///
/// # Safety
/// FMI 3.0 contract: `categories` an array of `n` C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetDebugLogging", mask::ANY, |inst| {
            let pointers = slice(categories, n, "categories")?;
            let mut names = Vec::with_capacity(n);
            for &p in pointers {
                names.push(text(p).ok_or(FmuError::NullArgument("categories[i]"))?);
            }
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            inst.logger.set_debug_logging(logging_on, &names)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// The arguments every fmi3Instantiate* shares, and the reason to refuse
/// the instance found in its own ones.
struct Request {
    function: &'static str,
    interface: Interface,
    instance_name: Fmi3String,
    token: Fmi3String,
    resource_path: Fmi3String,
    logging_on: bool,
    environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    refusal: Option<String>,
}

/// The checks of every fmi3Instantiate*: the name, the instantiation
/// token (the model's GUID: the FMI 3.0 and 2.0 descriptions are written
/// from one variable table, so they name one interface), the resources'
/// configuration. A Co-Simulation or Model-Exchange instance on success;
/// NULL, with the reason logged, otherwise.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL.
unsafe fn instantiate(request: Request) -> Fmi3Instance {
    let Request {
        function,
        interface,
        instance_name,
        token,
        resource_path,
        logging_on,
        environment,
        log_message,
        refusal,
    } = request;
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the strings per the contract.
        let (name, token, path) =
            unsafe { (text(instance_name), text(token), text(resource_path)) };
        let logger = Logger::fmi3(
            log_message,
            environment,
            name.as_deref().unwrap_or("TRMS"),
            logging_on,
        );
        let refuse = |why: String| {
            logger.error(&format!("{function}: {why}"));
            std::ptr::null_mut()
        };
        if let Some(why) = refusal {
            return refuse(why);
        }
        match name.as_deref() {
            None => return refuse("instanceName is NULL".into()),
            Some("") => return refuse("instanceName is empty".into()),
            Some(_) => {}
        }
        let ours = guid();
        match token {
            None => return refuse("instantiationToken is NULL".into()),
            Some(t) if t != ours => {
                return refuse(format!(
                    "instantiationToken '{t}' is not the one of TRMS ('{ours}')"
                ))
            }
            Some(_) => {}
        }
        let config = match config_in_directory(path.map(PathBuf::from), &logger) {
            Ok(c) => c,
            Err(e) => return refuse(e.to_string()),
        };
        logger.info(
            Category::Events,
            &format!("{function}: instantiated (TRMS, {})", interface.name()),
        );
        let component = Box::new(Component {
            magic: INSTANCE_MAGIC,
            instance: Instance::new(
                logger,
                interface,
                Standard::Fmi3,
                Trms::new(config, interface),
            ),
        });
        Box::into_raw(component).cast::<c_void>()
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// fmi3InstantiateModelExchange.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
) -> Fmi3Instance {
    // SAFETY: forwarded contract.
    unsafe {
        instantiate(Request {
            function: "fmi3InstantiateModelExchange",
            interface: Interface::ModelExchange,
            instance_name,
            token: instantiation_token,
            resource_path,
            logging_on,
            environment: instance_environment,
            log_message,
            refusal: None,
        })
    }
}

/// fmi3InstantiateCoSimulation: refuses eventModeUsed (the description
/// declares hasEventMode false) and required intermediate variables (no
/// intermediate update); earlyReturnAllowed is accepted and never used.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: usize,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    _intermediate_update: Option<Fmi3IntermediateUpdateCallback>,
) -> Fmi3Instance {
    let refusal = if event_mode_used {
        Some("eventModeUsed is refused: this FMU's Co-Simulation has no Event Mode (hasEventMode is false); instantiate with eventModeUsed = false".to_string())
    } else if n_required_intermediate_variables != 0 {
        Some(format!(
            "{n_required_intermediate_variables} required intermediate variables are refused: this FMU provides no intermediate update"
        ))
    } else {
        None
    };
    // SAFETY: forwarded contract.
    unsafe {
        instantiate(Request {
            function: "fmi3InstantiateCoSimulation",
            interface: Interface::CoSimulation,
            instance_name,
            token: instantiation_token,
            resource_path,
            logging_on,
            environment: instance_environment,
            log_message,
            refusal,
        })
    }
}

/// fmi3InstantiateScheduledExecution: refused (NULL, the reason logged):
/// the FMU has no model partitions or clocks.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessageCallback>,
    _clock_update: Option<Fmi3ClockUpdateCallback>,
    _lock_preemption: Option<Fmi3LockPreemptionCallback>,
    _unlock_preemption: Option<Fmi3UnlockPreemptionCallback>,
) -> Fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the string per the contract.
        let name = unsafe { text(instance_name) };
        let logger = Logger::fmi3(
            log_message,
            instance_environment,
            name.as_deref().unwrap_or("TRMS"),
            false,
        );
        logger.error("fmi3InstantiateScheduledExecution: Scheduled Execution is not supported: this FMU has no model partitions or clocks (use Co-Simulation or Model Exchange)");
    }));
    std::ptr::null_mut()
}

/// fmi3FreeInstance: frees the instance and every FMU state it handed out.
///
/// # Safety
/// `c` from fmi3Instantiate*, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: Fmi3Instance) {
    // SAFETY: per the contract.
    if let Some(comp) = unsafe { component(c) } {
        comp.magic = 0;
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: `c` came from Box::into_raw in fmi3Instantiate* and
            // is freed once (its magic is cleared above).
            drop(unsafe { Box::from_raw(c.cast::<Component>()) });
        }));
    }
}

// ---------------------------------------------------------------------
// Life cycle (section 2.3)
// ---------------------------------------------------------------------

/// fmi3EnterInitializationMode: the experiment (FMI 2.0's
/// fmi2SetupExperiment: tolerance if defined, in [1e-12, 1e-2]; start
/// time; stop time if defined), then Initialization Mode.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: Fmi3Instance,
    tolerance_defined: Fmi3Boolean,
    tolerance: Fmi3Float64,
    start_time: Fmi3Float64,
    stop_time_defined: Fmi3Boolean,
    stop_time: Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3EnterInitializationMode",
            mask::INSTANTIATED,
            |inst| {
                inst.setup_experiment(
                    tolerance_defined.then_some(tolerance),
                    start_time,
                    stop_time_defined.then_some(stop_time),
                )?;
                inst.enter_initialization_mode()
            },
        )
    }
}

/// fmi3ExitInitializationMode: starts the model (Event Mode for ME,
/// Step Mode for CS).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3ExitInitializationMode",
            mask::INITIALIZATION,
            |inst| inst.exit_initialization_mode(),
        )
    }
}

/// fmi3EnterEventMode: ME, from Continuous-Time Mode. A Co-Simulation
/// instance has no Event Mode (refused with that reason).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3EnterEventMode", mask::ENTER_EVENT, |inst| {
            if inst.interface() == Interface::CoSimulation {
                return Err(FmuError::Unsupported(
                    "hasEventMode is false: this FMU's Co-Simulation has no Event Mode",
                ));
            }
            inst.enter_event_mode()
        })
    }
}

/// fmi3Terminate.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { guard(c, "fmi3Terminate", mask::TERMINATE, |inst| inst.terminate()) }
}

/// fmi3Reset: back to Instantiated with the defaults.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { guard(c, "fmi3Reset", mask::ANY, |inst| inst.reset()) }
}

/// fmi3EnterConfigurationMode: from Instantiated (the structural
/// parameter `model` can then be set). From Step or Event Mode it would
/// enter Reconfiguration Mode, which is only for tunable structural
/// parameters: refused, `model` is fixed.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3EnterConfigurationMode",
            mask::ENTER_CONFIGURATION,
            |inst| {
                if inst.machine() != MachineState::Instantiated {
                    return Err(FmuError::Unsupported(
                    "this FMU has no tunable structural parameter, so no Reconfiguration Mode: 'model' is fixed once initialized (set it in Configuration Mode entered from Instantiated)",
                ));
                }
                inst.enter(MachineState::ConfigurationMode);
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

/// fmi3ExitConfigurationMode: back to Instantiated.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3ExitConfigurationMode",
            mask::CONFIGURATION,
            |inst| {
                // Reconfiguration Mode is never entered (see
                // fmi3EnterConfigurationMode), so this is Configuration Mode.
                inst.enter(MachineState::Instantiated);
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

// ---------------------------------------------------------------------
// Getting and setting values (section 2.3.4)
// ---------------------------------------------------------------------

/// fmi3GetFloat64: the Real rows.
///
/// # Safety
/// FMI 3.0 contract: `vr` an array of `nvr` elements, `values` of
/// `n_values`.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Float64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetFloat64", mask::GET, |inst| {
            check_values(nvr, n_values)?;
            let vrs = slice(vr, nvr, "valueReferences")?;
            let out = slice_mut(values, nvr, "values")?;
            check_gettable(inst, vrs)?;
            if !vrs.contains(&TIME_VALUE_REFERENCE) {
                inst.get_reals(vrs, out)?;
                return Ok(Fmi2Status::Ok);
            }
            // The independent variable `time` of the FMI 3.0 description
            // (section 2.4.7) is no row of the table: the instance's time.
            for (k, &r) in vrs.iter().enumerate() {
                if r == TIME_VALUE_REFERENCE {
                    out[k] = inst.model.time();
                } else {
                    inst.get_reals(&vrs[k..=k], &mut out[k..=k])?;
                }
            }
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3SetFloat64: the Real rows (a command outside the amplifiers' range
/// is clamped, fmi3Warning).
///
/// # Safety
/// FMI 3.0 contract: arrays as [`fmi3GetFloat64`].
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3Float64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetFloat64", mask::SET, |inst| {
            check_values(nvr, n_values)?;
            let vrs = slice(vr, nvr, "valueReferences")?;
            let values = slice(values, nvr, "values")?;
            inst.set_reals("fmi3SetFloat64", vrs, values)
        })
    }
}

/// fmi3GetBoolean: the effect switches and `start_at_rest`.
///
/// # Safety
/// FMI 3.0 contract: arrays as [`fmi3GetFloat64`].
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3Boolean,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetBoolean", mask::GET, |inst| {
            check_values(nvr, n_values)?;
            let vrs = slice(vr, nvr, "valueReferences")?;
            let out = slice_mut(values, nvr, "values")?;
            check_gettable(inst, vrs)?;
            inst.get(vrs, Type::Boolean, &mut |k, v| {
                out[k] = matches!(v, Value::Boolean(true));
            })?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3SetBoolean: a non-zero byte is true.
///
/// # Safety
/// FMI 3.0 contract: arrays as [`fmi3GetFloat64`].
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3BooleanByte,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetBoolean", mask::SET, |inst| {
            check_values(nvr, n_values)?;
            let vrs = slice(vr, nvr, "valueReferences")?;
            let values = slice(values, nvr, "values")?;
            inst.set(
                "fmi3SetBoolean",
                vrs,
                Type::Boolean,
                &mut values.iter().map(|&b| Value::Boolean(b != 0)),
            )
        })
    }
}

/// fmi3GetString (the String variable is `model`): the pointers handed
/// out are static C strings, valid for ever.
///
/// # Safety
/// FMI 3.0 contract: arrays as [`fmi3GetFloat64`].
#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *mut Fmi3String,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract. A String row gives a borrowed static
    // (`ModelKind::c_name`), so the pointer outlives the call.
    unsafe {
        guard(c, "fmi3GetString", mask::GET, |inst| {
            check_values(nvr, n_values)?;
            let vrs = slice(vr, nvr, "valueReferences")?;
            let out = slice_mut(values, nvr, "values")?;
            check_gettable(inst, vrs)?;
            inst.get(vrs, Type::String, &mut |k, v| {
                out[k] = match v {
                    Value::String(Cow::Borrowed(s)) => s.as_ptr(),
                    _ => std::ptr::null(),
                }
            })?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3SetString: `model` (a structural parameter: Instantiated and
/// Configuration Mode); every string is copied during the call.
///
/// # Safety
/// FMI 3.0 contract: arrays as [`fmi3GetFloat64`], strings NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    values: *const Fmi3String,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetString", mask::SET, |inst| {
            check_values(nvr, n_values)?;
            let vrs = slice(vr, nvr, "valueReferences")?;
            let pointers = slice(values, nvr, "values")?;
            let mut texts = Vec::with_capacity(nvr);
            for &p in pointers {
                let t = text(p).ok_or(FmuError::NullArgument("values[i]"))?;
                texts.push(CString::new(t).unwrap_or_default());
            }
            inst.set(
                "fmi3SetString",
                vrs,
                Type::String,
                &mut texts.into_iter().map(|t| Value::String(Cow::Owned(t))),
            )
        })
    }
}

/// The getters and setters of the types this FMU has no variable of:
/// each checks its state, then refuses any value reference.
macro_rules! no_rows_functions {
    ($($(#[$doc:meta])* $name:ident, $mask:expr, $ty:literal, ($($arg:ident: $t:ty),*);)*) => {
        $(
            $(#[$doc])*
            ///
            /// # Safety
            /// FMI 3.0 contract: `vr` an array of `nvr` elements.
            #[no_mangle]
            pub unsafe extern "C" fn $name(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                nvr: usize,
                $($arg: $t),*
            ) -> Fmi3Status {
                $(let _ = $arg;)*
                // SAFETY: forwarded contract.
                unsafe { no_rows(c, stringify!($name), $mask, vr, nvr, $ty) }
            }
        )*
    };
}

no_rows_functions! {
    /// fmi3GetFloat32 (no Float32 variable).
    fmi3GetFloat32, mask::GET, "Float32", (_values: *mut Fmi3Float32, _n_values: usize);
    /// fmi3GetInt8 (no Int8 variable).
    fmi3GetInt8, mask::GET, "Int8", (_values: *mut i8, _n_values: usize);
    /// fmi3GetUInt8 (no UInt8 variable).
    fmi3GetUInt8, mask::GET, "UInt8", (_values: *mut u8, _n_values: usize);
    /// fmi3GetInt16 (no Int16 variable).
    fmi3GetInt16, mask::GET, "Int16", (_values: *mut i16, _n_values: usize);
    /// fmi3GetUInt16 (no UInt16 variable).
    fmi3GetUInt16, mask::GET, "UInt16", (_values: *mut u16, _n_values: usize);
    /// fmi3GetInt32 (no Int32 variable).
    fmi3GetInt32, mask::GET, "Int32", (_values: *mut i32, _n_values: usize);
    /// fmi3GetUInt32 (no UInt32 variable).
    fmi3GetUInt32, mask::GET, "UInt32", (_values: *mut u32, _n_values: usize);
    /// fmi3GetInt64 (no Int64 variable).
    fmi3GetInt64, mask::GET, "Int64", (_values: *mut i64, _n_values: usize);
    /// fmi3GetUInt64 (no UInt64 variable).
    fmi3GetUInt64, mask::GET, "UInt64", (_values: *mut u64, _n_values: usize);
    /// fmi3GetBinary (no Binary variable).
    fmi3GetBinary, mask::GET, "Binary", (_sizes: *mut usize, _values: *mut Fmi3Binary, _n_values: usize);
    /// fmi3GetClock (no clock).
    fmi3GetClock, mask::CLOCKS, "Clock", (_values: *mut Fmi3Clock);
    /// fmi3SetFloat32 (no Float32 variable).
    fmi3SetFloat32, mask::SET, "Float32", (_values: *const Fmi3Float32, _n_values: usize);
    /// fmi3SetInt8 (no Int8 variable).
    fmi3SetInt8, mask::SET, "Int8", (_values: *const i8, _n_values: usize);
    /// fmi3SetUInt8 (no UInt8 variable).
    fmi3SetUInt8, mask::SET, "UInt8", (_values: *const u8, _n_values: usize);
    /// fmi3SetInt16 (no Int16 variable).
    fmi3SetInt16, mask::SET, "Int16", (_values: *const i16, _n_values: usize);
    /// fmi3SetUInt16 (no UInt16 variable).
    fmi3SetUInt16, mask::SET, "UInt16", (_values: *const u16, _n_values: usize);
    /// fmi3SetInt32 (no Int32 variable).
    fmi3SetInt32, mask::SET, "Int32", (_values: *const i32, _n_values: usize);
    /// fmi3SetUInt32 (no UInt32 variable).
    fmi3SetUInt32, mask::SET, "UInt32", (_values: *const u32, _n_values: usize);
    /// fmi3SetInt64 (no Int64 variable).
    fmi3SetInt64, mask::SET, "Int64", (_values: *const i64, _n_values: usize);
    /// fmi3SetUInt64 (no UInt64 variable).
    fmi3SetUInt64, mask::SET, "UInt64", (_values: *const u64, _n_values: usize);
    /// fmi3SetBinary (no Binary variable).
    fmi3SetBinary, mask::SET, "Binary", (_sizes: *const usize, _values: *const Fmi3Binary, _n_values: usize);
    /// fmi3SetClock (no clock).
    fmi3SetClock, mask::CLOCKS, "Clock", (_values: *const Fmi3Clock);
    /// fmi3GetIntervalDecimal (no clock).
    fmi3GetIntervalDecimal, mask::CLOCKS, "Clock", (_intervals: *mut f64, _qualifiers: *mut Fmi3IntervalQualifier);
    /// fmi3GetIntervalFraction (no clock).
    fmi3GetIntervalFraction, mask::CLOCKS, "Clock", (_counters: *mut u64, _resolutions: *mut u64, _qualifiers: *mut Fmi3IntervalQualifier);
    /// fmi3GetShiftDecimal (no clock).
    fmi3GetShiftDecimal, mask::CLOCKS, "Clock", (_shifts: *mut f64);
    /// fmi3GetShiftFraction (no clock).
    fmi3GetShiftFraction, mask::CLOCKS, "Clock", (_counters: *mut u64, _resolutions: *mut u64);
    /// fmi3SetIntervalDecimal (no clock).
    fmi3SetIntervalDecimal, mask::CLOCKS, "Clock", (_intervals: *const f64);
    /// fmi3SetIntervalFraction (no clock).
    fmi3SetIntervalFraction, mask::CLOCKS, "Clock", (_counters: *const u64, _resolutions: *const u64);
    /// fmi3SetShiftDecimal (no clock).
    fmi3SetShiftDecimal, mask::CLOCKS, "Clock", (_shifts: *const f64);
    /// fmi3SetShiftFraction (no clock).
    fmi3SetShiftFraction, mask::CLOCKS, "Clock", (_counters: *const u64, _resolutions: *const u64);
}

// ---------------------------------------------------------------------
// Variable dependencies (section 2.3.5)
// ---------------------------------------------------------------------

const NO_PER_ELEMENT_DEPENDENCIES: FmuError = FmuError::Unsupported(
    "providesPerElementDependencies is false: the dependencies are those of ModelStructure in modelDescription.xml",
);

/// fmi3GetNumberOfVariableDependencies: refused with its reason
/// (providesPerElementDependencies is false; the description's
/// ModelStructure has them).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: Fmi3Instance,
    _value_reference: Fmi3ValueReference,
    _n_dependencies: *mut usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3GetNumberOfVariableDependencies",
            mask::DEPENDENCIES,
            |_| Err(NO_PER_ELEMENT_DEPENDENCIES),
        )
    }
}

/// fmi3GetVariableDependencies: refused, as
/// [`fmi3GetNumberOfVariableDependencies`].
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: Fmi3Instance,
    _dependent: Fmi3ValueReference,
    _element_indices_of_dependent: *mut usize,
    _independents: *mut Fmi3ValueReference,
    _element_indices_of_independents: *mut usize,
    _dependency_kinds: *mut Fmi3DependencyKind,
    _n_dependencies: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetVariableDependencies", mask::DEPENDENCIES, |_| {
            Err(NO_PER_ELEMENT_DEPENDENCIES)
        })
    }
}

// ---------------------------------------------------------------------
// FMU states (section 2.3.6)
// ---------------------------------------------------------------------

/// fmi3GetFMUState: a copy of the instance's state; reuses `*state` if it
/// is one of this instance's.
///
/// # Safety
/// FMI 3.0 contract: `state` valid for reads and writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetFMUState", mask::FMU_STATE, |inst| {
            state_calls::get(inst, state, &state_calls::FMI3)
        })
    }
}

/// fmi3SetFMUState: restores a state this instance saved.
///
/// # Safety
/// `c` from fmi3Instantiate* (`state` is never dereferenced unless it is
/// one of this instance's).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: Fmi3Instance, state: Fmi3FmuState) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetFMUState", mask::FMU_STATE, |inst| {
            state_calls::set(inst, state, &state_calls::FMI3)
        })
    }
}

/// fmi3FreeFMUState: NULL (or `*state` NULL) is a no-op; `*state` is set
/// to NULL.
///
/// # Safety
/// FMI 3.0 contract: `state` NULL or valid for reads and writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3FreeFMUState", mask::FMU_STATE, |inst| {
            state_calls::free(inst, state)
        })
    }
}

/// fmi3SerializedFMUStateSize.
///
/// # Safety
/// FMI 3.0 contract: `size` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    size: *mut usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SerializedFMUStateSize", mask::FMU_STATE, |inst| {
            state_calls::size(inst, state, size)
        })
    }
}

/// fmi3SerializeFMUState: writes the bytes (`size` at least
/// fmi3SerializedFMUStateSize's answer). The envelope's magic tags them as
/// an FMI 3.0 state: an FMI 2.0 instance refuses them, with that reason,
/// and the reverse.
///
/// # Safety
/// FMI 3.0 contract: `bytes` valid for `size` writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    bytes: *mut Fmi3Byte,
    size: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SerializeFMUState", mask::FMU_STATE, |inst| {
            state_calls::serialize(inst, state, bytes, size, &state_calls::FMI3)
        })
    }
}

/// fmi3DeserializeFMUState: checks the bytes and returns a new state.
///
/// # Safety
/// FMI 3.0 contract: `bytes` valid for `size` reads, `state` for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: Fmi3Instance,
    bytes: *const Fmi3Byte,
    size: usize,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3DeserializeFMUState", mask::FMU_STATE, |inst| {
            state_calls::deserialize(inst, bytes, size, state, &state_calls::FMI3)
        })
    }
}

// ---------------------------------------------------------------------
// Partial derivatives (section 2.3.7)
// ---------------------------------------------------------------------

/// Refuses array lengths of a derivative call that do not match.
fn check_lengths(what: &str, n: usize, expected: &str, m: usize) -> Result<(), FmuError> {
    if n != m {
        return Err(FmuError::InvalidArgument(format!(
            "{what} = {n} is refused: it must equal {expected} = {m} (every variable is a scalar)"
        )));
    }
    Ok(())
}

/// fmi3GetDirectionalDerivative: sensitivity = J seed, J the partial
/// derivatives of the unknowns (state derivatives, outputs) with respect
/// to the knowns (continuous states, inputs), from the plant's analytic
/// Jacobians (the fmi2 function's, [`Model::directional_derivative`]).
///
/// # Safety
/// FMI 3.0 contract: arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3GetDirectionalDerivative",
            mask::DERIVATIVES,
            |inst| {
                check_lengths("nSeed", n_seed, "nKnowns", n_knowns)?;
                check_lengths("nSensitivity", n_sensitivity, "nUnknowns", n_unknowns)?;
                let unknowns = slice(unknowns, n_unknowns, "unknowns")?;
                let knowns = slice(knowns, n_knowns, "knowns")?;
                let seed = slice(seed, n_seed, "seed")?;
                let out = slice_mut(sensitivity, n_sensitivity, "sensitivity")?;
                inst.model
                    .directional_derivative(unknowns, knowns, seed, out)?;
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

/// fmi3GetAdjointDerivative: sensitivity = J^T seed (seed over the
/// unknowns, sensitivity over the knowns), J as in
/// [`fmi3GetDirectionalDerivative`]: each column of J is the directional
/// derivative along one known, so the adjoint is exactly the transposed
/// product of the same analytic partials.
///
/// # Safety
/// FMI 3.0 contract: arrays of the given lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetAdjointDerivative", mask::DERIVATIVES, |inst| {
            check_lengths("nSeed", n_seed, "nUnknowns", n_unknowns)?;
            check_lengths("nSensitivity", n_sensitivity, "nKnowns", n_knowns)?;
            let unknowns = slice(unknowns, n_unknowns, "unknowns")?;
            let knowns = slice(knowns, n_knowns, "knowns")?;
            let seed = slice(seed, n_seed, "seed")?;
            let out = slice_mut(sensitivity, n_sensitivity, "sensitivity")?;
            if let Some(x) = seed.iter().find(|x| !x.is_finite()) {
                return Err(FmuError::NonFinite {
                    name: "seed".into(),
                    value: *x,
                });
            }
            // Checks every reference before anything is written.
            let mut column = vec![0.0; unknowns.len()];
            inst.model
                .directional_derivative(unknowns, &[], &[], &mut column)?;
            let mut sums = vec![0.0; knowns.len()];
            for (sum, known) in sums.iter_mut().zip(knowns) {
                inst.model.directional_derivative(
                    unknowns,
                    std::slice::from_ref(known),
                    &[1.0],
                    &mut column,
                )?;
                *sum = column.iter().zip(seed).map(|(j, w)| j * w).sum();
            }
            out.copy_from_slice(&sums);
            Ok(Fmi2Status::Ok)
        })
    }
}

// ---------------------------------------------------------------------
// Discrete states and events (section 2.3.8)
// ---------------------------------------------------------------------

/// fmi3EvaluateDiscreteStates: nothing to evaluate (no discrete states).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3EvaluateDiscreteStates", mask::EVENT, |_| {
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3UpdateDiscreteStates: nothing needs an update, no termination, no
/// changed states or nominals, no time event (the model has no events).
///
/// # Safety
/// FMI 3.0 contract: every pointer valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: Fmi3Instance,
    discrete_states_need_update: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    nominals_changed: *mut Fmi3Boolean,
    values_changed: *mut Fmi3Boolean,
    next_event_time_defined: *mut Fmi3Boolean,
    next_event_time: *mut Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3UpdateDiscreteStates", mask::EVENT, |inst| {
            let update = out(discrete_states_need_update, "discreteStatesNeedUpdate")?;
            let terminate = out(terminate_simulation, "terminateSimulation")?;
            let nominals = out(nominals_changed, "nominalsOfContinuousStatesChanged")?;
            let values = out(values_changed, "valuesOfContinuousStatesChanged")?;
            let defined = out(next_event_time_defined, "nextEventTimeDefined")?;
            let time = out(next_event_time, "nextEventTime")?;
            let info = inst.new_discrete_states();
            *update = info.new_discrete_states_needed;
            *terminate = info.terminate_simulation;
            *nominals = info.nominals_changed;
            *values = info.values_changed;
            *defined = info.next_event_time.is_some();
            *time = info.next_event_time.unwrap_or(0.0);
            Ok(Fmi2Status::Ok)
        })
    }
}

// ---------------------------------------------------------------------
// Model Exchange (section 3.2)
// ---------------------------------------------------------------------

/// fmi3EnterContinuousTimeMode.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3EnterContinuousTimeMode",
            mask::ENTER_CONTINUOUS,
            |inst| inst.enter_continuous_time_mode(),
        )
    }
}

/// fmi3CompletedIntegratorStep: never asks for event mode or termination.
///
/// # Safety
/// FMI 3.0 contract: the pointers valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    c: Fmi3Instance,
    _no_set_fmu_state_prior: Fmi3Boolean,
    enter_event_mode: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3CompletedIntegratorStep", mask::CONTINUOUS, |inst| {
            let event = out(enter_event_mode, "enterEventMode")?;
            let terminate = out(terminate_simulation, "terminateSimulation")?;
            (*event, *terminate) = inst.completed_integrator_step();
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3SetTime: finite.
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(c: Fmi3Instance, time: Fmi3Float64) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetTime", mask::SET_TIME, |inst| {
            inst.model.set_time(time)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// The continuous-state array of an ME call, checked to hold them all.
///
/// # Safety
/// `p` valid for `n` elements (the caller's contract).
unsafe fn states_arg<'a>(
    inst: &Instance<Trms>,
    p: *const f64,
    n: usize,
    name: &'static str,
) -> Result<&'a [f64], FmuError> {
    let nx = inst.model.continuous_states();
    check_lengths(
        "nContinuousStates",
        n,
        "the number of continuous states",
        nx,
    )?;
    // SAFETY: per the contract.
    unsafe { slice(p, n, name) }
}

/// As [`states_arg`], writable.
///
/// # Safety
/// As [`states_arg`], writable.
unsafe fn states_out<'a>(
    inst: &Instance<Trms>,
    p: *mut f64,
    n: usize,
    name: &'static str,
) -> Result<&'a mut [f64], FmuError> {
    let nx = inst.model.continuous_states();
    check_lengths(
        "nContinuousStates",
        n,
        "the number of continuous states",
        nx,
    )?;
    // SAFETY: per the contract.
    unsafe { slice_mut(p, n, name) }
}

/// fmi3SetContinuousStates: all eight or nothing.
///
/// # Safety
/// FMI 3.0 contract: `x` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    c: Fmi3Instance,
    x: *const Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3SetContinuousStates", mask::CONTINUOUS, |inst| {
            let x = states_arg(inst, x, nx, "continuousStates")?;
            inst.model.set_continuous_states(x)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3GetContinuousStateDerivatives.
///
/// # Safety
/// FMI 3.0 contract: `derivatives` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    c: Fmi3Instance,
    derivatives: *mut Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3GetContinuousStateDerivatives",
            mask::GET_DERIVATIVES,
            |inst| {
                let out = states_out(inst, derivatives, nx, "derivatives")?;
                inst.model.get_derivatives(out)?;
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

/// fmi3GetEventIndicators: none (nEventIndicators must be 0).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    c: Fmi3Instance,
    _event_indicators: *mut Fmi3Float64,
    n: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetEventIndicators", mask::GET_STATES, |inst| {
            inst.check_event_indicators(n)
        })
    }
}

/// fmi3GetContinuousStates (in Initialization Mode: the initial state).
///
/// # Safety
/// FMI 3.0 contract: `x` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    c: Fmi3Instance,
    x: *mut Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetContinuousStates", mask::GET_STATES, |inst| {
            let out = states_out(inst, x, nx, "continuousStates")?;
            inst.model.get_continuous_states(out)?;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3GetNominalsOfContinuousStates: the table's `nominal` attributes.
///
/// # Safety
/// FMI 3.0 contract: `nominals` an array of `nx` elements.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    c: Fmi3Instance,
    nominals: *mut Fmi3Float64,
    nx: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3GetNominalsOfContinuousStates",
            mask::NOMINALS,
            |inst| {
                let out = states_out(inst, nominals, nx, "nominals")?;
                inst.model.get_nominals(out)?;
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

/// fmi3GetNumberOfEventIndicators: 0.
///
/// # Safety
/// FMI 3.0 contract: `n` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    c: Fmi3Instance,
    n: *mut usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3GetNumberOfEventIndicators", mask::NUMBERS, |_| {
            *out(n, "nEventIndicators")? = 0;
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3GetNumberOfContinuousStates: 8 (the reduced model's; Model
/// Exchange refuses `model = full`).
///
/// # Safety
/// FMI 3.0 contract: `n` valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    c: Fmi3Instance,
    n: *mut usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3GetNumberOfContinuousStates",
            mask::NUMBERS,
            |inst| {
                *out(n, "nContinuousStates")? = inst.model.continuous_states();
                Ok(Fmi2Status::Ok)
            },
        )
    }
}

// ---------------------------------------------------------------------
// Co-Simulation (section 4.2)
// ---------------------------------------------------------------------

/// fmi3EnterStepMode: Event Mode of a Co-Simulation, which this FMU has
/// not (refused by the state machine in every state it reaches).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3EnterStepMode", mask::ENTER_STEP, |inst| {
            inst.enter(MachineState::StepMode);
            Ok(Fmi2Status::Ok)
        })
    }
}

/// fmi3GetOutputDerivatives: refused (maxOutputDerivativeOrder is 0).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    c: Fmi3Instance,
    _vr: *const Fmi3ValueReference,
    _nvr: usize,
    _orders: *const i32,
    _values: *mut Fmi3Float64,
    _n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(
            c,
            "fmi3GetOutputDerivatives",
            mask::OUTPUT_DERIVATIVES,
            |_| Err(FmuError::Unsupported("maxOutputDerivativeOrder is 0")),
        )
    }
}

/// fmi3DoStep: the step of fmi2DoStep (the same checks and integrator, so
/// the same steps give the same bits), then the outputs the standard
/// asks for: no event handling needed (no events), no termination, no
/// early return (the step is always done whole), lastSuccessfulTime the
/// time reached. `noSetFMUStatePriorToCurrentPoint` is ignored (saved
/// states stay valid).
///
/// # Safety
/// FMI 3.0 contract: the output pointers valid for writes.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: Fmi3Instance,
    current_communication_point: Fmi3Float64,
    communication_step_size: Fmi3Float64,
    _no_set_fmu_state_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3DoStep", mask::STEP, |inst| {
            let event = out(event_handling_needed, "eventHandlingNeeded")?;
            let terminate = out(terminate_simulation, "terminateSimulation")?;
            let early = out(early_return, "earlyReturn")?;
            let last = out(last_successful_time, "lastSuccessfulTime")?;
            *event = false;
            *terminate = false;
            *early = false;
            let status = inst.do_step(current_communication_point, communication_step_size);
            *last = inst.last_successful_time();
            status
        })
    }
}

/// fmi3ActivateModelPartition: refused (Scheduled Execution, which no
/// instance of this FMU is).
///
/// # Safety
/// `c` from fmi3Instantiate*.
#[no_mangle]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    c: Fmi3Instance,
    _clock_reference: Fmi3ValueReference,
    _activation_time: Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guard(c, "fmi3ActivateModelPartition", mask::PARTITION, |_| {
            Err(FmuError::Unsupported(
                "Scheduled Execution: this FMU has no model partitions",
            ))
        })
    }
}
