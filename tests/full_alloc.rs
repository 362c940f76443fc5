//! Proof that the full model's step allocates nothing after it was built:
//! the counting global allocator of tests/common (its own test binary,
//! since `#[global_allocator]` is per binary), over `FullSimulation::step`
//! with inputs that change at every communication step (exact landings)
//! and held (steps past the communication points, interpolation, the
//! re-landing at an input change inside a pending step), and ramped (the
//! slopes of fmi2SetRealInputDerivatives, one command ramping into the
//! amplifiers' limit inside a step). The FMU's calls
//! around it with model = full are thin glue over this step
//! (src/fmi2/full_model.rs).

mod common;

use common::{allocations_of, Counting};
use trms::bond_graph::trms::{FullSimulation, FullTrms, PadValues};
use trms::plant::{Effects, Parameters};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn full_simulation_steps_allocate_nothing() {
    let model = FullTrms::new(
        &Parameters::default(),
        Effects::default(),
        PadValues::default(),
    )
    .unwrap();
    let mut sim = FullSimulation::at_rest(model, 1e-6).unwrap();
    let h = 0.01;
    // Warm-up: the first step (starting-step heuristic) and a few more.
    sim.set_inputs(1.0, 0.0);
    sim.step(h).unwrap();
    let mut allocations = 0;
    for k in 1..200 {
        let t = k as f64 * h;
        // 100 steps of a sine changing every step, then held steps with
        // a change in the middle (at 1.5 s, inside a pending step).
        let u = if k < 100 {
            2.5 * (2.0 * std::f64::consts::PI * t).sin()
        } else if k < 150 {
            1.2
        } else {
            0.7
        };
        allocations += allocations_of(|| {
            sim.set_inputs(u, 0.5 * u);
            sim.step(h).unwrap();
        });
    }
    assert!(sim.lookahead().ahead.is_some(), "the held steps went past");
    // Ramps: Um from 2.2 V at 5 V/s reaches 2.5 V at 0.06 s (a cut step).
    let signal = trms::simulation::InputSignal {
        value: trms::plant::Inputs { um: 2.2, ut: 0.0 },
        slope: [5.0, -1.0],
        t_ref: sim.time(),
    };
    allocations += allocations_of(|| {
        sim.set_input_signal(signal);
        for _ in 0..20 {
            sim.step(h).unwrap();
        }
    });
    assert_eq!(sim.inputs()[0], 2.5, "the ramp reached the limit");
    assert_eq!(allocations, 0);
}
