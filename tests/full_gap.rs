//! `trms gap` (`trms_tools::gap`): the full model's gap to the reduced
//! one as the pads stiffen. The compliance is a perturbation of the rigid
//! joints of first order in 1/stiffness, so the gap must fall by the
//! factor the pads stiffen by (docs/full-model.md), whether they are
//! stiffened by `--pads` or by the configuration's `[pads]` table.

use trms::config::Config;
use trms_tools::gap::{gap_table, parse_cases, parse_pads, GapRow, GapSettings};

fn settings() -> GapSettings {
    GapSettings {
        interval: 0.01,
        rtol: 1e-8,
        duration: Some(3.0),
    }
}

fn rows(config: &Config, pads: &str) -> Vec<GapRow> {
    let cases = parse_cases("step-main,sine-main").unwrap();
    let mut calls = 0;
    let rows = gap_table(
        config,
        &cases,
        &parse_pads(pads).unwrap(),
        settings(),
        |done, total, _| {
            calls += 1;
            assert_eq!(done, calls);
            assert!(done <= total);
        },
    )
    .unwrap();
    assert_eq!(
        calls,
        cases.len() * (rows.len() / cases.len() + 1),
        "progress after every run"
    );
    rows
}

#[test]
fn the_gap_falls_like_one_over_the_stiffness() {
    let rows = rows(&Config::default(), "paper,stiff,stiffer");
    assert_eq!(rows.len(), 6);
    for case in rows.chunks(3) {
        // The paper's pads: a visible gap (the pads give under the
        // rotor's torques), well below the motion itself.
        let paper = &case[0];
        assert!(
            paper.pitch.max > 1e-5 && paper.pitch.max < 1e-2,
            "{paper:?}"
        );
        assert!(paper.yaw.max > 1e-5 && paper.yaw.max < 1e-2, "{paper:?}");
        for pair in case.windows(2) {
            for (a, b) in [
                (pair[0].pitch.rmse, pair[1].pitch.rmse),
                (pair[0].yaw.rmse, pair[1].yaw.rmse),
                (pair[0].pitch.max, pair[1].pitch.max),
                (pair[0].yaw.max, pair[1].yaw.max),
            ] {
                let ratio = a / b;
                assert!(
                    (8.0..12.5).contains(&ratio),
                    "{}: pads {} -> {}: gap {a:e} -> {b:e} (ratio {ratio})",
                    pair[0].case.name,
                    pair[0].pads.label,
                    pair[1].pads.label
                );
            }
        }
        // RMSE never exceeds the maximum.
        for r in case {
            assert!(r.pitch.rmse <= r.pitch.max && r.yaw.rmse <= r.yaw.max);
        }
    }
}

#[test]
fn the_configurations_pads_are_the_base_of_the_factors() {
    // Pads ten times the paper's in the [pads] table at factor 1 are the
    // paper's at factor 10: the same runs, the same gaps.
    let stiff = Config::parse(
        "[pads]\nCp_translational = 1e6\nRp_translational = 10.0\nCp_rotational = 100.0\nRp_rotational = 0.1\n",
        "stiff.toml",
    )
    .unwrap();
    let a = rows(&stiff, "1");
    let b = rows(&Config::default(), "stiff");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.values, y.values);
        assert_eq!((x.pitch, x.yaw), (y.pitch, y.yaw), "{}", x.case.name);
    }
}
