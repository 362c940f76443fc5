//! The diagnosis written out: `report.json` (machine-readable), `report.md`
//! (for people), `calibrated.toml` (the configuration with the effects
//! added and the parameters fitted, for `trms simulate --config` and
//! `cargo fmu`), and PNG figures.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::plot::{Figure, Panel, Series};

use super::engine::{ChannelAnalysis, Diagnosis};
use super::fit::{Estimate, Fit};
use super::record::{Record, Trajectory};
use super::rig::{Estimated, Gain, Offset, RecordConventions, RECORD_KEYS};
use super::DiagnoseError;

const CHANNELS: [&str; 2] = ["pitch", "yaw"];

fn pair(v: [f64; 2]) -> Value {
    json!({"pitch": v[0], "yaw": v[1]})
}

fn estimates_json(list: &[Estimate]) -> Value {
    Value::Object(
        list.iter()
            .map(|e| {
                (
                    e.name.clone(),
                    json!({"value": e.value, "std": e.std, "start": e.start}),
                )
            })
            .collect(),
    )
}

fn fit_json(f: &Fit) -> Value {
    json!({
        "rmse": pair(f.rmse()),
        "bic": f.bic,
        "fitted_quantities": f.k,
        "simulations": f.simulations,
        "converged": f.converged,
        "estimates": estimates_json(&f.estimates),
    })
}

fn analysis_json(a: &[ChannelAnalysis; 2]) -> Value {
    Value::Object(
        a.iter()
            .map(|c| {
                let (t0, t1, w) = c.worst_window();
                (
                    c.channel.to_string(),
                    json!({
                        "rmse": c.rmse,
                        "max_error": c.max_error,
                        "max_error_time": c.max_error_time,
                        "noise_floor": c.noise_floor,
                        "resolution": c.resolution,
                        "within_resolution": c.within_resolution,
                        "worst_window": {"start": t0, "end": t1, "rms": w},
                        "window_rms": c.windows.iter().map(|w| w.2).collect::<Vec<_>>(),
                        "dominant_frequency_hz": c.dominant_frequency,
                        "low_frequency_share": c.low_frequency_share,
                        "ljung_box": {"q": c.ljung_box.0, "p": c.ljung_box.1},
                        "correlation_tests": c.tests.iter().map(|t| json!({
                            "name": t.name,
                            "band95": t.band,
                            "lags_tested": t.lags_tested,
                            "outside_band": t.outside,
                            "peak_lag": t.peak.0,
                            "peak": t.peak.1,
                            "passes": t.passes(),
                        })).collect::<Vec<_>>(),
                    }),
                )
            })
            .collect(),
    )
}

