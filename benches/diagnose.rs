//! The speed of `trms diagnose` (issue 5): a 100 s, 100 Hz record of the
//! worked example's rig (the reaction torque and the pitch damping hidden
//! from the given configuration; the generator of the scenario tests,
//! `trms::diagnose::synthetic`), diagnosed against the full library.
//!
//! `cargo bench --bench diagnose` prints the wall time, the simulations
//! per round and per candidate, and the result (effects added, RMSE).
//! A benchmark, not a test: nothing is asserted about the time.
//!
//! Environment: `TRMS_BENCH_DURATION` (record length, s; default 100).

use std::time::Instant;

use trms::diagnose::record::simulation_count;
use trms::diagnose::synthetic::{measure, worked_example, WORKED_EXAMPLE_SEED};
use trms::diagnose::{diagnose, Options};

fn main() {
    let duration: f64 = std::env::var("TRMS_BENCH_DURATION")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100.0);
    let (given, truth, hidden) = worked_example();
    let record = measure(&truth, duration, WORKED_EXAMPLE_SEED);
    println!(
        "record: {} rows, {:.0} s; hidden: {}; {} threads",
        record.len(),
        record.duration(),
        hidden.map(|e| e.id()).join(", "),
        rayon::current_num_threads()
    );
    let started = Instant::now();
    let sims0 = simulation_count();
    let d = diagnose(&record, &given, &Options::default(), &|line| {
        println!("[{:6.1} s] {line}", started.elapsed().as_secs_f64())
    })
    .expect("diagnosis");
    let wall = started.elapsed().as_secs_f64();
    let total = simulation_count() - sims0;
    println!();
    println!("| round | simulations | candidate: simulations |");
    println!("| --- | --- | --- |");
    let mut in_rounds = 0;
    for (k, it) in d.iterations.iter().enumerate() {
        in_rounds += it.simulations;
        let per: Vec<String> = it
            .candidates
            .iter()
            .map(|c| format!("{} {}", c.effect.id(), c.simulations))
            .collect();
        println!("| {} | {} | {} |", k + 1, it.simulations, per.join(", "));
    }
    println!(
        "| (given model and first base fit) | {} | |",
        total - in_rounds
    );
    println!();
    println!(
        "diagnosis of {:.0} s at 100 Hz: {wall:.1} s wall, {total} simulations; added [{}]; \
         RMSE pitch {:.3e} -> {:.3e} rad, yaw {:.3e} -> {:.3e} rad",
        record.duration(),
        d.added
            .iter()
            .map(|e| e.id())
            .collect::<Vec<_>>()
            .join(", "),
        d.before[0].rmse,
        d.after[0].rmse,
        d.before[1].rmse,
        d.after[1].rmse
    );
}
