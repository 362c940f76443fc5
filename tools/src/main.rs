//! `trms`: the command line of the TRMS plant model. It drives the same
//! `simulation` and `plant` as the FMU.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

use trms::bond_graph::trms::{FullSimulation, FullTrms};
use trms::config::Config;
use trms::simulation::{Simulation, DEFAULT_TOLERANCE};
use trms_tools::experiment::{self, InputSignal, Motor, Sample};
use trms_tools::plot::{Figure, Panel, Series};

/// The twin-rotor MIMO system (Feedback Instruments 33-220) plant model:
/// simulate it, compare it with measured records and calibrate it, trim
/// and linearize it, draw its bond graph. (The FMUs are built by the
/// packaging binary, `cargo fmu`.)
#[derive(Parser)]
#[command(name = "trms", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a step, a sine or a CSV input table; write CSV and a PNG plot.
    Simulate(SimulateArgs),
    /// Compare the model with a measured record, name and add the missing effects.
    Diagnose(DiagnoseArgs),
    /// The steady state and commands that hold a pitch and yaw (or where given commands settle).
    Trim(TrimArgs),
    /// A, B, C, D at rest, at a trim point or at a given state; modes; JSON and MAT files.
    Linearize(LinearizeArgs),
    /// Print a bond graph (the full TRMS, or a TOML description) as
    /// Graphviz DOT with its causal strokes.
    Graph(GraphArgs),
    /// The full model's gap to the reduced one (pitch and yaw RMSE and
    /// maximum) as the pads stiffen: what the joints' compliance does.
    Gap(GapArgs),
}

#[derive(Args)]
struct GapArgs {
    /// Pad settings, comma-separated: presets soft (x0.1), paper or
    /// default (x1), stiff (x10), stiffer (x100), or factors (e.g. 1,10,100),
    /// each scaling all four pad values of --config's [pads] (default: the
    /// bond-graph paper's Cp, Rp).
    #[arg(long, default_value = "paper,stiff,stiffer")]
    pads: String,
    /// Cases, comma-separated: step-main (Um = 1.2 V, 60 s), step-tail
    /// (Ut = 1.0 V, 60 s), sine-main (Um 1.5 V 0.16 Hz, 100 s), sine-tail
    /// (Ut 0.6 V 0.08 Hz, 150 s).
    #[arg(long, default_value = "step-main,sine-main")]
    cases: String,
    /// Replaces every case's duration, s (a quicker look).
    #[arg(long)]
    duration: Option<f64>,
    /// Output interval and communication step, s (inputs held over it).
    #[arg(long, default_value_t = 0.01)]
    interval: f64,
    /// Relative tolerance of both integrators, in [1e-12, 1e-2] (the gap
    /// must stand above it: 1e-8 resolves pads 100 times the paper's).
    #[arg(long, default_value_t = 1e-8)]
    tolerance: f64,
    /// Model configuration (as for `simulate --config`; its [pads] are
    /// the factors' base).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Also write the table as CSV (full precision).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct GraphArgs {
    /// Write Graphviz DOT (render with `dot -Tpng`): every element, one
    /// cluster per sub-model, with the causal strokes.
    #[arg(long, conflicts_with = "words")]
    dot: bool,
    /// Write the word-level Graphviz DOT: the sub-models as nodes and the
    /// bonds between them (render with `dot -Tpng`).
    #[arg(long)]
    words: bool,
    /// A bond graph in the TOML format of `bond_graph::text`; absent,
    /// the full TRMS with the parameters and effects of --config.
    #[arg(long, value_name = "FILE")]
    file: Option<PathBuf>,
    /// Model configuration for the full TRMS (as for `simulate --config`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Output file (default: standard output).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModelChoice {
    /// docs/model.md's reduced model (constraints imposed exactly; 8 states).
    Reduced,
    /// The bond-graph paper's full bond graph: rigid bodies joined by stiff pads (61 states).
    Full,
}