/// The report as JSON: `effects_added` ({id, name, parameters}),
/// `rmse_before` / `rmse_after` ({pitch, yaw} in rad), the per-iteration
/// scores, the correlation tests before and after, and what is left
/// unexplained.
pub fn report_json(d: &Diagnosis, record: &Record, source: &str) -> Value {
    let added: Vec<Value> = d
        .added
        .iter()
        .map(|e| {
            let params: Vec<Estimate> = d
                .last
                .estimates
                .iter()
                .filter(|x| e.parameters().contains(&x.name.as_str()))
                .cloned()
                .collect();
            json!({"id": e.id(), "name": e.name(), "parameters": estimates_json(&params)})
        })
        .collect();
    let iterations: Vec<Value> = d
        .iterations
        .iter()
        .enumerate()
        .map(|(i, it)| {
            json!({
                "round": i + 1,
                "base": fit_json(&it.base),
                "reestimated_parameters": it.base_names,
                "candidates": it.candidates.iter().map(|c| json!({
                    "id": c.effect.id(),
                    "name": c.effect.name(),
                    "delta_bic": c.delta_bic,
                    "likelihood_ratio": c.likelihood_ratio,
                    "extra_parameters": c.extra_parameters,
                    "explained": c.explained,
                    "excess_explained": c.excess_explained,
                    "whitened_delta_bic": c.whitened_delta_bic,
                    "cross_validation": c.cross_validation.as_ref().map(|cv| json!({
                        "passes": cv.passes(),
                        "folding": cv.folding.id(),
                        "folds": cv.folds.iter().map(|f| json!({
                            "held_out": f.held_out, "start": f.start, "end": f.end,
                            "base_sse": f.base, "candidate_sse": f.candidate,
                        })).collect::<Vec<_>>(),
                    })),
                    "rejected": c.rejected,
                    "identifiability": c.identifiability,
                    "fully_fitted": c.fully_fitted,
                    "simulations": c.simulations,
                    "fit": match &c.fit { Ok(f) => fit_json(f), Err(e) => json!({"error": e}) },
                })).collect::<Vec<_>>(),
                "winner": it.winner.map(|e| e.id()),
                "alike": it.alike.iter().map(|e| e.id()).collect::<Vec<_>>(),
                "base_at_noise_floor": it.base_at_noise,
            })
        })
        .collect();
    let before = [d.before[0].rmse, d.before[1].rmse];
    let after = [d.after[0].rmse, d.after[1].rmse];
    json!({
        "record": {
            "file": source,
            "rows": record.len(),
            "duration_s": record.duration(),
        },
        "criterion": "BIC = sum_c n ln(SSE_c/n) + k ln(2n) + prior penalty; an effect is added when it lowers the BIC by more than 10, also with an AR(4) noise model, removes at least 10 % of the excess over the noise floor, and predicts data it was not fitted to better than the base: held-out thirds of a single record (blocked cross-validation, in sum), each fitted record left out in turn where there are several (in geometric mean), and the held-out records where given",
        "parameters": d.parameters.iter().map(|p| json!({
            "name": p.name, "given": p.given, "value": p.value, "std": p.std,
            "std_conditional": p.std_conditional,
            "prior_relative_std": p.prior_sigma, "posterior_relative_std": p.sigma,
            "relative_to": p.unit, "informed": p.informed,
            "information_over_prior": p.ratio,
        })).collect::<Vec<_>>(),
        "interface_curves": d.interface_curves.iter().map(|c| json!({
            "motor": c.motor, "command_V": c.command, "given_V": c.given,
            "value_V": c.value, "std_V": c.std,
            "std_conditional_V": c.std_conditional,
        })).collect::<Vec<_>>(),
        "clues": d.clues.iter().map(|c| json!({
            "channel": c.channel,
            "hints": c.hints,
            "input_correlations": c.inputs.iter().map(|p| json!({
                "input": p.name, "lag_s": p.lag, "value": p.value, "band95": p.band,
            })).collect::<Vec<_>>(),
            "spectral_peak": {"hz": c.spectral_peak.0, "over_median": c.spectral_peak.1},
            "time_concentration": {"share": c.time_concentration.0, "start": c.time_concentration.1, "end": c.time_concentration.2},
            "regions": c.regions.iter().map(|r| json!({
                "variable": r.variable,
                "bins": r.bins.iter().map(|b| json!({"bin": b.0, "rms": b.1, "rows": b.2})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "state_correlations": c.states.iter().map(|(n, r)| json!({"state": n, "r": r})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "effects_added": added,
        "holdout": d.holdout.iter().map(|h| json!({
            "record": h.source,
            "rmse_before": pair(h.rmse_before),
            "rmse_after": pair(h.rmse_after),
            "noise_floor": pair(h.noise_floor),
        })).collect::<Vec<_>>(),
        "records": d.records.iter().map(|r| json!({
            "record": r.source,
            "rows": r.rows.len(),
            "rmse_before": pair(r.rmse_before),
            "rmse_after": pair(r.rmse_after),
            "noise_floor": pair(r.noise_floor),
        })).collect::<Vec<_>>(),
        "verdict": verdict(d),
        "rmse_before": pair(before),
        "rmse_after": pair(after),
        "gap_shrink": pair([before[0] / after[0], before[1] / after[1]]),
        "reestimated": d.reestimated.iter().map(|(e, given)| json!({
            "name": e.name, "given": given, "value": e.value, "std": e.std,
        })).collect::<Vec<_>>(),
        "iterations": iterations,
        "calibrated": fit_json(&d.last),
        "before": analysis_json(&d.before),
        "after": analysis_json(&d.after),
        "unexplained": d.unexplained,
    })
}

fn fmt_estimate(e: &Estimate) -> String {
    if e.std.is_finite() {
        format!("{} = {:.4e} +- {:.1e}", e.name, e.value, e.std)
    } else {
        format!(
            "{} = {:.4e} (not identified by this record)",
            e.name, e.value
        )
    }
}

/// The record's conventions as given and as estimated: per gain and
/// offset, "given" with its value, or "estimate" with the value and its
/// standard uncertainty.
fn conventions_json(c: &RecordConventions, e: &Estimated, sources: &[String]) -> Value {
    let gain = |k: usize| match (c.command_gain[k], e.command_gain[k]) {
        (Gain::Given(x), _) => json!({"given": x}),
        (Gain::Estimate, Some((x, s))) => {
            json!({"estimate": x, "std": s, "std_conditional": e.conditional.command_gain[k]})
        }
        (Gain::Estimate, None) => json!({"estimate": null}),
    };
    // Offsets are one per record: the first record's here, every
    // record's under "offsets".
    let offset_of =
        |k: usize, o: Option<(f64, f64)>, conditional: Option<f64>| match (c.offset[k], o) {
            (Offset::Given(x), _) => json!({"given": x}),
            (Offset::Start, _) => json!({"given": "start"}),
            (Offset::Estimate, Some((x, s))) => {
                json!({"estimate": x, "std": s, "std_conditional": conditional})
            }
            (Offset::Estimate, None) => json!({"estimate": null}),
        };
    let conditional = |i: usize, k: usize| e.conditional.offset.get(i).and_then(|o| o[k]);
    let offset = |k: usize| offset_of(k, e.offset.first().and_then(|o| o[k]), conditional(0, k));
    json!({
        "Um_gain": gain(0),
        "Ut_gain": gain(1),
        "pitch_gain": c.angle_gain[0],
        "yaw_gain": c.angle_gain[1],
        "pitch_offset": offset(0),
        "yaw_offset": offset(1),
        "delay": match (c.estimate_delay, e.delay) {
            (false, _) => json!({"given": c.delay}),
            (true, Some((x, s))) => {
                json!({"estimate": x, "std": s, "std_conditional": e.conditional.delay})
            }
            (true, None) => json!({"estimate": null}),
        },
        "pitch_resolution": c.resolution[0],
        "yaw_resolution": c.resolution[1],
        "offsets": e.offset.iter().enumerate().map(|(i, o)| json!({
            "record": sources.get(i),
            "pitch_offset": offset_of(0, o[0], conditional(i, 0)),
            "yaw_offset": offset_of(1, o[1], conditional(i, 1)),
        })).collect::<Vec<_>>(),
    })
}

/// The record's conventions for people: what was given, what estimated.
fn conventions_markdown(c: &RecordConventions, e: &Estimated, sources: &[String]) -> String {
    let v = conventions_json(c, e, sources);
    let mut s = String::from(
        "\n## Record conventions ([record] table)\n\nAn estimate's uncertainty includes the \
         effect of the held parameters' prior uncertainty (a parameter held at a given value \
         that is wrong moves the estimate); the one in parentheses is conditional on the held \
         parameters being exactly right.\n\n",
    );
    for key in RECORD_KEYS {
        let entry = &v[key];
        let text = match (entry.get("given"), entry.get("estimate")) {
            (Some(g), _) => format!("{g} (given)"),
            (_, Some(x)) if x.is_number() => format!(
                "{:.5} +- {:.1e} (estimated; +- {:.1e} were the held parameters exact)",
                x.as_f64().unwrap_or(f64::NAN),
                entry["std"].as_f64().unwrap_or(f64::NAN),
                entry["std_conditional"].as_f64().unwrap_or(f64::NAN)
            ),
            (_, Some(_)) => "estimate (not reached)".into(),
            _ if entry.is_null() => "detected from the record".into(),
            _ => format!("{entry}"),
        };
        s.push_str(&format!("- `{key}`: {text}\n"));
    }
    if e.offset.len() > 1 && c.offset.contains(&Offset::Estimate) {
        s.push_str("\nEstimated offsets per record (rad):\n\n");
        for (i, o) in e.offset.iter().enumerate() {
            let show = |x: Option<(f64, f64)>| {
                x.map_or("given".to_string(), |(v, sd)| format!("{v:.5} +- {sd:.1e}"))
            };
            s.push_str(&format!(
                "- `{}`: pitch {}, yaw {}\n",
                sources.get(i).map_or("", String::as_str),
                show(o[0]),
                show(o[1])
            ));
        }
    }
    s
}

/// A figure of a channel for the report's tables: in exponent notation
/// with `digits` (3) or fixed with one decimal (1); "not logged" for NaN,
/// an angle the record does not measure.
fn logged(v: f64, digits: usize) -> String {
    match (v.is_nan(), digits) {
        (true, _) => "not logged".into(),
        (false, 1) => format!("{v:.1}"),
        _ => format!("{v:.3e}"),
    }
}

/// A row of the tables of fitted and held-out records: the record with
/// its plot, the RMSE per channel before and after, and after over the
/// noise floor.
fn rmse_row(
    source: &str,
    plot: &str,
    before: [f64; 2],
    after: [f64; 2],
    floor: [f64; 2],
) -> String {
    format!(
        "| `{source}` ([plot]({plot})) | {} | {} | {} | {} | {}, {} |\n",
        logged(before[0], 3),
        logged(after[0], 3),
        logged(before[1], 3),
        logged(after[1], 3),
        logged(after[0] / floor[0], 1),
        logged(after[1] / floor[1], 1),
    )
}

/// An encoder step for the report: rad, or "none detected".
fn step(q: f64) -> String {
    if q > 0.0 {
        format!("{q:.3e} rad")
    } else {
        "none detected".into()
    }
}

/// The first statement of the report: whether the calibrated model
/// explains the record (and the held-out records) to the noise floor, or
/// by how much it still misses them, per channel.
pub fn verdict(d: &Diagnosis) -> String {
    let mut misses = Vec::new();
    let mut structured = Vec::new();
    for a in &d.after {
        // The size rule of [`ChannelAnalysis::at_noise`]: 1.5 floors.
        if a.rmse > 1.5 * a.noise_floor && !a.at_resolution() {
            misses.push(format!(
                "{} of the fitted record by {:.1}x its noise floor (RMSE {:.2e} rad)",
                a.channel,
                a.rmse / a.noise_floor,
                a.rmse
            ));
        } else if !a.at_noise() {
            structured.push(format!(
                "{} (RMSE {:.2}x the floor, Ljung-Box p = {:.1e})",
                a.channel,
                a.rmse / a.noise_floor,
                a.ljung_box.1
            ));
        }
    }
    for h in &d.holdout {
        for (c, channel) in CHANNELS.iter().enumerate() {
            // The held-out prediction runs from the first angles with no
            // parameter fitted to it: the same 1.5 floors.
            if h.rmse_after[c] > 1.5 * h.noise_floor[c] {
                misses.push(format!(
                    "{} of held-out {} by {:.1}x its noise floor (RMSE {:.2e} rad)",
                    channel,
                    h.source,
                    h.rmse_after[c] / h.noise_floor[c],
                    h.rmse_after[c]
                ));
            }
        }
    }
    let held_out = if d.holdout.is_empty() {
        ""
    } else {
        ", and predicts every held-out record within 1.5 noise floors"
    };
    if !misses.is_empty() {
        format!(
            "NOT EXPLAINED: the calibrated model still misses {}. No effect of the library \
             explains the rest; see \"Unexplained\" for the clues.",
            misses.join("; ")
        )
    } else if !structured.is_empty() {
        format!(
            "The calibrated model explains the record to within 1.5 noise floors on both \
             channels{held_out}; a small structure remains in the residual of {}: see \
             \"Unexplained\".",
            structured.join(", ")
        )
    } else {
        format!(
            "The calibrated model explains the record to its noise floor on both \
             channels{held_out}."
        )
    }
}

/// The report for people, in Markdown.
pub fn report_markdown(d: &Diagnosis, record: &Record, source: &str) -> String {
    let mut s = String::new();
    let rm = |r: [f64; 2]| format!("{:.3e} | {:.3e}", r[0], r[1]);
    s.push_str(&format!(
        "# Diagnosis of `{source}`\n\n**{}**\n\n",
        verdict(d)
    ));
    for u in &d.unexplained {
        s.push_str(&format!("- {u}\n"));
    }
    if !d.unexplained.is_empty() {
        s.push('\n');
    }
    s.push_str(&format!(
        "{} rows, {:.1} s. Noise floor (from the record alone, \
         second differences, at least the encoder step over sqrt(12)): pitch {:.2e} rad, yaw \
         {:.2e} rad; encoder step {}, {}.\n\n",
        record.len(),
        record.duration(),
        d.before[0].noise_floor,
        d.before[1].noise_floor,
        step(record.resolution[0]),
        step(record.resolution[1]),
    ));
    s.push_str(
        "## RMSE per channel (rad)\n\n| model | pitch | yaw | BIC |\n| --- | --- | --- | --- |\n",
    );
    s.push_str(&format!(
        "| given configuration, as is | {} | |\n",
        rm([d.before[0].rmse, d.before[1].rmse])
    ));
    let mut label = "given effects, parameters re-estimated".to_string();
    for it in &d.iterations {
        s.push_str(&format!(
            "| {label} | {} | {:.1} |\n",
            rm(it.base.rmse()),
            it.base.bic
        ));
        if let Some(w) = it.winner {
            label = format!("+ `{}`", w.id());
        }
    }
    if d.iterations.last().is_some_and(|it| it.winner.is_some()) || d.iterations.is_empty() {
        s.push_str(&format!(
            "| {label} | {} | {:.1} |\n",
            rm(d.last.rmse()),
            d.last.bic
        ));
    }
    s.push_str(&format!(
        "\nGap shrink: pitch {:.1}x, yaw {:.1}x.\n\n",
        d.before[0].rmse / d.after[0].rmse,
        d.before[1].rmse / d.after[1].rmse
    ));
    if d.records.len() > 1 {
        s.push_str(
            "## Fitted records (one parameter set for all)\n\nEach simulated from its own \
             initial angles, with its own offsets; RMSE in rad, and over the record's noise \
             floor.\n\n| record | pitch before | pitch after | yaw before | yaw after | after \
             / floor (pitch, yaw) |\n| --- | --- | --- | --- | --- | --- |\n",
        );
        for (k, r) in d.records.iter().enumerate() {
            let plot = format!("fit_{}.png", k + 1);
            s.push_str(&rmse_row(
                &r.source,
                &plot,
                r.rmse_before,
                r.rmse_after,
                r.noise_floor,
            ));
        }
        s.push('\n');
    }
    if !d.holdout.is_empty() {
        s.push_str(
            "## Held-out records (never fitted)\n\nSimulated from each record's first angles; \
             RMSE in rad, and over the record's noise floor.\n\n| record | pitch before | \
             pitch after | yaw before | yaw after | after / floor (pitch, yaw) |\n\
             | --- | --- | --- | --- | --- | --- |\n",
        );
        for (k, h) in d.holdout.iter().enumerate() {
            let plot = format!("holdout_{}.png", k + 1);
            s.push_str(&rmse_row(
                &h.source,
                &plot,
                h.rmse_before,
                h.rmse_after,
                h.noise_floor,
            ));
        }
        s.push('\n');
    }
    s.push_str("## Effects added\n\n");
    if d.added.is_empty() {
        s.push_str("None: no effect of the library lowers the BIC by more than 10.\n");
    }
    for e in &d.added {
        let params: Vec<String> = d
            .last
            .estimates
            .iter()
            .filter(|x| e.parameters().contains(&x.name.as_str()))
            .map(fmt_estimate)
            .collect();
        s.push_str(&format!(
            "- `{}` ({}): {}\n",
            e.id(),
            e.name(),
            if params.is_empty() {
                "a junction structure, no parameters".to_string()
            } else {
                params.join(", ")
            }
        ));
    }
    s.push_str(
        "\n## Parameters with a prior\n\nThe configuration's values are the priors' medians \
         (log-normal, relative deviation as configured; for the interface polynomials' \
         coefficients normal, the deviation and the change relative to the linear term's \
         volts at full command, c1 2.5^(1-k)). Informed: the record's information \
         about the parameter, beyond the ones ranked before it, is at least 10 times the \
         prior's precision; it was re-estimated (maximum a posteriori). The others are held \
         at their given values, their uncertainty the prior's. The uncertainty of an \
         estimate includes the effect of the held parameters' prior uncertainty (the consider \
         covariance: what a held value that is wrong by its prior deviation moves the \
         estimate by); the conditional one is the fit's alone, were the held values exactly \
         right.\n\n| parameter | given | estimate | uncertainty | conditional | change | information / prior | informed |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for p in &d.parameters {
        s.push_str(&format!(
            "| {} | {:.4e} | {:.4e} | {:.1e} ({:.1} %) | {:.1e} | {:+.2} % | {:.3} | {} |\n",
            p.name,
            p.given,
            p.value,
            p.std,
            100.0 * p.sigma,
            p.std_conditional,
            100.0 * (p.value - p.given) / p.unit,
            p.ratio,
            if p.informed { "yes" } else { "no" }
        ));
    }
    if !d.interface_curves.is_empty() {
        s.push_str(
            "\n## Interface curves\n\nThe motor voltage V at the interface command U \
             (docs/model.md section 2), given and calibrated, with the posterior uncertainty \
             from the covariance of the coefficients (including the held parameters' prior \
             uncertainty; conditional: were they exact): the records determine the curve, not \
             each coefficient.\n\n| motor | U (V) | given V | calibrated V | uncertainty (V) | conditional (V) |\n\
             | --- | --- | --- | --- | --- | --- |\n",
        );
        for c in &d.interface_curves {
            s.push_str(&format!(
                "| {} | {:+.1} | {:.3} | {:.3} | {:.2e} | {:.2e} |\n",
                c.motor, c.command, c.given, c.value, c.std, c.std_conditional
            ));
        }
    }
    s.push_str(
        "\n## Re-estimated parameters (moved by more than 3 conditional standard uncertainties)\n\n",
    );
    if d.reestimated.is_empty() {
        s.push_str("None.\n");
    }
    for (e, given) in &d.reestimated {
        s.push_str(&format!(
            "- {} (given {given:.4e}, {:+.1} %)\n",
            fmt_estimate(e),
            100.0 * (e.value / given - 1.0)
        ));
    }
    for (i, it) in d.iterations.iter().enumerate() {
        s.push_str(&format!(
            "\n## Round {}\n\nRe-estimated beside each candidate: {}, and the initial angles.\n\n\
             | candidate | dBIC | dBIC, AR(4) noise | LR (df) | explains | of the excess | \
             held-out SSE (base -> candidate) | identifiability | not added because |\n\
             | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            i + 1,
            it.base_names.join(", ")
        ));
        for c in &it.candidates {
            let cv = c.cross_validation.as_ref().map_or("-".to_string(), |cv| {
                let (b, k) = cv.totals();
                format!("{b:.0} -> {k:.0} ({})", cv.folding.folds_held_out())
            });
            s.push_str(&format!(
                "| `{}` | {:.1} | {:.1} | {:.1} ({}) | {:.1} % | {:.1} % | {cv} | {} | {} |\n",
                c.effect.id(),
                c.delta_bic,
                c.whitened_delta_bic,
                c.likelihood_ratio,
                c.extra_parameters,
                100.0 * c.explained,
                100.0 * c.excess_explained,
                c.identifiability,
                c.rejected.as_deref().unwrap_or("")
            ));
        }
        let screened: Vec<String> = it
            .candidates
            .iter()
            .filter(|c| !c.fully_fitted && c.fit.is_ok())
            .map(|c| format!("`{}`", c.effect.id()))
            .collect();
        if !screened.is_empty() {
            s.push_str(&format!(
                "\nScreened only (a few iterations per start; not among the best by screening \
                 nor within the alike margin of the best; their dBIC is an upper bound of \
                 a full fit's): {}.\n",
                screened.join(", ")
            ));
        }
        match it.winner {
            Some(w) => s.push_str(&format!("\nWinner: `{}` ({}).", w.id(), w.name())),
            None if it.base_at_noise => s.push_str(
                "\nThe model explains the record to the noise floor (RMSE within 3 standard \
                 errors of the floor, white residuals, every correlation test passed): no \
                 candidate can be significant, none is fitted, the loop stops.",
            ),
            None => s.push_str("\nNo candidate is significant: the loop stops."),
        }
        if !it.alike.is_empty() {
            s.push_str(&format!(
                " Scoring alike (BIC within 10), not told apart decisively by this record: {}.",
                it.alike
                    .iter()
                    .map(|e| format!("`{}`", e.id()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        s.push('\n');
    }
    s.push_str(
        "\n## Residual tests after calibration (Rahideh et al. (2008), lags +-20)\n\n\
                | channel | test | outside 95 % band | peak (lag) | passes (family 95 %) |\n\
                | --- | --- | --- | --- | --- |\n",
    );
    for a in &d.after {
        for t in &a.tests {
            s.push_str(&format!(
                "| {} | {} | {} of {} | {:.3} ({}) | {} |\n",
                a.channel,
                t.name,
                t.outside,
                t.lags_tested,
                t.peak.1,
                t.peak.0,
                if t.passes() { "yes" } else { "no" }
            ));
        }
    }
    for a in &d.after {
        s.push_str(&format!(
            "\n{}: Ljung-Box Q = {:.1}, p = {:.2e}; {:.0} % of the residual variance below 1 Hz.",
            a.channel,
            a.ljung_box.0,
            a.ljung_box.1,
            100.0 * a.low_frequency_share
        ));
    }
    s.push_str("\n\n## Unexplained\n\n");
    if d.unexplained.is_empty() {
        s.push_str("Nothing: both residuals are at the noise floor and white.\n");
    }
    for u in &d.unexplained {
        s.push_str(&format!("- {u}\n"));
    }
    for c in &d.clues {
        s.push_str(&format!(
            "\n### Clues: {}\n\n| measurement | value |\n| --- | --- |\n",
            c.channel
        ));
        for p in &c.inputs {
            s.push_str(&format!(
                "| correlation with {} (peak over +-1 s) | {:.3} at {:+.2} s (95 % band +-{:.3}) |\n",
                p.name, p.value, p.lag, p.band
            ));
        }
        s.push_str(&format!(
            "| spectral peak above 0.2 Hz | {:.2} Hz, {:.1} times the median density |\n\
             | worst tenth of the record | {:.1}-{:.1} s, {:.0} % of the energy |\n",
            c.spectral_peak.0,
            c.spectral_peak.1,
            c.time_concentration.1,
            c.time_concentration.2,
            100.0 * c.time_concentration.0
        ));
        for r in &c.regions {
            let bins: Vec<String> = r
                .bins
                .iter()
                .map(|b| format!("{}: {:.2e}", b.0, b.1))
                .collect();
            s.push_str(&format!(
                "| RMS by {} | {} |\n",
                r.variable,
                bins.join(", ")
            ));
        }
        for (name, r) in &c.states {
            s.push_str(&format!("| correlation with the {name} | {r:.3} |\n"));
        }
        if c.hints.is_empty() {
            s.push_str("\nNo measurement passes its threshold.\n");
        }
        for h in &c.hints {
            s.push_str(&format!("\n- {h}"));
        }
        s.push('\n');
    }
    s.push_str(
        "\nCaveat: the uncertainties assume white Gaussian residuals; where the residual \
         tests fail they are optimistic. The acceptance of an effect does not: it also \
         scores it with an AR(4) noise model, asks for a share of the excess and confirms it \
         out of sample.\n",
    );
    s
}

fn series(name: &str, t: &[f64], y: &[f64]) -> Series {
    Series {
        name: name.to_string(),
        points: t.iter().copied().zip(y.iter().copied()).collect(),
        on_top: false,
    }
}

/// A measured channel: a thin line over the models ([`Series::on_top`]).
fn measured(t: &[f64], y: &[f64]) -> Series {
    Series {
        on_top: true,
        ..series("measured", t, y)
    }
}

fn fit_figure(record: &Record, given: &Trajectory, last: &Trajectory, caption: &str) -> Figure {
    Figure {
        caption: caption.into(),
        x_label: "time (s)".into(),
        panels: (0..2)
            .map(|c| Panel {
                title: format!("{} (rad)", CHANNELS[c]),
                series: vec![
                    series("given model", &record.time, given.channel(c)),
                    series("calibrated model", &record.time, last.channel(c)),
                    measured(&record.time, record.channel(c)),
                ],
            })
            .collect(),
    }
}

fn residual_figure(record: &Record, d: &Diagnosis) -> Figure {
    Figure {
        caption: "residuals, measured - simulated".into(),
        x_label: "time (s)".into(),
        panels: (0..2)
            .map(|c| Panel {
                title: format!("{} residual (rad)", CHANNELS[c]),
                series: vec![
                    series("given model", &record.time, &d.before[c].residual),
                    series("calibrated model", &record.time, &d.after[c].residual),
                ],
            })
            .collect(),
    }
}

fn correlation_figure(a: &[ChannelAnalysis; 2], stage: &str) -> Figure {
    let mut panels = Vec::new();
    for c in a {
        for t in c
            .tests
            .iter()
            .filter(|t| !t.name.contains("e^2") && !t.name.contains("e U"))
        {
            let lags = t.values.len() as isize / 2;
            let x: Vec<f64> = (-lags..=lags).map(|l| l as f64).collect();
            let band = |v: f64| {
                series(
                    if v > 0.0 { "+95 % band" } else { "-95 % band" },
                    &x,
                    &vec![v; x.len()],
                )
            };
            panels.push(Panel {
                title: format!("{}: {}", c.channel, t.name),
                series: vec![
                    series("correlation", &x, &t.values),
                    band(t.band),
                    band(-t.band),
                ],
            });
        }
    }
    Figure {
        caption: format!("residual correlation tests (Rahideh et al. (2008)), {stage}"),
        x_label: "lag (samples)".into(),
        panels,
    }
}

/// Writes every report file into `dir` (created if needed) and returns
/// their paths.
pub fn write_report(
    dir: &Path,
    d: &Diagnosis,
    record: &Record,
    source: &str,
    rig: (&RecordConventions, &Estimated),
) -> Result<Vec<PathBuf>, DiagnoseError> {
    let out = |path: &Path, message: String| DiagnoseError::Output {
        path: path.display().to_string(),
        message,
    };
    std::fs::create_dir_all(dir).map_err(|e| out(dir, e.to_string()))?;
    let mut written = Vec::new();
    let mut text = |name: &str, body: String| -> Result<(), DiagnoseError> {
        let path = dir.join(name);
        std::fs::write(&path, body).map_err(|e| out(&path, e.to_string()))?;
        written.push(path);
        Ok(())
    };
    let mut json = report_json(d, record, source);
    let sources: Vec<String> = d.records.iter().map(|r| r.source.clone()).collect();
    json["record_conventions"] = conventions_json(rig.0, rig.1, &sources);
    text(
        "report.json",
        serde_json::to_string_pretty(&json)
            .map_err(|e| out(&dir.join("report.json"), e.to_string()))?,
    )?;
    text(
        "report.md",
        report_markdown(d, record, source) + &conventions_markdown(rig.0, rig.1, &sources),
    )?;
    // The calibrated file carries the posterior uncertainties (relative),
    // a prior for the next record of the same rig.
    let mut posterior = trms::config::Uncertainty::default();
    for p in &d.parameters {
        let relative = p.sigma.min(p.prior_sigma);
        if relative.is_finite() && relative > 0.0 {
            posterior
                .set(p.name, relative)
                .map_err(|e| out(&dir.join("calibrated.toml"), e.to_string()))?;
        }
    }
    text(
        "calibrated.toml",
        format!(
            "{}\n{}",
            d.last.config.to_toml_with(&posterior),
            rig.0.to_toml(rig.1, &sources)
        ),
    )?;
    for (name, figure) in [
        (
            "fit.png",
            fit_figure(
                record,
                &d.given_trajectory,
                &d.last.trajectory,
                "measured and simulated angles",
            ),
        ),
        ("residuals.png", residual_figure(record, d)),
        (
            "correlation_before.png",
            correlation_figure(&d.before, "given model"),
        ),
        (
            "correlation_after.png",
            correlation_figure(&d.after, "calibrated model"),
        ),
    ] {
        let path = dir.join(name);
        figure
            .save_png(&path)
            .map_err(|e| out(&path, e.to_string()))?;
        written.push(path);
    }
    if d.records.len() > 1 {
        for (k, r) in d.records.iter().enumerate() {
            let path = dir.join(format!("fit_{}.png", k + 1));
            let own = record.segment(k);
            let part = |tr: &Trajectory| Trajectory {
                pitch: tr.pitch[r.rows.clone()].to_vec(),
                yaw: tr.yaw[r.rows.clone()].to_vec(),
                shift: Vec::new(),
            };
            fit_figure(
                &own,
                &part(&d.given_trajectory),
                &part(&d.last.trajectory),
                &format!("fitted record {}: {}", k + 1, r.source),
            )
            .save_png(&path)
            .map_err(|e| out(&path, e.to_string()))?;
            written.push(path);
        }
    }
    for (k, h) in d.holdout.iter().enumerate() {
        let path = dir.join(format!("holdout_{}.png", k + 1));
        fit_figure(
            &h.record,
            &h.before,
            &h.after,
            &format!("held out (never fitted): {}", h.source),
        )
        .save_png(&path)
        .map_err(|e| out(&path, e.to_string()))?;
        written.push(path);
    }
    Ok(written)
}
