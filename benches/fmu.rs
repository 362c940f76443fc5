//! The FMU's speed and accuracy through the FMI 2.0 C API.
//!
//! `cargo bench --bench fmu` (after `cargo fmu`):
//! loads `target/fmu/TRMS.fmu`'s binary with dlopen, as an importer does,
//! and times 100 s of simulated time per case. Prints the tables and
//! writes `target/bench/fmu.json` plus the reference trajectories
//! (`target/bench/reference_{step,sine}.csv`) that `scripts/bench/run.py`
//! measures scipy and fmpy against.
//!
//! Environment: `TRMS_FMU` (another FMU file), `TRMS_BENCH_REPS`
//! (repetitions per timing, the minimum is reported; default 5),
//! `TRMS_BENCH_OUT` (output directory, default `target/bench`).

mod common;

use std::fmt::Write as _;
use std::path::PathBuf;

use common::*;
use trms::simulation::DEFAULT_TOLERANCE;
use trms::solver::Statistics;

/// One measured configuration.
struct Row {
    signal: Signal,
    drive: Drive,
    h: f64,
    rtol: Option<f64>,
    seconds: f64,
    stats: Statistics,
    /// Error against the same case by Rodas4 at rtol 1e-12 (integration
    /// error only).
    solver_error: f64,
    /// Error against the exact-input solution (integration + input holding
    /// or ramping).
    exact_error: f64,
    /// Whether the in-process mirror reproduced the FMU's trajectory bit for bit.
    identical: bool,
}

impl Row {
    fn steps(&self) -> f64 {
        (HORIZON / self.h).round()
    }
    fn rtf(&self) -> f64 {
        HORIZON / self.seconds
    }
    fn us_per_step(&self) -> f64 {
        self.seconds / self.steps() * 1e6
    }
    fn per_step(&self, v: u64) -> f64 {
        v as f64 / self.steps()
    }
    fn json(&self) -> String {
        format!(
            "{{\"signal\":\"{}\",\"drive\":\"{}\",\"h\":{:e},\"rtol\":{:e},\"seconds\":{:e},\"rtf\":{:e},\"us_per_step\":{:e},\"internal_steps\":{},\"rejected\":{},\"rhs\":{},\"jacobians\":{},\"lu\":{},\"solver_error\":{:e},\"exact_error\":{:e},\"bit_identical\":{}}}",
            self.signal.name(),
            self.drive.name(),
            self.h,
            self.rtol.unwrap_or(DEFAULT_TOLERANCE),
            self.seconds,
            self.rtf(),
            self.us_per_step(),
            self.stats.steps,
            self.stats.rejected,
            self.stats.rhs_evaluations,
            self.stats.jacobian_evaluations,
            self.stats.lu_decompositions,
            self.solver_error,
            self.exact_error,
            self.identical
        )
    }
}

struct Bench {
    fmu: Fmu,
    reps: usize,
    exact: [Vec<[f64; 2]>; 2],
}

impl Bench {
    fn exact(&self, s: Signal) -> &[[f64; 2]] {
        &self.exact[(s == Signal::Sine) as usize]
    }

    /// Times the case through the C API, counts its work in-process (and
    /// checks the two trajectories are bit-identical), and measures its
    /// errors (the solver error only when `solver_error`: it needs a
    /// 1e-12 run of the same case).
    fn row(
        &self,
        signal: Signal,
        drive: Drive,
        h: f64,
        rtol: Option<f64>,
        solver_error: bool,
    ) -> Row {
        let reps = if h < 5e-3 {
            self.reps.div_ceil(2)
        } else {
            self.reps
        };
        let (traj, seconds) = self.fmu.timed(signal, drive, h, rtol, reps);
        let (mirror_traj, stats) = mirror(
            &self.fmu.config,
            signal,
            drive,
            h,
            rtol.unwrap_or(DEFAULT_TOLERANCE),
        );
        let identical = traj.len() == mirror_traj.len()
            && traj
                .iter()
                .zip(&mirror_traj)
                .all(|(a, b)| a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits());
        let solver_error = if solver_error {
            let reference = input_reference(&self.fmu.config, signal, Some(drive), h);
            let every = (GRID / h).round() as usize;
            let grid: Vec<_> = reference
                .iter()
                .skip(every - 1)
                .step_by(every)
                .copied()
                .collect();
            max_error(&traj, h, &grid)
        } else {
            f64::NAN
        };
        Row {
            signal,
            drive,
            h,
            rtol,
            seconds,
            stats,
            solver_error,
            exact_error: max_error(&traj, h, self.exact(signal)),
            identical,
        }
    }
}