#[derive(Clone, Copy, ValueEnum)]
enum SignalKind {
    /// A constant command from t = 0.
    Step,
    /// amplitude * sin(2 pi f t), held over each output interval.
    Sine,
}

#[derive(Clone, Copy, ValueEnum)]
enum MotorChoice {
    /// Um (main rotor, pitch).
    Main,
    /// Ut (tail rotor, yaw).
    Tail,
    /// Um and Ut alike.
    Both,
}

#[derive(Args)]
struct SimulateArgs {
    /// The generated signal (ignored with --inputs).
    #[arg(long, value_enum, default_value = "step")]
    signal: SignalKind,
    /// Which motor the generated signal drives.
    #[arg(long, value_enum, default_value = "main")]
    motor: MotorChoice,
    /// Step level or sine amplitude, V (commands are clamped to [-2.5, 2.5] V).
    #[arg(long, default_value_t = 1.2, allow_negative_numbers = true)]
    amplitude: f64,
    /// Sine frequency, Hz.
    #[arg(long, default_value_t = 0.16)]
    frequency: f64,
    /// Inputs from a CSV file with header `time,Um,Ut` (other columns
    /// ignored), each row held until the next, as a co-simulation master
    /// holds inputs over a step. The run starts at t = 0; before the
    /// first row's time, the first row applies.
    #[arg(long, value_name = "FILE")]
    inputs: Option<PathBuf>,
    /// Simulated time, s (default: 60, or the last row's time with --inputs).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Output interval and communication step, s.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    interval: f64,
    /// Model configuration (TOML: [parameters] by docs/model.md names, [effects] by id, [pads] for --model full).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Relative tolerance of the stiff integrator, in [1e-12, 1e-2].
    #[arg(long, default_value_t = DEFAULT_TOLERANCE)]
    tolerance: f64,
    /// Which model to simulate.
    #[arg(long, value_enum, default_value = "reduced")]
    model: ModelChoice,
    /// Output CSV; the plot is written beside it with the extension .png.
    #[arg(long, value_name = "FILE", default_value = "results/simulation.csv")]
    out: PathBuf,
    /// The record whose offsets to replay with, where --config has
    /// per-record offsets (`[record.offsets."NAME"]` tables, as the
    /// calibrated.toml of a diagnosis of several records): NAME as given
    /// to `trms diagnose`, or its file name. Default: the --inputs file's.
    #[arg(long, value_name = "NAME")]
    record: Option<String>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate(&args),
        Command::Diagnose(args) => diagnose(&args),
        Command::Trim(args) => trim(&args),
        Command::Linearize(args) => linearize(&args),
        Command::Graph(args) => graph(&args),
        Command::Gap(args) => gap(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("trms: error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn load_config(path: Option<&Path>) -> Result<Config, String> {
    path.map_or(Ok(Config::default()), |p| {
        Config::load(p).map_err(|e| e.to_string())
    })
}

/// A progress line on stderr, redrawn at most every percent, shown only
/// when stderr is a terminal (logs and pipes get the summary alone).
fn progress_bar(label: &str) -> impl FnMut(f64) + '_ {
    let mut last = -1i64;
    let shown = std::io::stderr().is_terminal();
    move |fraction: f64| {
        let percent = (fraction * 100.0).floor() as i64;
        if shown && percent != last {
            last = percent;
            eprint!("\r{label}: {percent:3}%");
            if percent >= 100 {
                eprintln!();
            }
            let _ = std::io::stderr().flush();
        }
    }
}

fn simulate(args: &SimulateArgs) -> Result<(), String> {
    use trms_tools::diagnose::rig;
    let (config, conventions) = match args.config.as_deref() {
        Some(p) => rig::load_config(p)
            .map(|(c, _, r)| (c, r))
            .map_err(|e| e.to_string())?,
        None => (Config::default(), rig::RecordConventions::default()),
    };
    let in_record_units = conventions != rig::RecordConventions::default();
    let conventions = record_offsets(conventions, args)?;
    let motor = match args.motor {
        MotorChoice::Main => Motor::Main,
        MotorChoice::Tail => Motor::Tail,
        MotorChoice::Both => Motor::Both,
    };
    let (signal, default_duration) = match &args.inputs {
        Some(path) => {
            let mut signal = InputSignal::from_csv(path).map_err(|e| e.to_string())?;
            if let InputSignal::Table(rows) = &mut signal {
                // The table is in the rig's units: the [record] table's
                // gains and delay take it to the model's.
                let gains = conventions.given_command_gains()?;
                let time: Vec<f64> = rows.iter().map(|r| r.0).collect();
                let um: Vec<f64> = rows.iter().map(|r| r.1).collect();
                let ut: Vec<f64> = rows.iter().map(|r| r.2).collect();
                let [um, ut] = conventions.commands(&time, &um, &ut, gains);
                for (k, r) in rows.iter_mut().enumerate() {
                    (r.1, r.2) = (um[k], ut[k]);
                }
            }
            let last = match &signal {
                InputSignal::Table(rows) => rows.last().map_or(0.0, |r| r.0),
                _ => 0.0,
            };
            (signal, last)
        }
        None => {
            let amplitude = args.amplitude;
            let signal = match args.signal {
                SignalKind::Step => InputSignal::Step { motor, amplitude },
                SignalKind::Sine => InputSignal::Sine {
                    motor,
                    amplitude,
                    frequency: args.frequency,
                },
            };
            (signal, 60.0)
        }
    };
    for (name, value) in [("amplitude", args.amplitude), ("frequency", args.frequency)] {
        if !value.is_finite() {
            return Err(format!("--{name} {value} is not a finite number"));
        }
    }
    let duration = args.duration.unwrap_or(default_duration);
    let plant = config.plant().map_err(|e| e.to_string())?;
    let started = std::time::Instant::now();
    let progress = progress_bar("simulating");
    let (samples, stats) = match args.model {
        ModelChoice::Reduced => {
            let mut sim = Simulation::at_rest(plant, args.tolerance).map_err(|e| e.to_string())?;
            let samples = experiment::run(&mut sim, &signal, duration, args.interval, progress)
                .map_err(|e| e.to_string())?;
            (samples, sim.statistics())
        }
        ModelChoice::Full => {
            let model = FullTrms::new(plant.parameters(), plant.effects(), config.pads)
                .map_err(|e| e.to_string())?;
            let mut sim =
                FullSimulation::at_rest(model, args.tolerance).map_err(|e| e.to_string())?;
            let samples = experiment::run(&mut sim, &signal, duration, args.interval, progress)
                .map_err(|e| e.to_string())?;
            (samples, sim.statistics())
        }
    };
    let elapsed = started.elapsed().as_secs_f64();
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    experiment::write_csv(&args.out, &samples).map_err(|e| e.to_string())?;
    let png = args.out.with_extension("png");
    response_figure(&samples, &describe(&signal))
        .save_png(&png)
        .map_err(|e| e.to_string())?;
    let last = samples.last().map(|s| s.outputs).unwrap_or_default();
    eprintln!(
        "simulated {duration} s in {elapsed:.3} s ({:.0}x real time), {} internal steps, {} rejected",
        duration / elapsed.max(1e-9),
        stats.steps,
        stats.rejected
    );
    eprintln!(
        "final: pitch {:.4} rad, yaw {:.4} rad, omega_main {:.1} rad/s, omega_tail {:.1} rad/s",
        last.pitch, last.yaw, last.omega_main, last.omega_tail
    );
    eprintln!("wrote {} and {}", args.out.display(), png.display());
    if in_record_units {
        let rest_pitch = plant_rest_pitch(&config)?;
        let path = args.out.with_extension("record.csv");
        let text = conventions
            .replay_csv(&samples, rest_pitch)
            .map_err(|e| e.to_string())?;
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!(
            "wrote {} (time,Um,Ut,pitch,yaw in the record's units of the [record] table)",
            path.display()
        );
    }
    Ok(())
}

/// The conventions with the offsets of the record `--record` names (or
/// the `--inputs` file, if a `[record.offsets."NAME"]` table matches it)
/// in place of the `[record]` table's.
fn record_offsets(
    conventions: trms_tools::diagnose::rig::RecordConventions,
    args: &SimulateArgs,
) -> Result<trms_tools::diagnose::rig::RecordConventions, String> {
    let names = || {
        conventions
            .per_record
            .iter()
            .map(|r| format!("{:?}", r.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match (&args.record, &args.inputs) {
        (Some(name), _) => conventions.for_record(name).ok_or_else(|| {
            format!(
                "--record {name}: the configuration has no [record.offsets] table of that name \
                 (it has: {})",
                if conventions.per_record.is_empty() {
                    "none".to_string()
                } else {
                    names()
                }
            )
        }),
        (None, Some(path)) if !conventions.per_record.is_empty() => {
            let name = path.display().to_string();
            Ok(match conventions.for_record(&name) {
                Some(c) => {
                    eprintln!("replaying with the offsets of {name} ([record.offsets])");
                    c
                }
                None => {
                    eprintln!(
                        "no [record.offsets] table for {name} (there are: {}): the [record] \
                         table's offsets, the first record's; choose one with --record NAME",
                        names()
                    );
                    conventions
                }
            })
        }
        _ => Ok(conventions),
    }
}

fn gap(args: &GapArgs) -> Result<(), String> {
    use trms_tools::gap::{self, GapSettings};
    let config = load_config(args.config.as_deref())?;
    let pads = gap::parse_pads(&args.pads)?;
    let cases = gap::parse_cases(&args.cases)?;
    let started = std::time::Instant::now();
    let rows = gap::gap_table(
        &config,
        &cases,
        &pads,
        GapSettings {
            interval: args.interval,
            rtol: args.tolerance,
            duration: args.duration,
        },
        |done, total, what| {
            eprintln!(
                "[{done}/{total}] {what} ({:.1} s)",
                started.elapsed().as_secs_f64()
            )
        },
    )?;
    print!("{}", gap::markdown(&rows));
    if let Some(path) = &args.out {
        std::fs::write(path, gap::csv(&rows)).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

fn plant_rest_pitch(config: &Config) -> Result<f64, String> {
    Ok(config.plant().map_err(|e| e.to_string())?.rest_state()[0])
}

fn graph(args: &GraphArgs) -> Result<(), String> {
    let eq = match &args.file {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
            trms::bond_graph::text::load(&text).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => {
            let config = load_config(args.config.as_deref())?;
            FullTrms::new(&config.parameters, config.effects, config.pads)
                .map_err(|e| e.to_string())?
                .equations()
                .clone()
        }
    };
    let text = if args.dot {
        trms::bond_graph::dot::to_dot(eq.graph(), Some(eq.causality()))
    } else if args.words {
        trms::bond_graph::dot::to_word_dot(eq.graph())
    } else {
        let g = eq.graph();
        let names: Vec<&str> = eq.states().iter().map(|s| s.name.as_str()).collect();
        format!(
            "{} elements, {} bonds, {} states (integral causality): {}\n(--dot prints the graph, --words its sub-models)\n",
            g.elements().len(),
            g.bonds().len(),
            names.len(),
            names.join(", ")
        )
    };
    match &args.out {
        Some(path) => std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display())),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

fn describe(signal: &InputSignal) -> String {
    let motor = |m: &Motor| match m {
        Motor::Main => "Um",
        Motor::Tail => "Ut",
        Motor::Both => "Um = Ut",
    };
    match signal {
        InputSignal::Step {
            motor: m,
            amplitude,
        } => format!("TRMS: step {} = {amplitude} V", motor(m)),
        InputSignal::Sine {
            motor: m,
            amplitude,
            frequency,
        } => {
            format!("TRMS: sine {} = {amplitude} V at {frequency} Hz", motor(m))
        }
        InputSignal::Table(rows) => format!("TRMS: input table ({} rows)", rows.len()),
    }
}

/// Pitch and yaw, the rotor speeds, and the commands over time.
fn response_figure(samples: &[Sample], caption: &str) -> Figure {
    let series = |name: &str, f: &dyn Fn(&Sample) -> f64| Series {
        name: name.to_string(),
        points: samples.iter().map(|s| (s.time, f(s))).collect(),
        on_top: false,
    };
    Figure {
        caption: caption.to_string(),
        x_label: "time (s)".into(),
        panels: vec![
            Panel {
                title: "angles (rad)".into(),
                series: vec![
                    series("pitch", &|s| s.outputs.pitch),
                    series("yaw", &|s| s.outputs.yaw),
                ],
            },
            Panel {
                title: "rotor speeds relative to the beam (rad/s)".into(),
                series: vec![
                    series("omega_main", &|s| s.outputs.omega_main),
                    series("omega_tail", &|s| s.outputs.omega_tail),
                ],
            },
            Panel {
                title: "commands (V)".into(),
                series: vec![series("Um", &|s| s.um), series("Ut", &|s| s.ut)],
            },
        ],
    }
}

#[derive(Args)]
struct DiagnoseArgs {
    /// Measured record(s) of one rig: CSV with header `time,Um,Ut,pitch,yaw`,
    /// in the model's units (s, V, V, rad, rad) or the rig's, as the
    /// [record] table of --config says (an empty or `nan` angle cell: not
    /// measured there). All are fitted jointly: one parameter set and one
    /// set of effects, each record with its own initial angles and offsets.
    #[arg(required = true)]
    measured: Vec<PathBuf>,
    /// Records never fitted: the report shows how the model before and
    /// after calibration predicts them, and an effect is added only if it
    /// also predicts them better.
    #[arg(long, value_name = "CSV", num_args = 1..)]
    holdout: Vec<PathBuf>,
    /// The model as it stands (TOML, as for `simulate --config`, with
    /// [uncertainty] and [record] tables); absent, the defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Directory for report.md, report.json, calibrated.toml and the PNG plots.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Also package a calibrated FMU (DIR/TRMS.fmu) with the fitted start values.
    #[arg(long)]
    fmu: bool,
}

fn diagnose(args: &DiagnoseArgs) -> Result<(), String> {
    use trms_tools::diagnose::{self, report, rig, Options};
    // The configuration's [uncertainty] table is the diagnosis' prior,
    // its [record] table the record's conventions.
    let (config, uncertainty, conventions) = match args.config.as_deref() {
        Some(p) => rig::load_config(p).map_err(|e| e.to_string())?,
        None => (
            Config::default(),
            Default::default(),
            rig::RecordConventions::default(),
        ),
    };
    let started = std::time::Instant::now();
    let progress = |line: &str| {
        eprintln!("[{:6.1} s] {line}", started.elapsed().as_secs_f64());
    };
    let rtol = Options::default().rtol;
    let fitted: Vec<(String, Vec<[f64; 5]>)> = args
        .measured
        .iter()
        .map(|p| {
            rig::read_rows(p)
                .map(|rows| (p.display().to_string(), rows))
                .map_err(|e| e.to_string())
        })
        .collect::<Result<_, String>>()?;
    let search = conventions.command_gain.contains(&rig::Gain::Estimate);
    if search {
        progress(
            "estimated command gain: searching its sign and magnitude with the given model \
             (25 points of ln |gain| per sign, then golden section)",
        );
    }
    let prepared = rig::prepare(&conventions, &fitted, &config, &uncertainty, rtol)
        .map_err(|e| e.to_string())?;
    if search {
        progress(&format!(
            "command gains to start the fit from: Um {:.4}, Ut {:.4} (model V per record unit)",
            prepared.gain[0], prepared.gain[1]
        ));
    }
    let holdouts: Vec<(String, diagnose::Record)> = args
        .holdout
        .iter()
        .map(|p| {
            let rows = rig::read_rows(p).map_err(|e| e.to_string())?;
            let source = p.display().to_string();
            rig::prepare_like(&conventions, &prepared, &rows, &config)
                .map(|r| (source.clone(), r.named(&source)))
                .map_err(|e| format!("{source}: {e}"))
        })
        .collect::<Result<_, String>>()?;
    if fitted.len() > 1 {
        progress(&format!(
            "fitting {} records jointly ({} rows): one parameter set, each record with its own \
             initial angles and offsets",
            fitted.len(),
            prepared.record.len()
        ));
    }
    let options = Options {
        uncertainty: prepared.uncertainty,
        ..Options::default()
    };
    let record = &prepared.record;
    let d = diagnose::diagnose_with_holdouts(record, &config, &options, &holdouts, &progress)
        .map_err(|e| e.to_string())?;
    let estimated = rig::estimated(&conventions, &prepared, &d);
    let source = fitted
        .iter()
        .map(|(s, _)| s.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let mut written =
        report::write_report(&args.out, &d, record, &source, (&conventions, &estimated))
            .map_err(|e| e.to_string())?;
    if args.fmu {
        let fmu = trms_package::package(&d.last.config, &args.out.join("TRMS.fmu"))
            .map_err(|e| format!("--fmu: {e}"))?;
        written.push(fmu);
    }
    let added: Vec<&str> = d.added.iter().map(|e| e.id()).collect();
    eprintln!(
        "diagnosed in {:.1} s: added [{}]; RMSE pitch {:.2e} -> {:.2e} rad, yaw {:.2e} -> {:.2e} rad",
        started.elapsed().as_secs_f64(),
        added.join(", "),
        d.before[0].rmse,
        d.after[0].rmse,
        d.before[1].rmse,
        d.after[1].rmse
    );
    for h in &d.holdout {
        eprintln!(
            "held out {}: RMSE pitch {:.2e} -> {:.2e} rad, yaw {:.2e} -> {:.2e} rad",
            h.source, h.rmse_before[0], h.rmse_after[0], h.rmse_before[1], h.rmse_after[1]
        );
    }
    for u in &d.unexplained {
        eprintln!("unexplained: {u}");
    }
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// Where to trim or linearize.
#[derive(Args)]
struct PointArgs {
    /// Target pitch, rad (trim by angles; yaw defaults to 0).
    #[arg(long, allow_negative_numbers = true)]
    pitch: Option<f64>,
    /// Target yaw, rad (trim by angles; pitch defaults to the rest pitch).
    #[arg(long, allow_negative_numbers = true)]
    yaw: Option<f64>,
    /// Main command, V: trim to where it settles (or, with --state, the command there).
    #[arg(long, allow_negative_numbers = true)]
    um: Option<f64>,
    /// Tail command, V (as --um).
    #[arg(long, allow_negative_numbers = true)]
    ut: Option<f64>,
    /// A state instead of a trim point: 8 comma-separated values
    /// pitch,yaw,p_theta,p_psi,h_m,h_t,i_m,i_t (SI units).
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    state: Option<String>,
    /// Model configuration (TOML, as for `simulate --config`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

#[derive(Args)]
struct TrimArgs {
    #[command(flatten)]
    point: PointArgs,
}

#[derive(Args)]
struct LinearizeArgs {
    #[command(flatten)]
    point: PointArgs,
    /// The JSON file (A, B, C, D, names, modes).
    #[arg(long, value_name = "FILE", default_value = "results/linear_model.json")]
    json: PathBuf,
    /// The MATLAB MAT file (A, B, C, D, x0, u0, eigenvalues, names).
    #[arg(long, value_name = "FILE", default_value = "results/linear_model.mat")]
    mat: PathBuf,
}

/// The operating point the arguments ask for: a given state, a trim by
/// angles, a trim by commands, or the rest state.
fn operating_point(
    args: &PointArgs,
) -> Result<(trms::plant::Plant, trms_tools::linearize::OperatingPoint), String> {
    use trms::plant::{Inputs, State, STATES};
    use trms_tools::linearize::{trim, OperatingPoint, TrimTarget};
    let config = load_config(args.config.as_deref())?;
    let plant = config.plant().map_err(|e| e.to_string())?;
    let commands = Inputs {
        um: args.um.unwrap_or(0.0),
        ut: args.ut.unwrap_or(0.0),
    };
    let point = if let Some(text) = &args.state {
        if args.pitch.is_some() || args.yaw.is_some() {
            return Err("--state gives pitch and yaw itself: drop --pitch/--yaw".into());
        }
        let values: Vec<f64> = text
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("--state: '{}' is not a number", v.trim()))
            })
            .collect::<Result<_, _>>()?;
        if values.len() != STATES {
            return Err(format!(
                "--state has {} values: it needs {STATES} (pitch,yaw,p_theta,p_psi,h_m,h_t,i_m,i_t)",
                values.len()
            ));
        }
        OperatingPoint {
            state: State::from_column_slice(&values),
            inputs: commands,
        }
    } else if args.pitch.is_some() || args.yaw.is_some() {
        if args.um.is_some() || args.ut.is_some() {
            return Err(
                "trim either by angles (--pitch/--yaw) or by commands (--um/--ut), not both".into(),
            );
        }
        let target = TrimTarget::Angles {
            pitch: args.pitch.unwrap_or(plant.beam().rest_pitch()),
            yaw: args.yaw.unwrap_or(0.0),
        };
        trim(&plant, target).map_err(|e| e.to_string())?
    } else if args.um.is_some() || args.ut.is_some() {
        let target = TrimTarget::Commands {
            um: commands.um,
            ut: commands.ut,
        };
        trim(&plant, target).map_err(|e| e.to_string())?
    } else {
        OperatingPoint {
            state: plant.rest_state(),
            inputs: Inputs::default(),
        }
    };
    Ok((plant, point))
}

fn trim(args: &TrimArgs) -> Result<(), String> {
    let (plant, point) = operating_point(&args.point)?;
    let x = &point.state;
    let rates = plant.derivatives(x, &point.inputs);
    let o = plant.outputs(x, &point.inputs);
    let mut text = format!(
        "Um = {:.10} V\nUt = {:.10} V\n",
        point.inputs.um, point.inputs.ut
    );
    for k in 0..trms::plant::STATES {
        text += &format!("{:>8} = {:.10}\n", trms::variables::state_name(k), x[k]);
    }
    text += &format!(
        "omega_main = {:.6} rad/s, omega_tail = {:.6} rad/s, thrust_main = {:.6} N, thrust_tail = {:.6} N\n",
        o.omega_main, o.omega_tail, o.thrust_main, o.thrust_tail
    );
    text += &format!("largest state rate |dx/dt| = {:.3e}\n", rates.amax());
    emit(&text)
}

/// Writes `text` to stdout; a closed pipe (`| head`) is not an error.
fn emit(text: &str) -> Result<(), String> {
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
        _ => Ok(()),
    }
}

fn linearize(args: &LinearizeArgs) -> Result<(), String> {
    use trms_tools::linearize::{export, linearize, modes::modes};
    let (plant, point) = operating_point(&args.point)?;
    let model = linearize(&plant, &point).map_err(|e| e.to_string())?;
    let modes = modes(&model);
    emit(&export::to_text(&model, &modes))?;
    for path in [&args.json, &args.mat] {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
    }
    let json = serde_json::to_string_pretty(&export::to_json(&model, &modes))
        .map_err(|e| e.to_string())?;
    std::fs::write(&args.json, json).map_err(|e| format!("{}: {e}", args.json.display()))?;
    export::write_mat(&args.mat, &model, &modes).map_err(|e| e.to_string())?;
    eprintln!("wrote {} and {}", args.json.display(), args.mat.display());
    Ok(())
}
