//! The speed of `trms diagnose`: a 100 s, 100 Hz record of the
//! worked example's rig (the reaction torque and the pitch damping hidden
//! from the given configuration; the generator of the scenario tests,
//! `trms_tools::diagnose::synthetic`), diagnosed against the full library.
//!
//! `cargo bench --bench diagnose` prints the wall time, the simulations
//! per round and per candidate, and the result (effects added, RMSE).
//! A benchmark, not a test: nothing is asserted about the time.
//!
//! It also prints the profile: the CPU time of one simulation of the
//! record (serial), the share of the simulations that went into
//! forward-difference Jacobian columns, the CPU time against the wall
//! time (what the threads gave), and the CPU time the simulations took.
//!
//! Environment: `TRMS_BENCH_DURATION` (record length, s; default 100),
//! `TRMS_BENCH_CLOSED_LOOP=1` (a closed-loop record of the same rig: the
//! PID controllers of the generator compute the commands from the noisy
//! angles), `TRMS_BENCH_HIDDEN=id,id` (another rig: those effects hidden,
//! the parameter offsets of the scenario tests).

use std::time::Instant;

use trms::plant::Effect;
use trms_tools::diagnose::fit::jacobian_simulation_count;
use trms_tools::diagnose::record::{simulate, simulation_count};
use trms_tools::diagnose::synthetic::{
    given_without, measure, measure_with, true_rig, worked_example, Measurement,
    WORKED_EXAMPLE_SEED,
};
use trms_tools::diagnose::{diagnose, Options};

fn main() {
    let duration: f64 = std::env::var("TRMS_BENCH_DURATION")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100.0);
    // Another rig: the effects named in TRMS_BENCH_HIDDEN (comma-separated
    // ids) hidden, with the perturbation of the scenario tests.
    let (given, truth, hidden) = match std::env::var("TRMS_BENCH_HIDDEN") {
        Ok(ids) => {
            let hidden: Vec<Effect> = ids
                .split(',')
                .map(|id| {
                    Effect::from_id(id.trim()).expect("an effect id of docs/model.md section 6")
                })
                .collect();
            let given = given_without(&hidden);
            (given, true_rig(&given, &hidden, true), hidden)
        }
        Err(_) => {
            let (given, truth, hidden) = worked_example();
            (given, truth, hidden.to_vec())
        }
    };
    let closed_loop = std::env::var("TRMS_BENCH_CLOSED_LOOP").is_ok_and(|v| v == "1");
    let record = if closed_loop {
        measure_with(
            &truth,
            &Measurement {
                closed_loop,
                ..Measurement::open_loop(duration, WORKED_EXAMPLE_SEED)
            },
        )
    } else {
        measure(&truth, duration, WORKED_EXAMPLE_SEED)
    };
    println!(
        "record: {} rows, {:.0} s, {}; hidden: {}; {} threads",
        record.len(),
        record.duration(),
        if closed_loop {
            "closed loop"
        } else {
            "open loop"
        },
        hidden.iter().map(|e| e.id()).collect::<Vec<_>>().join(", "),
        rayon::current_num_threads()
    );
    let started = Instant::now();
    let cpu0 = cpu_seconds(libc::RUSAGE_SELF);
    let sims0 = simulation_count();
    let jac0 = jacobian_simulation_count();
    let d = diagnose(&record, &given, &Options::default(), &|line| {
        println!("[{:6.1} s] {line}", started.elapsed().as_secs_f64())
    })
    .expect("diagnosis");
    let wall = started.elapsed().as_secs_f64();
    let cpu = cpu_seconds(libc::RUSAGE_SELF) - cpu0;
    let total = simulation_count() - sims0;
    let in_jacobians = jacobian_simulation_count() - jac0;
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
    // The profile: the cost of one simulation (serial, the final model),
    // the Jacobians' share, and what the two threads gave (CPU / wall).
    // Thread CPU time, so that other processes on the machine do not
    // count.
    let reps = 10;
    let one = cpu_seconds(libc::RUSAGE_THREAD);
    for _ in 0..reps {
        simulate(
            &d.last.config,
            &record,
            &d.last.initial,
            Options::default().rtol,
        )
        .expect("the final model simulates");
    }
    let per_simulation = (cpu_seconds(libc::RUSAGE_THREAD) - one) / reps as f64;
    println!();
    println!(
        "profile: {:.2} ms of CPU per simulation (serial); {in_jacobians} simulations ({:.0} %) for \
         forward-difference Jacobian columns; CPU {:.1} s = {:.2} x wall; {:.1} s of CPU in \
         simulations ({:.0} % of it)",
        1e3 * per_simulation,
        100.0 * in_jacobians as f64 / total as f64,
        cpu,
        cpu / wall,
        per_simulation * total as f64,
        100.0 * per_simulation * total as f64 / cpu
    );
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

/// User + system CPU time so far of this process (`RUSAGE_SELF`) or of
/// the calling thread (`RUSAGE_THREAD`), s (getrusage).
fn cpu_seconds(who: libc::c_int) -> f64 {
    // SAFETY: getrusage writes the struct it is handed; zeroed is a valid
    // start for a plain C struct.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(who, &mut u) } != 0 {
        return f64::NAN;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}
