//! Records of a known rig in the rig's own units, for the tests of
//! `trms diagnose` on rig records: the commands as PWM duty in [-1, 1]
//! (2.5 V per unit), the angles read by 4096-count encoders zeroed where
//! the run started (the beam at rest), yaw counted the other way, the tail
//! command's sign turned and the commands one 10 ms sample late (the
//! conventions of [`TABLE`]). The conversion into the rig's units is
//! written out here by hand, independently of the tool's `[record]`
//! conversion, which the tests then exercise. Each test binary that
//! includes this module uses a part of it.

#![allow(dead_code)]

use trms::config::Config;
use trms_tools::diagnose::record::{simulate, Initial};
use trms_tools::diagnose::rig::{self, RecordConventions};
use trms_tools::diagnose::{diagnose_with_holdouts, Diagnosis, Options, Record};

/// One count of a 4096-count encoder, rad.
pub const COUNT: f64 = 2.0 * std::f64::consts::PI / 4096.0;

/// The RMS of the rounding error of an encoder of step [`COUNT`]: the
/// floor of an exact model's residual.
pub fn quantization_floor() -> f64 {
    COUNT / 12f64.sqrt()
}

/// The rig's units: Um and Ut are PWM duty in [-1, 1], 2.5 V per unit;
/// the main rotor turns the other way (Ut_gain < 0 and the yaw encoder
/// counts the other way: yaw_gain = -1); the loop delays the command by
/// one 10 ms sample.
pub const TABLE: &str = "\
[parameters]
Ram = 8.0

[record]
Um_gain = 2.5
Ut_gain = -2.5
pitch_gain = 1.0
yaw_gain = -1.0
pitch_offset = \"start\"
yaw_offset = \"start\"
delay = 0.01
";

/// The example configuration's wide prior for a twin rig (its
/// `[uncertainty]` table) after the conventions of [`TABLE`].
pub fn twin_text() -> String {
    let example = include_str!("../../examples/diagnose/twin-rig/twin-rig.toml");
    let uncertainty = &example
        [example.find("[uncertainty]").unwrap()..example.find("# The rig's record").unwrap()];
    format!("{TABLE}\n{uncertainty}")
}

/// A record of `truth` in the rig's units of [`TABLE`], 100 Hz, one row
/// per entry of `duty` (the command of one motor, `motor` 0 main, 1
/// tail; the other at 0), the beam at rest at the first row.
pub fn record_of_duty(truth: &Config, motor: usize, duty: &[f64]) -> Vec<[f64; 5]> {
    let n = duty.len();
    // Model volts at the motors: 2.5 V per unit, the tail's sign turned,
    // one row late.
    let volts = |k: usize| if k == 0 { 0.0 } else { 2.5 * duty[k - 1] };
    let rest = truth.plant().unwrap().rest_state();
    let model = Record::from_rows((0..n).map(|k| {
        let (um, ut) = if motor == 0 {
            (volts(k), 0.0)
        } else {
            (0.0, -volts(k))
        };
        [k as f64 * 0.01, um, ut, rest[0], 0.0]
    }))
    .unwrap();
    let angles = simulate(truth, &model, &Initial::at(vec![(rest[0], rest[1])]), 1e-9).unwrap();
    (0..n)
        .map(|k| {
            let pitch = ((angles.pitch[k] - rest[0]) / COUNT).round() * COUNT;
            let yaw = (-(angles.yaw[k] - rest[1]) / COUNT).round() * COUNT;
            let (um, ut) = if motor == 0 {
                (duty[k], 0.0)
            } else {
                (0.0, duty[k])
            };
            [k as f64 * 0.01, um, ut, pitch, yaw]
        })
        .collect()
}

