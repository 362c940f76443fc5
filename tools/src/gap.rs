//! `trms gap`: how far the full model (rigid bodies joined by compliant
//! pads, the bond-graph paper of Srinivasarao, Samantaray and Ghoshal) is
//! from the reduced model (the same joints rigid, docs/model.md section 4)
//! as the pads stiffen. Both run the same cases from rest, inputs held over
//! each output interval, at the same tolerance; the gap is the full
//! model's pitch and yaw minus the reduced model's, as RMSE and maximum
//! over the run. It falls like 1/stiffness (docs/full-model.md), so a user
//! sees what the compliance does and when it stops mattering.

use std::fmt::Write as _;

use trms::bond_graph::trms::{FullSimulation, FullTrms, PadValues};
use trms::config::Config;
use trms::simulation::Simulation;

use crate::experiment::{self, InputSignal, Motor, Sample};

/// One case of the comparison: a generated signal over a duration.
#[derive(Clone, Debug, PartialEq)]
pub struct GapCase {
    /// The case's name in the table (and on the command line).
    pub name: &'static str,
    /// What it is, in words.
    pub description: &'static str,
    /// The inputs.
    pub signal: InputSignal,
    /// Simulated time, s.
    pub duration: f64,
}

/// The cases `trms gap --cases` knows: the steps and sines of
/// docs/full-model.md's table, each on one motor.
pub fn cases() -> [GapCase; 4] {
    let step = |motor, amplitude| InputSignal::Step { motor, amplitude };
    let sine = |motor, amplitude, frequency| InputSignal::Sine {
        motor,
        amplitude,
        frequency,
    };
    [
        GapCase {
            name: "step-main",
            description: "step Um = 1.2 V",
            signal: step(Motor::Main, 1.2),
            duration: 60.0,
        },
        GapCase {
            name: "step-tail",
            description: "step Ut = 1.0 V",
            signal: step(Motor::Tail, 1.0),
            duration: 60.0,
        },
        GapCase {
            name: "sine-main",
            description: "sine Um 1.5 V 0.16 Hz",
            signal: sine(Motor::Main, 1.5, 0.16),
            duration: 100.0,
        },
        GapCase {
            name: "sine-tail",
            description: "sine Ut 0.6 V 0.08 Hz",
            signal: sine(Motor::Tail, 0.6, 0.08),
            duration: 150.0,
        },
    ]
}

/// The named pad settings of `--pads`, as factors of the configured pads
/// (all four values scaled alike, [`PadValues::scaled`]).
pub const PAD_PRESETS: [(&str, f64); 4] = [
    ("soft", 0.1),
    ("paper", 1.0),
    ("stiff", 10.0),
    ("stiffer", 100.0),
];

/// A pad setting of the table: its label and the factor of the
/// configured pads.
#[derive(Clone, Debug, PartialEq)]
pub struct PadSetting {
    /// As given on the command line (a preset or a number).
    pub label: String,
    /// The factor of the configured pads.
    pub factor: f64,
}

/// Parses `--pads`: comma-separated presets ([`PAD_PRESETS`]; `default`
/// is `paper`) or positive factors (`1,10,100`).
pub fn parse_pads(text: &str) -> Result<Vec<PadSetting>, String> {
    text.split(',')
        .map(str::trim)
        .map(|item| {
            let name = if item == "default" { "paper" } else { item };
            let factor = match PAD_PRESETS.iter().find(|(n, _)| *n == name) {
                Some(&(_, f)) => f,
                None => item.parse::<f64>().map_err(|_| {
                    format!(
                        "--pads: '{item}' is neither a preset ({}, default) nor a number (a factor of the configured pads)",
                        PAD_PRESETS.map(|p| p.0).join(", ")
                    )
                })?,
            };
            if !(factor.is_finite() && factor > 0.0) {
                return Err(format!(
                    "--pads: factor {item} must be finite and > 0"
                ));
            }
            Ok(PadSetting {
                label: item.to_string(),
                factor,
            })
        })
        .collect()
}

/// Parses `--cases`: comma-separated names of [`cases`].
pub fn parse_cases(text: &str) -> Result<Vec<GapCase>, String> {
    let known = cases();
    text.split(',')
        .map(str::trim)
        .map(|name| {
            known
                .iter()
                .find(|c| c.name == name)
                .cloned()
                .ok_or_else(|| {
                    format!(
                        "--cases: unknown case '{name}' (known: {})",
                        known.iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
                    )
                })
        })
        .collect()
}

/// One row of the gap table.
#[derive(Clone, Debug, PartialEq)]
pub struct GapRow {
    /// The case.
    pub case: GapCase,
    /// The pad setting.
    pub pads: PadSetting,
    /// The pads the full model ran with.
    pub values: PadValues,
    /// RMSE and maximum of the pitch gap, rad.
    pub pitch: Gap,
    /// RMSE and maximum of the yaw gap, rad.
    pub yaw: Gap,
}

/// RMSE and maximum of a difference over the samples of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// Root mean square, over every sample.
    pub rmse: f64,
    /// Largest magnitude.
    pub max: f64,
}

