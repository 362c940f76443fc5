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

mod common;

use common::{allocations_of, running_instance, Counting, INPUTS, OUTPUTS};
use trms::fmi2::exports::*;
use trms::fmi2::types::*;

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let c = running_instance("alloc");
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

/// Allocations of one fmi2SetReal of both inputs (changed, then the same
/// values again: the unchanged-input path), one fmi2GetReal of pitch and
/// yaw (read from the state), and one of every output (the outputs
/// evaluated), after initialization.
fn set_and_get_counts() -> [usize; 4] {
    let c = running_instance("alloc");
    let mut y = [0.0; 2];
    let all_outputs: Vec<u32> = (2..14).collect();
    let mut outputs = vec![0.0; all_outputs.len()];
    // SAFETY: valid instance and arrays of the lengths passed.
    let counts = unsafe {
        // Warm up (first-use paths), then count one call of each.
        fmi2SetReal(c, INPUTS.as_ptr(), 2, [1.0, 0.5].as_ptr());
        fmi2GetReal(c, OUTPUTS.as_ptr(), 2, y.as_mut_ptr());
        let set = |u: [f64; 2]| {
            allocations_of(|| {
                assert_eq!(
                    fmi2SetReal(c, INPUTS.as_ptr(), 2, u.as_ptr()),
                    Fmi2Status::Ok
                )
            })
        };
        let changed = set([1.2, 0.0]);
        let unchanged = set([1.2, 0.0]);
        let get = allocations_of(|| {
            assert_eq!(
                fmi2GetReal(c, OUTPUTS.as_ptr(), 2, y.as_mut_ptr()),
                Fmi2Status::Ok
            )
        });
        let get_all = allocations_of(|| {
            assert_eq!(
                fmi2GetReal(
                    c,
                    all_outputs.as_ptr(),
                    all_outputs.len(),
                    outputs.as_mut_ptr()
                ),
                Fmi2Status::Ok
            )
        });
        [changed, unchanged, get, get_all]
    };
    // SAFETY: valid instance.
    unsafe { fmi2FreeInstance(c) };
    counts
}

#[test]
fn set_and_get_real_allocate_nothing() {
    assert_eq!(set_and_get_counts(), [0; 4]);
}