/// Diagnoses `fitted` jointly with `held_out` never fitted, as
/// `trms diagnose A.csv B.csv --holdout C.csv D.csv --config` does with
/// the configuration `text`.
pub fn run_jointly(
    text: &str,
    fitted: &[Vec<[f64; 5]>],
    held_out: &[Vec<[f64; 5]>],
) -> (Diagnosis, rig::Prepared, RecordConventions, Config) {
    let (config, uncertainty, conventions) = rig::parse_config(text, "rig.toml").unwrap();
    let named: Vec<(String, Vec<[f64; 5]>)> = fitted
        .iter()
        .enumerate()
        .map(|(k, rows)| (format!("fitted{k}"), rows.clone()))
        .collect();
    let prepared = rig::prepare(&conventions, &named, &config, &uncertainty, 1e-6).unwrap();
    eprintln!("commands converted with gains {:?}", prepared.gain);
    let holdouts: Vec<(String, Record)> = held_out
        .iter()
        .enumerate()
        .map(|(k, rows)| {
            (
                format!("holdout{k}"),
                rig::prepare_like(&conventions, &prepared, rows, &config).unwrap(),
            )
        })
        .collect();
    let options = Options {
        uncertainty: prepared.uncertainty,
        ..Options::default()
    };
    let started = std::time::Instant::now();
    let d = diagnose_with_holdouts(&prepared.record, &config, &options, &holdouts, &|l| {
        eprintln!("{l}")
    })
    .unwrap();
    for e in d
        .last
        .estimates
        .iter()
        .filter(|e| e.name.contains("gain") || e.name == "delay")
    {
        eprintln!("fitted {} = {} +- {}", e.name, e.value, e.std);
    }
    eprintln!(
        "diagnosis in {:.1} s: added {:?}; RMSE {:.2e}/{:.2e} -> {:.2e}/{:.2e}",
        started.elapsed().as_secs_f64(),
        d.added.iter().map(|e| e.id()).collect::<Vec<_>>(),
        d.before[0].rmse,
        d.before[1].rmse,
        d.after[0].rmse,
        d.after[1].rmse
    );
    (d, prepared, conventions, config)
}

/// The held-out records' RMSE after calibration, in quantization floors
/// (pitch, yaw), each record's before and after logged.
pub fn holdout_in_floors(d: &Diagnosis) -> Vec<[f64; 2]> {
    let floor = quantization_floor();
    d.holdout
        .iter()
        .map(|h| {
            let floors = h.rmse_after.map(|rmse| rmse / floor);
            eprintln!(
                "{}: pitch {:.2e} -> {:.2e}, yaw {:.2e} -> {:.2e} ({:.2}, {:.2} floors)",
                h.source,
                h.rmse_before[0],
                h.rmse_after[0],
                h.rmse_before[1],
                h.rmse_after[1],
                floors[0],
                floors[1]
            );
            floors
        })
        .collect()
}

/// The CPU time of this process so far (every thread), s, from
/// `getrusage`: beside the wall time, the figure that does not depend on
/// what else the machine runs.
pub fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes the struct it is handed and nothing else.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        u
    };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(usage.ru_utime) + t(usage.ru_stime)
}

/// The parameters a record of one motor informs, and that a twin rig of
/// another maker differs in.
pub const TWIN_FACTORS: [&str; 12] = [
    "Cmtp", "Cttp", "Cdm", "Cdt", "Jmrz", "Jtry", "Jmy", "Jmz", "Kam", "Kat", "r_theta", "r_psi",
];

/// The rig of [`TABLE`] with every parameter of [`TWIN_FACTORS`] off by a
/// log-uniform factor in 0.4-2.5 (seeded by `seed`), the factors logged.
pub fn twin_truth(seed: u64) -> Config {
    let mut truth = rig::parse_config(TABLE, "rig.toml").unwrap().0;
    let mut rng = trms_tools::diagnose::synthetic::Rng(seed);
    let mut factors = Vec::new();
    for name in TWIN_FACTORS {
        let f = (0.4f64.ln() + rng.uniform() * (2.5f64 / 0.4).ln()).exp();
        let v = truth.parameters.get(name).unwrap();
        truth.parameters.set(name, v * f).unwrap();
        factors.push(format!("{name} x{f:.2}"));
    }
    eprintln!("twin rig {seed}: {}", factors.join(", "));
    truth
}

/// 15 s at 100 Hz (1501 rows) of duty: 1 s at rest, then each of
/// `levels` held for an equal share of the rest.
pub fn steps(levels: &[f64]) -> Vec<f64> {
    let hold = 1400 / levels.len();
    (0..1501)
        .map(|k| {
            if k < 100 {
                0.0
            } else {
                levels[((k - 100) / hold).min(levels.len() - 1)]
            }
        })
        .collect()
}

/// 15 s at 100 Hz (1501 rows) of duty: 1 s at rest, then a pseudo-random
/// binary sequence between `levels` (0.3 s clock, a switch at each tick
/// with probability 1/2, seeded by `seed`).
pub fn prbs(seed: u64, levels: (f64, f64)) -> Vec<f64> {
    let mut rng = trms_tools::diagnose::synthetic::Rng(seed);
    let mut level = levels.0;
    (0..1501)
        .map(|k| {
            if k % 30 == 0 && rng.uniform() < 0.5 {
                level = if level == levels.0 {
                    levels.1
                } else {
                    levels.0
                };
            }
            if k >= 100 {
                level
            } else {
                0.0
            }
        })
        .collect()
}
