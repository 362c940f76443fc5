//! Proof that `Rosenbrock::integrate` allocates nothing: the per-thread
//! counting allocator of tests/common (its own test binary, since
//! `#[global_allocator]` is per binary), so the test harness's own threads
//! cannot disturb the count.

mod common;

use common::{allocations, Counting};
use nalgebra::SVector;
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A stiff, non-autonomous 8-state system using the default
/// finite-difference Jacobian and time derivative (the paths the plant
/// may use).
struct Stiff8;

impl OdeSystem<8> for Stiff8 {
    fn rhs(&self, t: f64, x: &SVector<f64, 8>) -> SVector<f64, 8> {
        SVector::from_fn(|i, _| {
            let next = x[(i + 1) % 8];
            -(10f64.powi(i as i32 / 2)) * x[i] + 0.5 * next * next.abs() + (t + i as f64).sin()
        })
    }
}

#[test]
fn integrate_allocates_nothing_after_construction() {
    let mut solver = Rosenbrock::new(SolverSettings::<8>::default()).expect("valid settings");
    let mut x = SVector::<f64, 8>::repeat(0.1);
    let before = allocations();
    let mut steps = 0;
    for k in 0..200 {
        let (t0, t1) = (k as f64 * 0.01, (k + 1) as f64 * 0.01);
        let stats = solver.integrate(&Stiff8, t0, &mut x, t1);
        steps += stats.map(|s| s.steps).unwrap_or(0);
    }
    // An error path must not allocate either (the error value is plain data).
    solver.restart();
    let err = solver.integrate(&Stiff8, 1.0, &mut x, 0.0).is_err();
    let after = allocations();
    assert!(err);
    assert!(steps >= 200);
    assert_eq!(
        after - before,
        0,
        "integrate allocated {} times",
        after - before
    );
}
