//! Threads: eight instances stepping in eight threads at once give, to the
//! last bit, the trajectories of the same eight runs made one after
//! another on one thread (instances share no state; FMI 2.0 section 2.1.5,
//! FMI 3.0 section 2.3.1), for the fmi2 and the fmi3 functions, and the
//! two faces give the same bits.

mod common;

use common::{running_instance, running_instance3, INPUTS, OUTPUTS};
use trms::fmi2::exports::*;
use trms::fmi2::types::Fmi2Status;
use trms::fmi3::exports::*;
use trms::fmi3::types::Fmi3Status;

const RUNS: usize = 8;
const STEPS: usize = 1500;
const H: f64 = 0.01;

/// The commands of run `k` at step `n`: a different program per run
/// (sines of different frequencies and amplitudes, some beyond the clamp).
fn commands(k: usize, n: usize) -> [f64; 2] {
    let t = n as f64 * H;
    let w = 0.3 + 0.4 * k as f64;
    [
        1.5 + (0.8 + 0.2 * k as f64) * (w * t).sin(),
        0.4 * (1.7 * w * t).cos(),
    ]
}

/// Run `k` through the fmi2 functions: pitch and yaw bits after every
/// step.
fn run(k: usize) -> Vec<u64> {
    let c = running_instance(&format!("thread{k}"));
    let mut bits = Vec::with_capacity(2 * STEPS);
    for n in 0..STEPS {
        let t = n as f64 * H;
        let u = commands(k, n);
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

/// Run `k` through the fmi3 functions.
fn run3(k: usize) -> Vec<u64> {
    let c = running_instance3(&format!("thread3-{k}"));
    let mut bits = Vec::with_capacity(2 * STEPS);
    for n in 0..STEPS {
        let t = n as f64 * H;
        let u = commands(k, n);
        let mut y = [0.0; 2];
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
        // SAFETY: an instance of this thread, arrays of 2, valid outputs.
        unsafe {
            let st = fmi3SetFloat64(c, INPUTS.as_ptr(), 2, u.as_ptr(), 2);
            assert!(matches!(st, Fmi3Status::Ok | Fmi3Status::Warning));
            let st = fmi3DoStep(
                c,
                t,
                H,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            );
            assert_eq!(st, Fmi3Status::Ok);
            assert_eq!(
                fmi3GetFloat64(c, OUTPUTS.as_ptr(), 2, y.as_mut_ptr(), 2),
                Fmi3Status::Ok
            );
        }
        bits.extend(y.map(f64::to_bits));
    }
    // SAFETY: freed once, not used afterwards.
    unsafe { fmi3FreeInstance(c) };
    bits
}

#[test]
fn eight_fmi3_threads_are_bit_identical_to_serial_and_fmi2_runs() {
    let serial: Vec<Vec<u64>> = (0..RUNS).map(run3).collect();
    // Half the threads through fmi3, half through fmi2, at once.
    let threads: Vec<_> = (0..RUNS)
        .map(|k| std::thread::spawn(move || if k % 2 == 0 { run3(k) } else { run(k) }))
        .collect();
    let parallel: Vec<Vec<u64>> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    for k in 0..RUNS {
        assert_eq!(serial[k], parallel[k], "run {k} differs on its thread");
    }
}