fn write_reference(dir: &std::path::Path, name: &str, r: &[[f64; 2]]) {
    let mut s = String::from("time,pitch,yaw\n");
    for (k, p) in r.iter().enumerate() {
        writeln!(s, "{:.2},{:e},{:e}", (k + 1) as f64 * GRID, p[0], p[1]).unwrap();
    }
    std::fs::write(dir.join(format!("reference_{name}.csv")), s).unwrap();
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is taken from argv.
    let reps = std::env::var("TRMS_BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5usize);
    let out_dir = std::env::var_os("TRMS_BENCH_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("target/bench")
        });
    std::fs::create_dir_all(&out_dir).unwrap();
    let path = fmu_path();
    println!("FMU: {}", path.display());
    let fmu = Fmu::load(&path);
    if let Ok(case) = std::env::var("TRMS_BENCH_PROFILE") {
        // One run of one case, for valgrind --tool=callgrind: e.g.
        // TRMS_BENCH_PROFILE=step,held,0.01 (the loop runs 100 s / h times).
        let f: Vec<&str> = case.split(',').collect();
        if f[0] == "pid-errors" {
            // TRMS_BENCH_PROFILE=pid-errors: the PID loop's growth of
            // differences against the Rodas4 rtol 1e-12 closed loop.
            println!(
                "{:>6} {:>12} {:>12} {:>12}",
                "h", "err 10 s", "err 30 s", "err 100 s"
            );
            for h in [1e-2, 1e-3] {
                let reference = input_reference(&fmu.config, Signal::Sine, None, h);
                let (traj, _) = fmu.pid(h, None);
                let e = [10.0, 30.0, HORIZON].map(|t| max_error_until(&traj, &reference, h, t));
                println!(
                    "{:>4}ms {:>12.1e} {:>12.1e} {:>12.1e}",
                    h * 1e3,
                    e[0],
                    e[1],
                    e[2]
                );
            }
            return;
        }
        if f[0] == "pid" || f[0] == "peer-pid" || f[0] == "peer-held" {
            // TRMS_BENCH_PROFILE=pid,0.01 | peer-pid,0.01 | peer-held,0.01
            let h = f[1].parse().unwrap();
            let peer = (f[0] != "pid").then(|| Fmu::load(&build_peer(&out_dir)));
            let which = peer.as_ref().unwrap_or(&fmu);
            let s = if f[0] == "peer-held" {
                which.run(Signal::Sine, Drive::Held, h, None).1
            } else {
                which.pid(h, None).1
            };
            println!("{case}: {s} s");
            return;
        }
        if f[0] == "full" {
            // TRMS_BENCH_PROFILE=full,sine,0.01: the 61-state model, held
            // inputs changing every step.
            let signal = if f[1] == "step" {
                Signal::Step
            } else {
                Signal::Sine
            };
            let h = f[2].parse().unwrap();
            let (_, s) = fmu.run_model(Some(c"full"), signal, Drive::Held, h, None);
            println!("{case}: {s} s");
            return;
        }
        let signal = if f[0] == "step" {
            Signal::Step
        } else {
            Signal::Sine
        };
        let drive = match f[1] {
            "held" => Drive::Held,
            "slopes" => Drive::Slopes,
            _ => Drive::Secant,
        };
        let (_, s) = fmu.run(signal, drive, f[2].parse().unwrap(), None);
        println!("{case}: {s} s");
        return;
    }

    // References: the exact-input solution at rtol 1e-12, and at 1e-11 to
    // show how far the reference itself is from converged.
    let exact = [Signal::Step, Signal::Sine].map(|s| exact_reference(&fmu.config, s, 1e-12));
    let mut reference_spread = Vec::new();
    for (k, s) in [Signal::Step, Signal::Sine].into_iter().enumerate() {
        let looser = exact_reference(&fmu.config, s, 1e-11);
        reference_spread.push(max_error(&looser, GRID, &exact[k]));
        write_reference(&out_dir, s.name(), &exact[k]);
    }
    // The step through the C API at 1e-12 against the library's exact-input
    // reference (the same equations, another call path).
    let (step_api, _) = fmu.run(Signal::Step, Drive::Held, GRID, Some(1e-12));
    let step_api_vs_lib = max_error(&step_api, GRID, &exact[0]);
    let bench = Bench { fmu, reps, exact };

    println!(
        "reference: exact input, library Rodas4 at rtol 1e-12; |ref(1e-11) - ref(1e-12)| = {:.1e} (step), {:.1e} (sine) rad; step through the C API at 1e-12 vs library: {:.1e} rad",
        reference_spread[0], reference_spread[1], step_api_vs_lib
    );

    // Main table: the cases at the default tolerance.
    let cases = [
        (Signal::Step, Drive::Held, 1e-2),
        (Signal::Step, Drive::Held, 1e-3),
        (Signal::Sine, Drive::Held, 1e-2),
        (Signal::Sine, Drive::Held, 1e-3),
        (Signal::Sine, Drive::Slopes, 1e-2),
        (Signal::Sine, Drive::Slopes, 1e-3),
        (Signal::Sine, Drive::Secant, 1e-2),
        (Signal::Sine, Drive::Secant, 1e-3),
    ];
    println!("\n== FMU through the C API (dlopen), 100 s simulated, default rtol {DEFAULT_TOLERANCE:e}, min of {reps} runs");
    println!(
        "{:<6} {:<6} {:>6} {:>12} {:>11} {:>9} {:>9} {:>9} {:>11} {:>11} {:>5}",
        "input",
        "drive",
        "h",
        "real-time x",
        "us/doStep",
        "steps/cs",
        "rej/cs",
        "rhs/cs",
        "solver err",
        "exact err",
        "bits"
    );
    let mut rows = Vec::new();
    for (s, d, h) in cases {
        let r = bench.row(s, d, h, None, true);
        println!(
            "{:<6} {:<6} {:>4}ms {:>12.0} {:>11.3} {:>9.2} {:>9.3} {:>9.2} {:>11.1e} {:>11.1e} {:>5}",
            s.name(),
            d.name(),
            h * 1e3,
            r.rtf(),
            r.us_per_step(),
            r.per_step(r.stats.steps),
            r.per_step(r.stats.rejected),
            r.per_step(r.stats.rhs_evaluations),
            r.solver_error,
            r.exact_error,
            if r.identical { "same" } else { "DIFF" }
        );
        rows.push(r);
    }
    println!("(cs = communication step; rhs excludes the analytic Jacobian, one per internal step; 'bits': the in-process Simulation that gave the counts reproduced the FMU's trajectory bit for bit)");
    let (held, ramp, secant) = (&rows[2], &rows[4], &rows[6]);
    println!(
        "input interpolation, sine at 10 ms: error vs exact input {:.2e} rad held, {:.2e} rad with exact slopes ({:.1}x smaller), {:.2e} rad with secant slopes ({:.1}x smaller)",
        held.exact_error,
        ramp.exact_error,
        held.exact_error / ramp.exact_error,
        secant.exact_error,
        held.exact_error / secant.exact_error
    );

    // Inputs that change at every communication point: the held sine and
    // the PID loop, TRMS.fmu beside the plain RK4 C FMU (benches/peer),
    // both through the same loader and loop, against Rodas4 at 1e-12 in the
    // same loop.
    let peer = Fmu::load(&build_peer(&out_dir));
    println!("\n== inputs changing at every communication point: TRMS.fmu vs the RK4 peer (C, 0.25 ms substeps), 100 s, min of {reps} runs");
    println!(
        "{:<5} {:<8} {:>6} {:>12} {:>11} {:>12} {:>12} {:>12} {:>14}",
        "case",
        "FMU",
        "h",
        "real-time x",
        "us/doStep",
        "err 10 s",
        "err 30 s",
        "err 100 s",
        "TRMS/peer speed"
    );
    let mut changing = Vec::new();
    for h in [1e-2, 1e-3] {
        for pid in [false, true] {
            let reference = input_reference(
                &bench.fmu.config,
                Signal::Sine,
                (!pid).then_some(Drive::Held),
                h,
            );
            let mut times = [0.0; 2];
            for (j, f) in [&bench.fmu, &peer].into_iter().enumerate() {
                let reps = if h < 5e-3 { reps.div_ceil(2) } else { reps };
                let mut best = f64::INFINITY;
                let mut traj = Vec::new();
                for _ in 0..reps.max(1) {
                    let (tr, s) = if pid {
                        f.pid(h, None)
                    } else {
                        f.run(Signal::Sine, Drive::Held, h, None)
                    };
                    best = best.min(s);
                    traj = tr;
                }
                times[j] = best;
                let e10 = max_error_until(&traj, &reference, h, 10.0);
                let e30 = max_error_until(&traj, &reference, h, 30.0);
                let e100 = max_error_until(&traj, &reference, h, HORIZON);
                let name = ["TRMS", "RK4 peer"][j];
                let case = if pid { "pid" } else { "sine" };
                let ratio = if j == 1 {
                    format!("{:.2}x", times[1] / times[0])
                } else {
                    String::new()
                };
                println!(
                    "{:<5} {:<8} {:>4}ms {:>12.0} {:>11.3} {:>12.1e} {:>12.1e} {:>12.1e} {:>14}",
                    case,
                    name,
                    h * 1e3,
                    HORIZON / best,
                    best / (HORIZON / h) * 1e6,
                    e10,
                    e30,
                    e100,
                    ratio
                );
                changing.push(format!(
                    "{{\"case\":\"{case}\",\"fmu\":\"{name}\",\"h\":{h:e},\"seconds\":{best:e},\"rtf\":{:e},\"error_10s\":{e10:e},\"error_30s\":{e30:e},\"error_100s\":{e100:e}}}",
                    HORIZON / best
                ));
            }
        }
    }
    println!("(errors: max |d pitch|, |d yaw| over the communication points, rad, against the full plant by Rodas4 at rtol 1e-12 with the same held inputs or in the same closed loop; TRMS/peer speed = peer time / TRMS time, same process)");

    // The communication steps a master may pick for a target accuracy
    // (run.py matches scipy's tolerance to these errors).
    println!("\n== sine with slopes, default rtol: error against communication step");
    println!(
        "{:>6} {:>12} {:>11} {:>9} {:>11}",
        "h", "real-time x", "us/doStep", "steps/cs", "exact err"
    );
    let mut ladder = Vec::new();
    for h in [1e-2, 5e-3, 2e-3, 1e-3] {
        let r = bench.row(Signal::Sine, Drive::Slopes, h, None, false);
        println!(
            "{:>4}ms {:>12.0} {:>11.3} {:>9.2} {:>11.1e}",
            h * 1e3,
            r.rtf(),
            r.us_per_step(),
            r.per_step(r.stats.steps),
            r.exact_error
        );
        ladder.push(r);
    }

    // Work-precision: error against cost over tolerances.
    println!("\n== work-precision of the FMU's Rodas4 (error vs exact input; cost for 100 s)");
    println!(
        "{:<6} {:<6} {:>6} {:>7} {:>11} {:>10} {:>9} {:>9}",
        "input", "drive", "h", "rtol", "exact err", "ms/100s", "steps/cs", "rhs/cs"
    );
    let mut wp = Vec::new();
    for (s, d, h) in [
        (Signal::Step, Drive::Held, 1e-2),
        (Signal::Sine, Drive::Slopes, 1e-2),
        (Signal::Sine, Drive::Slopes, 1e-3),
    ] {
        for e in 3..=10 {
            let rtol = 10f64.powi(-e);
            let r = bench.row(s, d, h, Some(rtol), false);
            println!(
                "{:<6} {:<6} {:>4}ms {:>7.0e} {:>11.1e} {:>10.3} {:>9.2} {:>9.2}",
                s.name(),
                d.name(),
                h * 1e3,
                rtol,
                r.exact_error,
                r.seconds * 1e3,
                r.per_step(r.stats.steps),
                r.per_step(r.stats.rhs_evaluations)
            );
            wp.push(r);
        }
    }

    // The full 61-state model (`model = full`) in the same loop as the
    // reduced model's rows above: inputs changing at every 10 ms step
    // (the held sine), and the step. Error: against the reduced model's
    // exact-input reference, i.e. model gap (the pads' compliance) plus
    // integration error.
    println!("\n== model = full (61-state bond graph) beside model = reduced, through the C API, 100 s, min of {reps} runs");
    println!(
        "{:<5} {:<8} {:>6} {:>12} {:>11} {:>14}",
        "case", "model", "h", "real-time x", "us/doStep", "|full-reduced|"
    );
    let mut full_rows = Vec::new();
    for signal in [Signal::Sine, Signal::Step] {
        let h = 1e-2;
        let mut traj = [Vec::new(), Vec::new()];
        for (j, model) in [None, Some(c"full")].into_iter().enumerate() {
            let reps = if model.is_some() { reps.min(3) } else { reps };
            let mut best = f64::INFINITY;
            for _ in 0..reps.max(1) {
                let (tr, s) = bench.fmu.run_model(model, signal, Drive::Held, h, None);
                best = best.min(s);
                traj[j] = tr;
            }
            let name = ["reduced", "full"][j];
            let gap = if j == 1 {
                max_error(&traj[1], h, &traj[0])
            } else {
                0.0
            };
            println!(
                "{:<5} {:<8} {:>4}ms {:>12.1} {:>11.1} {:>14.1e}",
                signal.name(),
                name,
                h * 1e3,
                HORIZON / best,
                best / (HORIZON / h) * 1e6,
                gap
            );
            full_rows.push(format!(
                "{{\"case\":\"{}\",\"model\":\"{name}\",\"h\":{h:e},\"seconds\":{best:e},\"rtf\":{:e},\"gap\":{gap:e}}}",
                signal.name(),
                HORIZON / best
            ));
        }
    }

    let list = |v: &[Row]| v.iter().map(Row::json).collect::<Vec<_>>().join(",\n  ");
    let json = format!(
        "{{\"fmu\":\"{}\",\"reps\":{reps},\"reference_spread\":[{:e},{:e}],\"step_api_vs_library\":{:e},\n\"cases\":[\n  {}],\n\"ladder\":[\n  {}],\n\"work_precision\":[\n  {}],\n\"changing_inputs\":[\n  {}],\n\"full_model\":[\n  {}]}}\n",
        path.display(),
        reference_spread[0],
        reference_spread[1],
        step_api_vs_lib,
        list(&rows),
        list(&ladder),
        list(&wp),
        changing.join(",\n  "),
        full_rows.join(",\n  ")
    );
    std::fs::write(out_dir.join("fmu.json"), json).unwrap();
    println!("\nwrote {}", out_dir.join("fmu.json").display());
}
