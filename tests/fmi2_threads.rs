//! Threads: eight instances stepping in eight threads at once give, to the
//! last bit, the trajectories of the same eight runs made one after
//! another on one thread (instances share no state; FMI 2.0 section 2.1.5).

mod common;

use common::{running_instance, INPUTS, OUTPUTS};
use trms::fmi2::exports::*;
use trms::fmi2::types::Fmi2Status;

const RUNS: usize = 8;
const STEPS: usize = 1500;
const H: f64 = 0.01;

/// Run `k`: a different command program per run (sines of different
/// frequencies and amplitudes, some beyond the clamp), pitch and yaw bits
/// after every step.
fn run(k: usize) -> Vec<u64> {
    let c = running_instance(&format!("thread{k}"));
    let mut bits = Vec::with_capacity(2 * STEPS);
    let w = 0.3 + 0.4 * k as f64;
    for n in 0..STEPS {
        let t = n as f64 * H;
        let u = [
            1.5 + (0.8 + 0.2 * k as f64) * (w * t).sin(),
            0.4 * (1.7 * w * t).cos(),
        ];
        let mut y = [0.0; 2];
        // SAFETY: an instance of this thread, arrays of 2.
        unsafe {
            let st = fmi2SetReal(c, INPUTS.as_ptr(), 2, u.as_ptr());
            assert!(matches!(st, Fmi2Status::Ok | Fmi2Status::Warning));
            assert_eq!(fmi2DoStep(c, t, H, 1), Fmi2Status::Ok);
            assert_eq!(
                fmi2GetReal(c, OUTPUTS.as_ptr(), 2, y.as_mut_ptr()),
                Fmi2Status::Ok
            );
        }
        bits.extend(y.map(f64::to_bits));
    }
    // SAFETY: freed once, not used afterwards.
    unsafe { fmi2FreeInstance(c) };
    bits
}

#[test]
fn eight_threads_are_bit_identical_to_serial_runs() {
    let serial: Vec<Vec<u64>> = (0..RUNS).map(run).collect();
    let threads: Vec<_> = (0..RUNS)
        .map(|k| std::thread::spawn(move || run(k)))
        .collect();
    let parallel: Vec<Vec<u64>> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    for k in 0..RUNS {
        assert_eq!(serial[k], parallel[k], "run {k} differs on its thread");
    }
    // The runs are different from each other (the comparison is not vacuous).
    for k in 1..RUNS {
        assert_ne!(serial[0], serial[k]);
    }
}