impl Gap {
    /// The gap of `a - b` over paired samples.
    pub fn of(a: impl Iterator<Item = f64>, b: impl Iterator<Item = f64>) -> Gap {
        let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
        for (x, y) in a.zip(b) {
            let d = x - y;
            sum += d * d;
            max = max.max(d.abs());
            n += 1;
        }
        Gap {
            rmse: (sum / n.max(1) as f64).sqrt(),
            max,
        }
    }
}

/// How the runs are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapSettings {
    /// Output interval and communication step, s.
    pub interval: f64,
    /// Relative tolerance of both integrators.
    pub rtol: f64,
    /// Replaces every case's duration, s.
    pub duration: Option<f64>,
}

/// Runs every case with the reduced model and with the full model at each
/// pad setting (`config`'s pads scaled), calling `progress(done, total,
/// what)` after each run.
pub fn gap_table(
    config: &Config,
    cases: &[GapCase],
    pads: &[PadSetting],
    settings: GapSettings,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Vec<GapRow>, String> {
    let total = cases.len() * (pads.len() + 1);
    let mut done = 0;
    let mut rows = Vec::new();
    for case in cases {
        let duration = settings.duration.unwrap_or(case.duration);
        let plant = config.plant().map_err(|e| e.to_string())?;
        let mut reduced = Simulation::at_rest(plant, settings.rtol).map_err(|e| e.to_string())?;
        let reference = experiment::run(
            &mut reduced,
            &case.signal,
            duration,
            settings.interval,
            |_| {},
        )
        .map_err(|e| format!("{} (reduced model): {e}", case.name))?;
        done += 1;
        progress(done, total, &format!("{}, reduced model", case.name));
        for setting in pads {
            let values = config.pads.scaled(setting.factor);
            let model = FullTrms::new(&config.parameters, config.effects, values)
                .map_err(|e| e.to_string())?;
            let mut full =
                FullSimulation::at_rest(model, settings.rtol).map_err(|e| e.to_string())?;
            let samples =
                experiment::run(&mut full, &case.signal, duration, settings.interval, |_| {})
                    .map_err(|e| {
                        format!("{} (full model, pads {}): {e}", case.name, setting.label)
                    })?;
            let of =
                |f: fn(&Sample) -> f64| Gap::of(samples.iter().map(f), reference.iter().map(f));
            rows.push(GapRow {
                case: GapCase {
                    duration,
                    ..case.clone()
                },
                pads: setting.clone(),
                values,
                pitch: of(|s| s.outputs.pitch),
                yaw: of(|s| s.outputs.yaw),
            });
            done += 1;
            progress(
                done,
                total,
                &format!("{}, full model, pads {}", case.name, setting.label),
            );
        }
    }
    Ok(rows)
}

/// The table as Markdown (what docs/full-model.md shows): one row per case
/// and pad setting, with the pads' stiffness and the gaps.
pub fn markdown(rows: &[GapRow]) -> String {
    let mut out = String::from(
        "| case | pads | Cp (N/m, N m/rad) | pitch RMSE (rad) | pitch max (rad) | yaw RMSE (rad) | yaw max (rad) |\n| --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {}, {} s | {} | {:.0e}, {:.0e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
            r.case.description,
            r.case.duration,
            r.pads.label,
            r.values.translational_stiffness,
            r.values.rotational_stiffness,
            r.pitch.rmse,
            r.pitch.max,
            r.yaw.rmse,
            r.yaw.max
        );
    }
    out
}

/// The table as CSV, full precision.
pub fn csv(rows: &[GapRow]) -> String {
    let mut out = String::from(
        "case,duration,pads,factor,Cp_translational,Rp_translational,Cp_rotational,Rp_rotational,pitch_rmse,pitch_max,yaw_rmse,yaw_max\n",
    );
    for r in rows {
        let v = &r.values;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            r.case.name,
            r.case.duration,
            r.pads.label,
            r.pads.factor,
            v.translational_stiffness,
            v.translational_damping,
            v.rotational_stiffness,
            v.rotational_damping,
            r.pitch.rmse,
            r.pitch.max,
            r.yaw.rmse,
            r.yaw.max
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_parse_presets_and_factors_and_refuse_the_rest() {
        let p = parse_pads("stiff, default,soft,2.5").unwrap();
        let factors: Vec<f64> = p.iter().map(|s| s.factor).collect();
        assert_eq!(factors, [10.0, 1.0, 0.1, 2.5]);
        assert_eq!(p[1].label, "default");
        for bad in ["hard", "0", "-1", "nan", "inf", ""] {
            assert!(parse_pads(bad).is_err(), "{bad}");
        }
        assert!(parse_pads("hard")
            .unwrap_err()
            .contains("soft, paper, stiff, stiffer"));
    }

    #[test]
    fn cases_parse_by_name() {
        let c = parse_cases("sine-main,step-tail").unwrap();
        assert_eq!(c[0].name, "sine-main");
        assert_eq!(c[1].duration, 60.0);
        assert!(parse_cases("ramp").unwrap_err().contains("step-main"));
    }

    #[test]
    fn gap_is_rmse_and_max_of_the_difference() {
        // Differences 3, -4: RMSE sqrt((9 + 16) / 2), max 4.
        let g = Gap::of([1.0, 0.0].into_iter(), [-2.0, 4.0].into_iter());
        assert_eq!(g.max, 4.0);
        assert!((g.rmse - 12.5f64.sqrt()).abs() < 1e-15);
    }
}
