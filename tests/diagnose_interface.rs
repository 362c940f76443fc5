//! `trms diagnose` estimates the interface polynomials (docs/model.md
//! section 2): a twin rig whose static curve from command to motor
//! voltage is not Table 1's, recorded in the rig's units (PWM duty,
//! 4096-count encoders zeroed at rest, no other noise), one motor per
//! record, steps at several command levels and a PRBS, fitted jointly
//! with two records held out, with the example's twin-rig prior. Run
//! with `cargo test --profile test-release -p trms-tests --test
//! diagnose_interface -- --nocapture`.

mod rig_records;

use rig_records::{
    cpu_seconds, holdout_in_floors, prbs, record_of_duty, run_jointly, steps, twin_text, twin_truth,
};
use trms::config::Config;
use trms_tools::diagnose::Diagnosis;

/// The twin rig's interface polynomials (docs/model.md section 2: V =
/// c1 U + c2 U^2 + c3 U^3 + c4 U^4), main then tail: the linear terms of
/// Table 1 (6.5, 5.3), the others changed substantially (a2 2.5 times
/// Table 1's, a3 almost 3 times, a4 and b4 not 0, b2 of the other sign).
/// Both curves are monotone on [-2.5, 2.5] V (dV/dU there >= 1.5 V/V:
/// checked in [`the_twin_curves_are_physical`]).
const TWIN_CURVES: [[f64; 4]; 2] = [[6.5, 1.0, -0.2, -0.06], [5.3, -0.25, -0.08, 0.03]];

/// Table 1's interface polynomials (docs/model.md section 2).
const TABLE_CURVES: [[f64; 4]; 2] = [[6.5, 0.3928, -0.072, 0.0], [5.3, 0.0344, -0.0483, 0.0]];

/// A record in the rig's units: rows of time, Um, Ut, pitch, yaw.
type RigRecord = Vec<[f64; 5]>;

/// The names of the coefficients, main then tail.
const COEFFICIENTS: [[&str; 4]; 2] = [["a1", "a2", "a3", "a4"], ["b1", "b2", "b3", "b4"]];

/// V(U) of a polynomial, written out (Horner's scheme would be the
/// code's).
fn voltage(c: &[f64; 4], u: f64) -> f64 {
    c[0] * u + c[1] * u.powi(2) + c[2] * u.powi(3) + c[3] * u.powi(4)
}

/// The twin rig of seed 2026 (every parameter a record informs off by a
/// factor between 0.4 and 2.5) with the interface curves of
/// [`TWIN_CURVES`].
fn truth() -> Config {
    let mut truth = twin_truth(2026);
    for (names, values) in COEFFICIENTS.iter().zip(TWIN_CURVES) {
        for (name, value) in names.iter().zip(values) {
            truth.parameters.set(name, value).unwrap();
        }
    }
    truth
}

/// The fitted records (main: steps at four levels, a PRBS; tail: steps
/// at four levels of both signs, a PRBS) and the held-out ones (main
/// steps at other levels, a tail PRBS), duty in [-1, 1]: commands of
/// 0.375-1.75 V on the main motor, -1.5-1.5 V on the tail.
fn records(truth: &Config) -> (Vec<RigRecord>, Vec<RigRecord>) {
    let fitted = vec![
        record_of_duty(truth, 0, &steps(&[0.15, 0.35, 0.55, 0.7])),
        record_of_duty(truth, 0, &prbs(51, (0.25, 0.6))),
        record_of_duty(truth, 1, &steps(&[-0.6, -0.3, 0.3, 0.6])),
        record_of_duty(truth, 1, &prbs(52, (-0.5, 0.5))),
    ];
    let held_out = vec![
        record_of_duty(truth, 0, &steps(&[0.6, 0.3, 0.45, 0.2])),
        record_of_duty(truth, 1, &prbs(53, (-0.45, 0.55))),
    ];
    (fitted, held_out)
}

/// The worst held-out RMSE over records and channels, in quantization
/// floors, logged per record (a channel without a value counts as
/// infinitely far: every held-out record here logs both angles).
fn worst_holdout(d: &Diagnosis) -> f64 {
    holdout_in_floors(d)
        .into_iter()
        .flatten()
        .map(|f| if f.is_nan() { f64::INFINITY } else { f })
        .fold(0.0, f64::max)
}

#[test]
fn the_twin_curves_are_physical() {
    for c in TWIN_CURVES {
        for k in 0..=500 {
            let u = -2.5 + 0.01 * k as f64;
            let slope = (voltage(&c, u + 1e-6) - voltage(&c, u - 1e-6)) / 2e-6;
            assert!(slope >= 1.5, "{c:?} at {u}: {slope}");
        }
    }
}

