//! `trms simulate` as a user runs it: options, files, errors.

use std::path::Path;
use std::process::{Command, Output};

fn trms(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trms"))
        .args(args)
        .output()
        .expect("trms runs")
}

/// Runs trms and requires success, showing its stderr otherwise.
fn trms_ok(args: &[&str]) {
    let out = trms(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn help_explains_every_option() {
    let out = trms(&["simulate", "--help"]);
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for option in [
        "--signal",
        "--motor",
        "--amplitude",
        "--frequency",
        "--inputs",
        "--duration",
        "--interval",
        "--config",
        "--tolerance",
        "--out",
    ] {
        assert!(help.contains(option), "--help lacks {option}");
    }
}

#[test]
fn a_step_writes_the_documented_csv_and_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("step.csv");
    trms_ok(&[
        "simulate",
        "--signal",
        "step",
        "--motor",
        "tail",
        "--amplitude",
        "1",
        "--duration",
        "2",
        "--interval",
        "0.05",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let (header, rows) = read_csv(&csv);
    assert_eq!(
        header.join(","),
        "time,Um,Ut,pitch,yaw,pitch_rate,yaw_rate,omega_main,omega_tail,i_main,i_tail,thrust_main,thrust_tail"
    );
    assert_eq!(rows.len(), 41);
    assert!((rows[40][0] - 2.0).abs() < 1e-12);
    assert!(rows.iter().all(|r| r[1] == 0.0 && r[2] == 1.0));
    // The tail motor spins up: the tail rotor speed grows, the main stays put.
    assert!(rows[40][8] > 50.0 && rows[40][7].abs() < 1.0);
    let png = std::fs::read(csv.with_extension("png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn csv_inputs_are_held_from_each_row_time() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in.csv");
    std::fs::write(&inputs, "time,Um,Ut\n0,0.5,0\n0.25,1.5,-0.5\n1.0,3.0,0\n").unwrap();
    let csv = dir.path().join("out.csv");
    trms_ok(&[
        "simulate",
        "--inputs",
        inputs.to_str().unwrap(),
        "--duration",
        "1.5",
        "--interval",
        "0.1",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let (_, rows) = read_csv(&csv);
    for r in &rows {
        let t = r[0];
        // Row values from their time on; 3.0 V is clamped to 2.5 V.
        let expected = if t < 0.25 - 1e-9 {
            (0.5, 0.0)
        } else if t < 1.0 - 1e-9 {
            (1.5, -0.5)
        } else {
            (2.5, 0.0)
        };
        assert_eq!((r[1], r[2]), expected, "t = {t}");
    }
}

#[test]
fn bad_files_get_one_clear_error_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("c.toml");
    let csv = dir.path().join("o.csv");
    for (text, needle) in [
        ("[parameters]\nRamm = 8.0\n", "unknown parameter 'Ramm'"),
        ("[parameters]\nJmy = -1.0\n", "Jmy = -1"),
        (
            "[effects]\ncable_stiffnes = false\n",
            "unknown effect 'cable_stiffnes'",
        ),
        ("[parameters\n", "c.toml"),
    ] {
        std::fs::write(&config, text).unwrap();
        let out = trms(&[
            "simulate",
            "--config",
            config.to_str().unwrap(),
            "--duration",
            "0.1",
            "--out",
            csv.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(needle),
            "{text:?}: {err}"
        );
        assert!(!err.contains("panicked"));
    }
    let inputs = dir.path().join("in.csv");
    std::fs::write(&inputs, "time,Um,Ut\n0,1,0\n0.5,1,zero\n").unwrap();
    let out = trms(&[
        "simulate",
        "--inputs",
        inputs.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("in.csv:3") && err.contains("'zero' is not a number"),
        "{err}"
    );
    let out = trms(&[
        "simulate",
        "--tolerance",
        "0.5",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("tolerance"));
    // Durations and intervals a run cannot honour are refused before any
    // work, never a crash (1e18 samples would not fit in memory).
    for (args, needle) in [
        (vec!["--duration", "-1"], "duration -1 s"),
        (vec!["--interval", "-0.01"], "output interval -0.01 s"),
        (vec!["--duration", "1e6", "--interval", "1e-12"], "samples"),
    ] {
        let mut all = vec!["simulate", "--out", csv.to_str().unwrap()];
        all.extend(&args);
        let out = trms(&all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        assert!(
            err.contains(needle) && err.starts_with("trms: error:"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_config_changes_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("c.toml");
    // Without the cable, a tail step drifts in yaw far beyond the cable-held angle.
    std::fs::write(&config, "[effects]\ncable_stiffness = false\n").unwrap();
    let run = |config: Option<&Path>, name: &str| {
        let csv = dir.path().join(name);
        let mut args = vec![
            "simulate",
            "--motor",
            "tail",
            "--amplitude",
            "1",
            "--duration",
            "60",
            "--out",
            csv.to_str().unwrap(),
        ];
        if let Some(c) = config {
            args.extend(["--config", c.to_str().unwrap()]);
        }
        trms_ok(&args);
        read_csv(&csv).1.last().unwrap()[4]
    };
    let free = run(Some(&config), "free.csv");
    let held = run(None, "held.csv");
    assert!(free > 10.0 && held < 2.5, "free {free}, held {held}");
}

// `trms graph` and `trms simulate --model full` (the bond-graph module).

#[test]
fn graph_prints_dot_with_strokes_and_file_errors_name_the_line() {
    let out = trms(&[
        "graph",
        "--dot",
        "--file",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/bond_graphs/dc_motor.toml"
        ),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dot = String::from_utf8(out.stdout).unwrap();
    assert!(dot.starts_with("digraph") && dot.contains("arrowhead=teelnormal"));
    // The full TRMS summary: its 61 states.
    let out = trms(&["graph"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("61 states") && text.contains("beam.phi"),
        "{text}"
    );
    // A malformed file: the error names the line and the element.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[[element]]\nname = \"m\"\nkind = \"I\"\ninertia = 0.0\n",
    )
    .unwrap();
    let out = trms(&["graph", "--dot", "--file", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("line 1") && err.contains("'m'") && err.contains("inertia"),
        "{err}"
    );
}

#[test]
fn simulate_full_model_writes_the_same_csv_columns() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("full.csv");
    let out = trms(&[
        "simulate",
        "--model",
        "full",
        "--duration",
        "2",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("time,Um,Ut,pitch,yaw"));
    assert_eq!(lines.count(), 201);
}
