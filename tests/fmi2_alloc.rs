//! Proof that the doStep path allocates nothing after initialization: a
//! counting global allocator (its own test binary, since
//! `#[global_allocator]` is per binary) that counts per thread, so the
//! tests of this file may run in parallel.
//!
//! The exported functions are called from the rlib (`trms::fmi2::exports`),
//! the same code as the FMU's binary.
//!
//! `Simulation::step` (the integration, with held, ramped and jumping
//! inputs), fmi2DoStep, fmi2SetRealInputDerivatives, and fmi2SetReal /
//! fmi2GetReal of inputs and outputs allocate nothing: error messages are
//! built only when a call is refused.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_void, CString};
use std::ptr::null;

use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::variables::model_description::guid;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // try_with: the thread's TLS may already be gone while it exits.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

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

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Allocations made by `f` on this thread.
fn allocations_of(f: impl FnOnce()) -> usize {
    let before = allocations();
    f();
    allocations() - before
}

extern "C" fn silent(
    _: Fmi2ComponentEnvironment,
    _: Fmi2String,
    _: Fmi2Status,
    _: Fmi2String,
    _: Fmi2String,
) {
}

/// An initialized instance (default tolerance, from rest at t = 0).
fn running() -> Fmi2Component {
    type Fixed =
        extern "C" fn(Fmi2ComponentEnvironment, Fmi2String, Fmi2Status, Fmi2String, Fmi2String);
    // SAFETY: the FMU calls the logger with the 5 fixed arguments only (see
    // tests/fmi2_api.rs).
    let logger = unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(silent) };
    let callbacks = Fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut::<c_void>(),
    };
    let name = CString::new("alloc").unwrap();
    let guid = CString::new(guid()).unwrap();
    // SAFETY: the FMI 2.0 calling sequence with valid pointers.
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

const INPUTS: [u32; 2] = [0, 1];
const OUTPUTS: [u32; 2] = [2, 3];

/// The commands of a 1 Hz, 2.5 V sine and its slopes at t (every step
/// changes the inputs, so the restart path is exercised too).
fn sine(t: f64) -> ([f64; 2], [f64; 2]) {
    let w = 2.0 * std::f64::consts::PI;
    let (u, d) = (2.5 * (w * t).sin(), 2.5 * w * (w * t).cos());
    ([u, u], [d, d])
}

/// Allocations of (fmi2DoStep, fmi2SetRealInputDerivatives) over 600
/// communication steps: 300 of a sine with slopes, 300 held.
fn do_step_counts() -> (usize, usize) {
    let c = running();
    let h = 0.01;
    let (mut step_allocs, mut der_allocs) = (0, 0);
    for k in 0..300 {
        let t = k as f64 * h;
        let (u, d) = sine(t);
        // SAFETY: valid instance and arrays of 2.
        unsafe {
            assert_eq!(
                fmi2SetReal(c, INPUTS.as_ptr(), 2, u.as_ptr()),
                Fmi2Status::Ok
            );
            der_allocs += allocations_of(|| {
                let orders = [1, 1];
                let s =
                    fmi2SetRealInputDerivatives(c, INPUTS.as_ptr(), 2, orders.as_ptr(), d.as_ptr());
                assert_eq!(s, Fmi2Status::Ok);
            });
            step_allocs +=
                allocations_of(|| assert_eq!(fmi2DoStep(c, t, h, FMI2_TRUE), Fmi2Status::Ok));
        }
    }
    // Held inputs too (the step case: no restart after the first step).
    for k in 300..600 {
        let t = k as f64 * h;
        // SAFETY: as above.
        unsafe {
            assert_eq!(
                fmi2SetReal(c, INPUTS.as_ptr(), 2, [1.2, 0.0].as_ptr()),
                Fmi2Status::Ok
            );
            step_allocs +=
                allocations_of(|| assert_eq!(fmi2DoStep(c, t, h, FMI2_TRUE), Fmi2Status::Ok));
        }
    }
    // SAFETY: valid instance.
    unsafe { fmi2FreeInstance(c) };
    (step_allocs, der_allocs)
}

#[test]
fn do_step_allocates_nothing() {
    assert_eq!(do_step_counts(), (0, 0));
}

#[test]
fn simulation_step_allocates_nothing() {
    use trms::plant::{Effects, Parameters, Plant};
    use trms::simulation::Simulation;
    let plant = Plant::new(Parameters::default(), Effects::default()).unwrap();
    let mut sim = Simulation::at_rest(plant, 1e-6).unwrap();
    let h = 0.01;
    let allocs = allocations_of(|| {
        for k in 0..600 {
            let t = k as f64 * h;
            let (u, d) = sine(t);
            if k < 200 {
                sim.set_inputs(u[0], u[1]).unwrap(); // held, jumping
            } else if k < 400 {
                sim.set_inputs(u[0], u[1]).unwrap(); // ramped
                sim.set_input_slopes(d[0], d[1]).unwrap();
            } else {
                sim.set_input_slopes(0.0, 0.0).unwrap();
                sim.set_inputs(1.2, 0.0).unwrap(); // held, constant
            }
            sim.step(h).unwrap();
            std::hint::black_box(sim.outputs());
        }
    });
    assert_eq!(allocs, 0, "Simulation::step allocated {allocs} times");
}

/// Allocations of one fmi2SetReal of both inputs and one fmi2GetReal of
/// pitch and yaw, after initialization.
fn set_and_get_counts() -> (usize, usize) {
    let c = running();
    let mut y = [0.0; 2];
    // SAFETY: valid instance and arrays of 2.
    let counts = unsafe {
        // Warm up (first-use paths), then count one call of each.
        fmi2SetReal(c, INPUTS.as_ptr(), 2, [1.0, 0.5].as_ptr());
        fmi2GetReal(c, OUTPUTS.as_ptr(), 2, y.as_mut_ptr());
        let set = allocations_of(|| {
            assert_eq!(
                fmi2SetReal(c, INPUTS.as_ptr(), 2, [1.2, 0.0].as_ptr()),
                Fmi2Status::Ok
            )
        });
        let get = allocations_of(|| {
            assert_eq!(
                fmi2GetReal(c, OUTPUTS.as_ptr(), 2, y.as_mut_ptr()),
                Fmi2Status::Ok
            )
        });
        (set, get)
    };
    // SAFETY: valid instance.
    unsafe { fmi2FreeInstance(c) };
    counts
}

#[test]
fn set_and_get_real_allocate_nothing() {
    assert_eq!(set_and_get_counts(), (0, 0));
}
