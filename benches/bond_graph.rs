//! The full bond-graph TRMS (`bond_graph::trms`, 61 states) beside the
//! reduced model (8 states), in process (not through the C API: the FMU
//! does not run the full model yet).
//!
//! `cargo bench --bench bond_graph`: 60 s of Um = 1.2 + sin(2 pi 0.16 t),
//! Ut = 0.6 sin(2 pi 0.08 t), sampled and held at 10 ms (the inputs
//! change at every step), default tolerance 1e-6; and the cost of one
//! right-hand side and one exact Jacobian of the full model. The minimum
//! of `TRMS_BENCH_REPS` repetitions (default 3) is reported. The full
//! model's accuracy is its largest deviation in pitch and yaw at the
//! communication points from the same inputs integrated with rtol and
//! every absolute tolerance at 1e-10.
//! `TRMS_BENCH_PROFILE=full` runs the full model's default run once and
//! nothing else (for `valgrind --tool=callgrind`).

use std::time::Instant;

use trms::bond_graph::trms::{FullSimulation, FullTrms, PadValues, FULL_STATES};
use trms::bond_graph::GraphOde;
use trms::plant::interface::clamp_command;
use trms::plant::{Effects, Parameters, Plant};
use trms::simulation::{Simulation, DEFAULT_TOLERANCE};
use trms::solver::{Rosenbrock, SolverSettings};

const DURATION: f64 = 60.0;
const H: f64 = 0.01;
/// Tolerance of the full model's reference run.
const REFERENCE_TOLERANCE: f64 = 1e-10;

fn inputs(t: f64) -> [f64; 2] {
    let w = 2.0 * std::f64::consts::PI;
    [1.2 + (w * 0.16 * t).sin(), 0.6 * (w * 0.08 * t).sin()]
}

