//! Helpers shared by several test binaries: an initialized FMU instance
//! through the exported C API, a logger that captures messages, and a
//! per-thread counting allocator. Each
//! binary uses a part of them.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_void, CStr, CString};
use std::ptr::null;
use std::sync::Mutex;

use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::fmi3::exports::*;
use trms::fmi3::types::{Fmi3Instance, Fmi3InstanceEnvironment, Fmi3Status, Fmi3String};
use trms::variables::model_description::guid;

/// Value references of the inputs Um, Ut and of the outputs pitch, yaw.
pub const INPUTS: [u32; 2] = [0, 1];
/// Value references of pitch and yaw.
pub const OUTPUTS: [u32; 2] = [2, 3];

extern "C" fn silent(
    _: Fmi2ComponentEnvironment,
    _: Fmi2String,
    _: Fmi2Status,
    _: Fmi2String,
    _: Fmi2String,
) {
}

/// An instance named `name`, initialized at the default tolerance from
/// rest at t = 0, with a logger that discards messages.
pub fn running_instance(name: &str) -> Fmi2Component {
    type Fixed =
        extern "C" fn(Fmi2ComponentEnvironment, Fmi2String, Fmi2Status, Fmi2String, Fmi2String);
    // SAFETY: the FMU calls the logger with the 5 fixed arguments only and a
    // preformatted message (see tests/fmi2_api.rs): on x86_64 SysV such a
    // call through the variadic type is ABI-compatible with this function.
    let logger = unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(silent) };
    let callbacks = Fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut::<c_void>(),
    };
    let name = CString::new(name).expect("test names have no NUL");
    let guid = CString::new(guid()).expect("the GUID has no NUL");
    // SAFETY: the FMI 2.0 calling sequence with valid pointers; the
    // callbacks are copied by fmi2Instantiate.
    unsafe {
        let c = fmi2Instantiate(
            name.as_ptr(),
            fmi2_type::CO_SIMULATION,
            guid.as_ptr(),
            null(),
            &callbacks,
            FMI2_FALSE,
            FMI2_FALSE,
        );
        assert!(!c.is_null());
        assert_eq!(
            fmi2SetupExperiment(c, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Ok);
        c
    }
}

unsafe extern "C" fn silent3(
    _: Fmi3InstanceEnvironment,
    _: Fmi3Status,
    _: Fmi3String,
    _: Fmi3String,
) {
}

/// An FMI 3.0 Co-Simulation instance named `name`, initialized as
/// [`running_instance`] (default tolerance, from rest at t = 0), in Step
/// Mode, with a logger that discards messages.
pub fn running_instance3(name: &str) -> Fmi3Instance {
    let name = CString::new(name).expect("test names have no NUL");
    let token = CString::new(guid()).expect("the GUID has no NUL");
    // SAFETY: the FMI 3.0 calling sequence with valid pointers.
    unsafe {
        let c = fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            false,
            false,
            null(),
            0,
            std::ptr::null_mut(),
            Some(silent3),
            None,
        );
        assert!(!c.is_null());
        assert_eq!(
            fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0),
            Fmi3Status::Ok
        );
        assert_eq!(fmi3ExitInitializationMode(c), Fmi3Status::Ok);
        c
    }
}

/// A global allocator that counts the allocations of each thread, so a
/// test counts only its own and the harness's threads cannot disturb it.
/// A binary installs it with `#[global_allocator] static A: Counting = Counting;`.
pub struct Counting;

thread_local! {
    /// Allocations of this thread (const-initialized: reading it never allocates).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // try_with: the thread's TLS may already be gone while it exits.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations made so far by this thread.
pub fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Allocations made by `f` on this thread.
pub fn allocations_of(f: impl FnOnce()) -> usize {
    let before = allocations();
    f();
    allocations() - before
}

/// A message the FMU logged, captured by [`logger`].
#[derive(Clone, Debug)]
pub struct Message {
    pub status: Fmi2Status,
    pub category: String,
    pub text: String,
}

/// The messages of one instance (its component environment).
pub type Log = Mutex<Vec<Message>>;

extern "C" fn test_logger(
    env: Fmi2ComponentEnvironment,
    name: Fmi2String,
    status: Fmi2Status,
    category: Fmi2String,
    message: Fmi2String,
) {
    assert!(!name.is_null() && !category.is_null() && !message.is_null());
    // SAFETY: `env` is the `Log` the test passed; strings from the FMU.
    let log = unsafe { &*(env as *const Log) };
    let s = |p| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    log.lock().unwrap().push(Message {
        status,
        category: s(category),
        text: s(message),
    });
}

/// A logger that appends every message to the [`Log`] passed as the
/// component environment. Rust cannot define a C-variadic function on
/// stable, so it is a non-variadic `extern "C" fn` with the 5 fixed
/// arguments, cast to the variadic type: on x86_64 System V (and aarch64)
/// the fixed arguments of a variadic call are passed as for a
/// non-variadic one, and the FMU passes a preformatted message only.
pub fn logger() -> Fmi2CallbackLogger {
    type Fixed =
        extern "C" fn(Fmi2ComponentEnvironment, Fmi2String, Fmi2Status, Fmi2String, Fmi2String);
    // SAFETY: see the doc comment (fixed arguments only, same ABI).
    unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(test_logger) }
}

/// Callbacks whose logger appends to `log` (the component environment).
pub fn capturing_callbacks(log: &Log) -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions {
        logger: Some(logger()),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    }
}