/// The twin rig of [`truth`] calibrated from the example's twin-rig
/// prior (its interface coefficients a2..a4, b2..b4 among the uncertain
/// parameters): nothing added (the rig has no effect the configuration
/// lacks), every held-out record predicted within 1.5 quantization floors
/// on both channels, and the calibrated static curve at command levels
/// the records span within 5 % of the truth's departure from Table 1's
/// and within five of its reported standard uncertainties of the truth's,
/// with an uncertainty small enough to tell it from Table 1's curve. The same records calibrated with the curve held at Table
/// 1's (the prior without the coefficients) miss the held-out records by
/// more than 10 floors (61 measured): the polynomial is what closes the gap.
#[test]
fn a_twin_rigs_interface_curves_are_estimated_from_the_twin_rig_prior() {
    let truth = truth();
    let (fitted, held_out) = records(&truth);
    let text = twin_text();
    assert!(
        text.contains("a2 ="),
        "the twin-rig prior lacks the interface coefficients"
    );
    let (wall, cpu) = (std::time::Instant::now(), cpu_seconds());
    let (d, _, _, _) = run_jointly(&text, &fitted, &held_out);
    eprintln!(
        "joint calibration of 4 records (2 held out): {:.1} s wall, {:.1} s CPU",
        wall.elapsed().as_secs_f64(),
        cpu_seconds() - cpu
    );
    for p in &d.parameters {
        let t = truth.parameters.get(p.name).unwrap();
        eprintln!(
            "{}: truth {t:.5e}, estimate {:.5e} +- {:.2e} ({:+.1} sd), informed {}",
            p.name,
            p.value,
            p.std,
            (p.value - t) / p.std,
            p.informed
        );
    }
    assert!(d.added.is_empty(), "{:?}", d.added);
    let with_curve = worst_holdout(&d);
    assert!(with_curve <= 1.5, "held out: {with_curve:.2} floors");
    // The static curve where the records drive it: main 0.375-1.75 V,
    // tail -1.5-1.5 V.
    let mut told_apart = [false; 2];
    let mut misses = Vec::new();
    for (m, (motor, commands)) in [
        ("main", &[0.5, 1.0, 1.5][..]),
        ("tail", &[-1.5, -1.0, -0.5, 0.5, 1.0, 1.5][..]),
    ]
    .into_iter()
    .enumerate()
    {
        for &u in commands {
            let point = d
                .interface_curves
                .iter()
                .find(|c| c.motor == motor && c.command == u)
                .unwrap_or_else(|| panic!("no {motor} curve point at {u} V"));
            let (truth_v, table_v) = (voltage(&TWIN_CURVES[m], u), voltage(&TABLE_CURVES[m], u));
            eprintln!(
                "{motor} U = {u:+.1} V: truth {truth_v:.4} V, Table 1 {table_v:.4} V, calibrated {:.4} +- {:.1e} V",
                point.value, point.std
            );
            assert!((point.given - table_v).abs() < 1e-12);
            // The curve's change from Table 1 recovered to 5 %, and the
            // truth within 5 reported standard uncertainties (the fit ends
            // 3.3-3.9 of them off on the tail's reverse side, in a valley
            // of the motor and thrust constants next to the truth's).
            let error = (point.value - truth_v).abs();
            if error > 0.05 * (table_v - truth_v).abs() || error > 5.0 * point.std {
                misses.push(format!(
                    "{motor} at {u} V: {} +- {} against {truth_v}",
                    point.value, point.std
                ));
            }
            told_apart[m] |= (table_v - truth_v).abs() > 3.0 * point.std;
        }
    }
    assert!(misses.is_empty(), "{misses:?}");
    assert_eq!(
        told_apart,
        [true, true],
        "the uncertainty cannot tell the truth from Table 1"
    );

    // The same records with the curve held at Table 1's.
    let held: String = text
        .lines()
        .filter(|l| {
            !COEFFICIENTS
                .iter()
                .flatten()
                .any(|c| l.starts_with(&format!("{c} =")))
        })
        .collect::<Vec<_>>()
        .join("\n");
    let (d, _, _, _) = run_jointly(&held, &fitted, &held_out);
    assert!(d.interface_curves.is_empty());
    let table_curve = worst_holdout(&d);
    eprintln!("held out, worst: {with_curve:.2} floors with the curve estimated, {table_curve:.2} with Table 1's");
    assert!(
        table_curve > 10.0,
        "Table 1's curve: {table_curve:.2} floors"
    );
}