fn reps() -> usize {
    std::env::var("TRMS_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
}

fn best<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut out = None;
    let mut best = f64::INFINITY;
    for _ in 0..reps() {
        let t0 = Instant::now();
        let r = f();
        best = best.min(t0.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("at least one repetition"))
}

fn main() {
    let steps = (DURATION / H).round() as usize;
    let (t_red, (pitch_r, st_r)) = best(|| {
        let plant = Plant::new(Parameters::default(), Effects::default()).expect("defaults");
        let mut sim = Simulation::at_rest(plant, DEFAULT_TOLERANCE).expect("defaults");
        for k in 0..steps {
            let [um, ut] = inputs(k as f64 * H);
            sim.set_inputs(um, ut).expect("in range");
            sim.step(H).expect("integrates");
        }
        (sim.outputs().pitch, sim.statistics())
    });
    let model = FullTrms::new(
        &Parameters::default(),
        Effects::default(),
        PadValues::default(),
    )
    .expect("assembles");
    // Pitch and yaw at every communication point (read as an FMU's
    // master would: the outputs after each step).
    let run_full = |rtol: f64| {
        let mut sim = FullSimulation::at_rest(model.clone(), rtol).expect("valid tolerance");
        let mut out = Vec::with_capacity(steps);
        for k in 0..steps {
            let [um, ut] = inputs(k as f64 * H);
            sim.set_inputs(um, ut);
            sim.step(H).expect("integrates");
            let y = sim.outputs();
            out.push([y.pitch, y.yaw]);
        }
        (sim.outputs().pitch, sim.statistics(), out)
    };
    if std::env::var("TRMS_BENCH_PROFILE").as_deref() == Ok("full") {
        // One run of the full model only, for valgrind --tool=callgrind
        // (instructions per communication step = total / 6000).
        let (_, st, _) = run_full(DEFAULT_TOLERANCE);
        println!("full model, one run: {st:?}");
        return;
    }
    let (t_full, (pitch_f, st_f, path)) = best(|| run_full(DEFAULT_TOLERANCE));
    // Accuracy: the same run against the full model itself at a tight
    // tolerance (the error of the default run, not a model gap).
    let reference = {
        // Rodas4 on the graph directly, with rtol and every absolute
        // tolerance (momenta, angles, pad forces) at 1e-10.
        let eq = model.equations();
        let atol = model.tolerances(REFERENCE_TOLERANCE, REFERENCE_TOLERANCE);
        let settings = SolverSettings {
            rtol: REFERENCE_TOLERANCE,
            atol,
            ..SolverSettings::default()
        };
        let mut solver = Rosenbrock::<FULL_STATES>::new(settings).expect("valid settings");
        let (mut x, mut ws) = (model.rest_state(), eq.workspace());
        let mut out = Vec::with_capacity(steps);
        for k in 0..steps {
            let t = k as f64 * H;
            let u = inputs(t).map(|v| clamp_command(v).0);
            let ode = GraphOde::<FULL_STATES>::new(eq, &u, ws);
            solver
                .integrate(&ode, t, &mut x, t + H)
                .expect("integrates");
            ws = ode.into_workspace();
            let y = model.outputs(&x, u, &mut ws);
            out.push([y.pitch, y.yaw]);
        }
        out
    };
    let mut worst = [0.0f64; 2];
    for (a, b) in path.iter().zip(&reference) {
        for k in 0..2 {
            worst[k] = worst[k].max((a[k] - b[k]).abs());
        }
    }
    let eq = model.equations();
    let x = model.rest_state();
    let mut ws = eq.workspace();
    let n = FULL_STATES;
    let (mut dx, mut jx, mut ju) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; 2 * n]);
    let calls = 2000;
    let u = [1.0, 0.5];
    // The integrator's paths (what a Rodas4 step calls): the rates alone
    // and the Jacobian's structural nonzeros.
    let (t_rhs, _) = best(|| {
        for _ in 0..calls {
            eq.rates_only(x.as_slice(), &u, &mut ws, &mut dx);
        }
    });
    let mut jac = vec![0.0; n * n];
    let (t_entries, _) = best(|| {
        for _ in 0..calls {
            eq.jacobian_entries(x.as_slice(), &u, &mut ws, |i, j, g| {
                if j < n {
                    jac[i * n + j] = g;
                }
            });
        }
    });
    // Every bond variable, and every bond variable's gradient with the
    // dense Jacobians (for power audits and outputs).
    let (t_all, _) = best(|| {
        for _ in 0..calls {
            eq.rates(x.as_slice(), &u, &mut ws, &mut dx);
        }
    });
    let (t_jac, _) = best(|| {
        for _ in 0..calls {
            eq.jacobian(x.as_slice(), &u, &mut ws, &mut dx, &mut jx, &mut ju);
        }
    });
    println!("| model | states | wall time for {DURATION} s | x real time | internal steps | rejected | steps per 10 ms | final pitch (rad) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (name, states, t, st, p) in [
        ("reduced", 8, t_red, st_r, pitch_r),
        ("full", FULL_STATES, t_full, st_f, pitch_f),
    ] {
        println!(
            "| {name} | {states} | {t:.3} s | {:.0} | {} | {} | {:.2} | {p:.5} |",
            DURATION / t,
            st.steps,
            st.rejected,
            st.steps as f64 / steps as f64
        );
    }
    let us = |t: f64| 1e6 * t / calls as f64;
    println!(
        "full model: {} elements, {} bonds, {} stored partials; integrator's rhs {:.1} us, \
         Jacobian entries {:.1} us; all bond variables {:.1} us, dense Jacobians with all bond gradients {:.1} us",
        eq.graph().elements().len(),
        eq.graph().bonds().len(),
        eq.stored_partials(),
        us(t_rhs),
        us(t_entries),
        us(t_all),
        us(t_jac)
    );
    println!(
        "full model at rtol {DEFAULT_TOLERANCE:e} against itself at rtol = atol = {REFERENCE_TOLERANCE:e}: \
         max |d pitch| {:.2e} rad, max |d yaw| {:.2e} rad over the {steps} communication points",
        worst[0], worst[1]
    );
}
