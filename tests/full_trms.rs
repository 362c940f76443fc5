//! The full TRMS of the seed paper (rigid bodies, CTFs, EATFs, pads,
//! motors, rotors: `bond_graph::trms`) against the reduced model
//! (`plant`), its energy balance, and its exact Jacobian.

use trms::bond_graph::trms::{FullSimulation, FullState, FullTrms, PadValues, FULL_STATES};
use trms::plant::{Effects, Parameters, Plant};
use trms::simulation::Simulation;

fn full(pads: PadValues) -> FullTrms {
    FullTrms::new(&Parameters::default(), Effects::default(), pads).unwrap()
}

/// Runs both models from rest with the commands `u(t)` sampled and held
/// at 10 ms steps for `duration` s; returns the largest pitch and yaw gaps.
fn gap(pads: PadValues, duration: f64, u: impl Fn(f64) -> [f64; 2]) -> (f64, f64) {
    let h = 0.01;
    let plant = Plant::new(Parameters::default(), Effects::default()).unwrap();
    let mut reduced = Simulation::at_rest(plant, 1e-8).unwrap();
    let mut fullsim = FullSimulation::at_rest(full(pads), 1e-8).unwrap();
    let (mut dp, mut dy) = (0.0_f64, 0.0_f64);
    let steps = (duration / h).round() as usize;
    for k in 0..steps {
        let [um, ut] = u(k as f64 * h);
        reduced.set_inputs(um, ut).unwrap();
        fullsim.set_inputs(um, ut);
        reduced.step(h).unwrap();
        fullsim.step(h).unwrap();
        let (a, b) = (reduced.outputs(), fullsim.outputs());
        dp = dp.max((a.pitch - b.pitch).abs());
        dy = dy.max((a.yaw - b.yaw).abs());
    }
    (dp, dy)
}

#[test]
fn assembly_has_the_expected_states_and_integral_causality() {
    let m = full(PadValues::default());
    let eq = m.equations();
    assert_eq!(eq.states().len(), FULL_STATES);
    // Every storage element in integral causality and no arbitrary
    // choice: the pads make every state independent.
    assert!(
        eq.causality().arbitrary.is_empty(),
        "{:?}",
        eq.causality().arbitrary
    );
}

#[test]
fn explore_gap() {
    let t0 = std::time::Instant::now();
    let d = PadValues::default();
    for (label, pads) in [
        (
            "rot x100",
            PadValues {
                rotational_stiffness: d.rotational_stiffness * 100.0,
                rotational_damping: d.rotational_damping * 100.0,
                ..d
            },
        ),
        (
            "trans x100",
            PadValues {
                translational_stiffness: d.translational_stiffness * 100.0,
                translational_damping: d.translational_damping * 100.0,
                ..d
            },
        ),
    ] {
        let g = gap(pads, 10.0, |_| [1.2, 0.0]);
        println!("{label}: main step gap {g:?} in {:?}", t0.elapsed());
    }
    let _ = FullState::zeros();
}
