//! `trms diagnose` on records in a rig's own units: normalized PWM
//! commands, angles from 4096-count encoders zeroed where the run
//! started, a sample of input delay, one motor per record, 15 s at
//! 100 Hz, several records of one rig with some held out. The records are
//! made here by simulating a known rig and converting its inputs and
//! angles into the rig's units by hand (the inverse of the `[record]`
//! table's conventions, written out independently of the tool's
//! conversion), then rounding the angles to encoder counts, with no
//! other noise. Run with `cargo test --release -p trms-tests --test
//! diagnose_rig`.

mod rig_records;

use rig_records::{
    cpu_seconds, holdout_in_floors, prbs, quantization_floor, record_of_duty, run_jointly,
    twin_text, twin_truth, COUNT, TABLE, TWIN_FACTORS,
};
use trms::config::Config;
use trms::plant::Effect;
use trms_tools::diagnose::rig::{self, Gain, Offset, RecordConventions};
use trms_tools::diagnose::synthetic::Rng;
use trms_tools::diagnose::Diagnosis;

/// A record of `truth` in the rig's units of [`TABLE`]: 15 s at 100 Hz,
/// 1 s at rest, then a pseudo-random binary sequence of duty levels on
/// one motor (`motor` 0 main, 1 tail; the other at 0), 0.3 s clock. Each
/// angle is read by its encoder: the rig's zero is where the run started
/// (the beam at rest), the count is the angle's nearest multiple of
/// [`COUNT`], yaw counted the other way. The commands reach the motors
/// one sample late.
fn rig_record(truth: &Config, motor: usize, seed: u64, levels: (f64, f64)) -> Vec<[f64; 5]> {
    rig_record_with_pulse(truth, motor, seed, levels, None)
}

/// The record of [`rig_record`], with the duty set to `pulse.2` over the
/// rows `pulse.0..pulse.1` (a command beyond the interface's range: a
/// saturated command).
fn rig_record_with_pulse(
    truth: &Config,
    motor: usize,
    seed: u64,
    levels: (f64, f64),
    pulse: Option<(usize, usize, f64)>,
) -> Vec<[f64; 5]> {
    let mut duty = prbs(seed, levels);
    if let Some((from, to, level)) = pulse {
        duty[from..to].fill(level);
    }
    record_of_duty(truth, motor, &duty)
}

/// Diagnoses the first of `records` with the others held out, as
/// `trms diagnose A.csv --holdout B.csv C.csv --config` does.
fn run(
    text: &str,
    records: &[Vec<[f64; 5]>],
) -> (Diagnosis, rig::Prepared, RecordConventions, Config) {
    run_jointly(text, &records[..1], &records[1..])
}

/// What the diagnosis `d` of `prepared` estimated of the conventions, as
/// `trms diagnose` reports it.
fn estimated(
    d: &Diagnosis,
    prepared: &rig::Prepared,
    conventions: &RecordConventions,
) -> rig::Estimated {
    rig::estimated(conventions, prepared, d)
}

/// The truth of the quantization tests: the configuration of [`TABLE`].
fn table_truth() -> Config {
    rig::parse_config(TABLE, "rig.toml").unwrap().0
}

#[test]
fn the_record_table_parses_with_its_errors_naming_the_key_and_line() {
    let (config, _, c) = rig::parse_config(TABLE, "rig.toml").unwrap();
    assert_eq!(config.parameters.Ram, 8.0);
    assert_eq!(c.command_gain, [Gain::Given(2.5), Gain::Given(-2.5)]);
    assert_eq!(c.angle_gain, [1.0, -1.0]);
    assert_eq!(c.offset, [Offset::Start, Offset::Start]);
    assert_eq!(c.delay, 0.01);
    assert!(!c.estimate_delay);
    let (_, _, c) = rig::parse_config("[record]\ndelay = \"estimate\"\n", "x").unwrap();
    assert!(c.estimate_delay);
    let (_, _, c) = rig::parse_config(
        "[record]\nUm_gain = \"estimate\"\nyaw_offset = \"estimate\"\npitch_offset = -0.5\n\
         pitch_resolution = 0.0015\n",
        "x",
    )
    .unwrap();
    assert_eq!(c.command_gain[0], Gain::Estimate);
    assert_eq!(c.offset, [Offset::Given(-0.5), Offset::Estimate]);
    assert_eq!(c.resolution, [Some(0.0015), None]);
    let err = |text: &str| rig::parse_config(text, "rig.toml").unwrap_err().to_string();
    assert!(err("[record]\nUm_gain = 0\n").contains("Um_gain = 0"));
    assert!(err("[record]\nUm_gain = nan\n").contains("Um_gain = nan"));
    assert!(err("[record]\ndelay = -1\n").contains("delay = -1"));
    assert!(err("[record]\npitch_offset = \"rest\"\n").contains("\"start\""));
    assert!(err("[record]\nUm_gian = 2\n").contains("no key 'Um_gian'"));
    assert!(err("[record]\nyaw_resolution = 0\n").contains("yaw_resolution"));
    // Errors in the rest of the file still reach the user: the unknown
    // parameter, and a syntax error with its line.
    let e = err("[record]\nUm_gain = 2.5\n\n[parameters]\nRamm = 1\n");
    assert!(e.contains("unknown parameter 'Ramm'"), "{e}");
    let e = err("[record]\nUm_gain = 2.5\n\n[parameters]\nRam = \n");
    assert!(e.contains("line 5"), "{e}");
}

#[test]
fn the_conversion_inverts_the_rigs_units_and_detects_the_encoder_step() {
    let truth = table_truth();
    let rows = rig_record(&truth, 0, 3, (0.3, 0.6));
    let (_, _, conventions) = rig::parse_config(TABLE, "rig.toml").unwrap();
    let rest = truth.plant().unwrap().rest_state();
    let record = conventions.to_model(&rows, rest[0], [1.0; 2]).unwrap();
    // The model's commands are the duty times 2.5, one row late.
    for k in 1..rows.len() {
        assert_eq!(record.um[k], 2.5 * rows[k - 1][1]);
        assert_eq!(record.ut[k], 0.0);
    }
    // The first sample is the rest pitch and yaw 0; later ones follow the
    // counts with yaw's sign turned.
    assert!((record.pitch[0] - rest[0]).abs() < 1e-15);
    assert_eq!(record.yaw[0], 0.0);
    assert!((record.yaw[700] + rows[700][4]).abs() < 1e-15);
    // One count, detected.
    assert!((record.resolution[0] / COUNT - 1.0).abs() < 1e-9);
    assert!(record.noise_floor(0) >= (1.0 - 1e-9) * quantization_floor());
}

/// A record of the model itself in the rig's units, quantized and nothing
/// else: the noise floor is the rounding error's, not 1e-17 rad; the
/// model explains the record and its held-out twins to the floor and
/// nothing is added.
#[test]
fn quantized_records_of_the_model_itself_are_at_the_floor_and_add_nothing() {
    let truth = table_truth();
    let records = vec![
        rig_record(&truth, 0, 1, (0.3, 0.6)),
        rig_record(&truth, 0, 2, (0.2, 0.5)),
        rig_record(&truth, 1, 3, (-0.4, 0.4)),
    ];
    let (d, _, _, _) = run(TABLE, &records);
    let floor = quantization_floor();
    for c in 0..2 {
        assert!(
            d.before[c].noise_floor >= (1.0 - 1e-9) * floor
                && d.before[c].noise_floor < 1.5 * floor,
            "{}",
            d.before[c].noise_floor
        );
    }
    assert!(d.added.is_empty(), "{:?}", d.added);
    assert!(d.after.iter().all(|a| a.at_noise()));
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
    assert_eq!(d.holdout.len(), 2);
    for h in &d.holdout {
        for c in 0..2 {
            assert!(
                h.rmse_after[c] <= 1.5 * floor,
                "{} channel {c}: {:.2e} against {:.2e}",
                h.source,
                h.rmse_after[c],
                floor
            );
        }
    }
    assert!(trms_tools::diagnose::report::verdict(&d).starts_with("The calibrated model explains"));
}

/// The rig of [`TABLE`] with a pitch Coulomb friction (0.004 N m, twice
/// the library value) that the given configuration lacks, main motor
/// records only: the tool names the hidden friction and nothing else,
/// and predicts the held-out records' pitch to 1.5 quantization floors.
#[test]
fn a_hidden_friction_is_found_on_quantized_records_and_confirmed_on_held_out_ones() {
    let mut truth = table_truth();
    truth.effects.set(Effect::PitchCoulombFriction, true);
    truth.parameters.Fc_pitch = 0.004;
    let records = vec![
        rig_record(&truth, 0, 11, (0.25, 0.65)),
        rig_record(&truth, 0, 12, (0.3, 0.55)),
        rig_record(&truth, 0, 13, (0.2, 0.6)),
    ];
    let (d, _, _, _) = run(TABLE, &records);
    assert_eq!(d.added, vec![Effect::PitchCoulombFriction]);
    let floor = quantization_floor();
    for h in &d.holdout {
        assert!(
            h.rmse_after[0] <= 1.5 * floor,
            "{}: pitch {:.2e} against {:.2e}",
            h.source,
            h.rmse_after[0],
            floor
        );
        assert!(h.rmse_after[0] < h.rmse_before[0]);
    }
}

/// Normalized commands whose gain the table leaves to estimate, and a yaw
/// zeroed at an arbitrary angle with its offset to estimate: the gain
/// (2.5 V per unit; the conversion starts from 2.5 / 0.65) and the offset
/// come back within three of their reported uncertainties. The gain's
/// includes the held parameters' 5 % priors (the main rotor's drag and
/// resistance trade with it: the rotor speed is not measured), so it is
/// no tighter than about them: under 5 % of the gain, and under 0.4 %
/// were the held values exact.
#[test]
fn an_estimated_gain_and_offset_come_back_within_their_uncertainties() {
    let truth = table_truth();
    let mut records = vec![rig_record(&truth, 0, 21, (0.25, 0.65))];
    // The yaw encoder was zeroed 0.4 rad away from the cable's neutral.
    for r in records[0].iter_mut() {
        r[4] -= 0.4;
    }
    let text = TABLE
        .replace("Um_gain = 2.5", "Um_gain = \"estimate\"")
        .replace("yaw_offset = \"start\"", "yaw_offset = \"estimate\"");
    let (d, prepared, conventions, _) = run(&text, &records);
    let e = estimated(&d, &prepared, &conventions);
    let (gain, std) = e.command_gain[0].unwrap();
    let conditional = e.conditional.command_gain[0].unwrap();
    eprintln!("Um_gain {gain} +- {std} (conditional {conditional})");
    assert!(
        (gain - 2.5).abs() <= 3.0 * std && std < 0.05 * 2.5 && conditional < 0.01,
        "{gain} +- {std}"
    );
    // Model yaw = -measured + offset: the truth's offset is -0.4 (the
    // measured yaw is -(model yaw) - 0.4).
    let (offset, std) = e.offset[0][1].unwrap();
    eprintln!("yaw_offset {offset} +- {std}");
    assert!((offset + 0.4).abs() <= 3.0 * std, "{offset} +- {std}");
    // The calibrated table carries the numbers.
    let table = conventions.to_toml(&e, &["fitted0".to_string()]);
    assert!(
        table.contains("Um_gain = 2.") && !table.contains("estimate"),
        "{table}"
    );
}

/// A twin rig: every parameter of [`TWIN_FACTORS`] off by a factor
/// between 0.4 and 2.5 (log-uniform, seeded by `seed`), diagnosed with
/// the example's wide prior on one main-motor record, two more held out
/// (the main motor's gain to estimate where `estimate_gain`).
fn twin_rig(seed: u64, estimate_gain: bool) -> Diagnosis {
    let mut truth = table_truth();
    let mut rng = Rng(seed);
    let mut factors = Vec::new();
    for name in TWIN_FACTORS {
        let f = (0.4f64.ln() + rng.uniform() * (2.5f64 / 0.4).ln()).exp();
        let v = truth.parameters.get(name).unwrap();
        truth.parameters.set(name, v * f).unwrap();
        factors.push(format!("{name} x{f:.2}"));
    }
    eprintln!("twin rig: {}", factors.join(", "));
    let records = vec![
        rig_record(&truth, 0, seed + 1, (0.25, 0.6)),
        rig_record(&truth, 0, seed + 2, (0.3, 0.55)),
        rig_record(&truth, 0, seed + 3, (0.2, 0.5)),
    ];
    let mut text = twin_text();
    if estimate_gain {
        text = text.replace("Um_gain = 2.5", "Um_gain = \"estimate\"");
    }
    let (d, _, _, _) = run(&text, &records);
    for h in &d.holdout {
        eprintln!(
            "{}: pitch {:.2e} -> {:.2e} ({:.2} floors)",
            h.source,
            h.rmse_before[0],
            h.rmse_after[0],
            h.rmse_after[0] / h.noise_floor[0]
        );
    }
    d
}

/// The calibrated twin rig predicts the held-out pitch within 1.5
/// quantization floors, where the given model misses it by more than 10.
fn assert_twin_rig_calibrated(seed: u64, estimate_gain: bool) {
    let d = twin_rig(seed, estimate_gain);
    let floor = quantization_floor();
    for h in &d.holdout {
        assert!(h.rmse_before[0] > 10.0 * floor);
        assert!(
            h.rmse_after[0] <= 1.5 * floor,
            "{}: pitch {:.2e} against {:.2e}",
            h.source,
            h.rmse_after[0],
            floor
        );
    }
}

#[test]
fn a_twin_rig_far_from_table_1_is_calibrated_from_the_wide_prior() {
    assert_twin_rig_calibrated(2026, false);
}

#[test]
fn twin_rigs_with_normalized_commands_of_unknown_gain_are_calibrated() {
    for seed in [11, 99] {
        assert_twin_rig_calibrated(seed, true);
    }
}

#[test]
fn twin_rigs_of_more_seeds_are_calibrated() {
    for seed in [123, 4242] {
        assert_twin_rig_calibrated(seed, false);
    }
}

/// The twin rig whose estimated gain once traded off with its motor and
/// thrust constants (the gain was then carried by the interface's linear
/// coefficient, and the fit settled where the held-out records missed by
/// 2.4-3.8 floors): with the gain fitted as a factor on the command
/// itself, before the interface's clamp and polynomial, it is calibrated
/// like the others, and the report's first line says so.
#[test]
fn the_twin_rig_whose_gain_traded_off_with_its_thrust_is_calibrated() {
    let d = twin_rig(7, true);
    let verdict = trms_tools::diagnose::report::verdict(&d);
    eprintln!("{verdict}");
    let floor = quantization_floor();
    for h in &d.holdout {
        assert!(h.rmse_before[0] > 10.0 * floor);
        assert!(h.rmse_after[0] <= 1.5 * floor, "{}", h.source);
    }
    assert!(!verdict.starts_with("NOT EXPLAINED"), "{verdict}");
}

/// Several records of one twin rig fitted jointly, two held out, with
/// what real records bring: normalized commands whose gain is to be
/// estimated, one motor per record, a saturated command (a 0.15 s pulse
/// of duty 1.2, beyond the interface's 2.5 V), a pulse test that logged the pitch
/// only (its yaw column empty throughout), a few missing angle cells, a
/// gap of missing rows, and a yaw zeroed away from the cable's neutral
/// with its offset to estimate per record. One parameter set explains
/// every fitted record and predicts the held-out ones to the
/// quantization floor; nothing is added (the rig has no effect the
/// configuration lacks); the estimated gain, the delay and every
/// record's yaw offset come back within three of their reported
/// uncertainties.
#[test]
fn several_records_of_a_twin_rig_are_fitted_jointly_with_missing_angles_and_held_out_ones() {
    let truth = twin_truth(2026);
    let mut pulse = rig_record(&truth, 0, 31, (0.2, 0.6));
    // The pulse test logged the pitch only.
    for r in pulse.iter_mut() {
        r[4] = f64::NAN;
    }
    let mut saturated = rig_record_with_pulse(&truth, 0, 32, (0.25, 0.55), Some((800, 815, 1.2)));
    // A few cells the logger missed, and 20 rows (0.2 s) not logged at all.
    for k in [200, 201, 650, 1100] {
        saturated[k][3] = f64::NAN;
    }
    saturated.drain(900..920);
    let tail = rig_record(&truth, 1, 33, (-0.5, 0.5));
    // The yaw encoder of each record zeroed away from the neutral.
    let yaw_zero = [0.0, 0.3, -0.25];
    let mut fitted = vec![pulse, saturated, tail];
    for (rows, zero) in fitted.iter_mut().zip(yaw_zero) {
        for r in rows.iter_mut() {
            r[4] -= zero;
        }
    }
    let held_out = vec![
        rig_record(&truth, 0, 34, (0.25, 0.55)),
        rig_record(&truth, 1, 35, (-0.4, 0.3)),
    ];
    let text = twin_text()
        .replace("Um_gain = 2.5", "Um_gain = \"estimate\"")
        .replace("yaw_offset = \"start\"", "yaw_offset = \"estimate\"")
        .replace("delay = 0.01", "delay = \"estimate\"");
    let (wall, cpu) = (std::time::Instant::now(), cpu_seconds());
    let (d, prepared, conventions, _) = run_jointly(&text, &fitted, &held_out);
    eprintln!(
        "joint calibration of 3 records (2 held out): {:.1} s wall, {:.1} s CPU",
        wall.elapsed().as_secs_f64(),
        cpu_seconds() - cpu
    );
    assert_eq!(d.records.len(), 3);
    assert!(d.added.is_empty(), "{:?}", d.added);
    let floor = quantization_floor();
    for (i, r) in d.records.iter().enumerate() {
        eprintln!(
            "{}: pitch {:.2e} -> {:.2e}, yaw {:.2e} -> {:.2e}",
            r.source, r.rmse_before[0], r.rmse_after[0], r.rmse_before[1], r.rmse_after[1]
        );
        assert!(r.rmse_after[0] <= 1.5 * floor, "{}: pitch", r.source);
        assert!(
            r.rmse_after[1] <= 1.5 * floor || (i == 0 && r.rmse_after[1].is_nan()),
            "{}: yaw",
            r.source
        );
    }
    // The pulse test's yaw is not scored: no RMSE from a channel it lacks.
    assert!(d.records[0].rmse_after[1].is_nan());
    let e = estimated(&d, &prepared, &conventions);
    assert_held_out_and_drive_within(&d, &e);
    // Model yaw = -measured + offset, measured = -(model yaw) - zero: the
    // truth's offset is -zero (the pulse test has no yaw to offset).
    for (i, zero) in yaw_zero.iter().enumerate().skip(1) {
        let (offset, std) = e.offset[i][1].unwrap();
        eprintln!("record {i}: yaw_offset {offset} +- {std}");
        assert!((offset + zero).abs() <= 3.0 * std, "{offset} +- {std}");
    }
    assert_replays_reproduce_the_report(&d, &prepared, &conventions, &fitted);
}

/// Every held-out record of `d` predicted within 1.5 quantization floors
/// on both channels, and the estimated main gain (truth 2.5) and delay
/// (truth one 10 ms row, to a fraction of a row) within three of their
/// reported uncertainties.
fn assert_held_out_and_drive_within(d: &Diagnosis, e: &rig::Estimated) {
    for (h, floors) in d.holdout.iter().zip(holdout_in_floors(d)) {
        for (c, f) in floors.into_iter().enumerate() {
            assert!(f <= 1.5, "{} channel {c}: {f:.2} floors", h.source);
        }
    }
    let (gain, std) = e.command_gain[0].unwrap();
    eprintln!("Um_gain {gain} +- {std}");
    assert!((gain - 2.5).abs() <= 3.0 * std, "{gain} +- {std}");
    let (delay, std) = e.delay.unwrap();
    eprintln!("delay {delay} +- {std}");
    assert!(
        (delay - 0.01).abs() <= 3.0 * std && std < 0.005,
        "{delay} +- {std}"
    );
}

/// The angles of `rows` (a record in the rig's units) replayed as
/// `trms simulate --config calibrated.toml --inputs NAME` replays them,
/// with the conventions `c`: the commands converted by its gains and
/// delay, the model simulated from rest at 10 ms intervals, the response
/// written back into the rig's units; (time, pitch, yaw) per sample.
fn replay(config: &Config, c: &RecordConventions, rows: &[[f64; 5]]) -> Vec<[f64; 3]> {
    use trms_tools::experiment::{self, InputSignal};
    let time: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let column = |j: usize| rows.iter().map(|r| r[j]).collect::<Vec<f64>>();
    let [um, ut] = c.commands(
        &time,
        &column(1),
        &column(2),
        c.given_command_gains().unwrap(),
    );
    let table = InputSignal::Table((0..rows.len()).map(|k| (time[k], um[k], ut[k])).collect());
    let plant = config.plant().unwrap();
    let rest_pitch = plant.rest_state()[0];
    let mut sim =
        trms::simulation::Simulation::at_rest(plant, trms::simulation::DEFAULT_TOLERANCE).unwrap();
    let samples = experiment::run(&mut sim, &table, time[time.len() - 1], 0.01, |_| {}).unwrap();
    c.replay_csv(&samples, rest_pitch)
        .unwrap()
        .lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[3], v[4]]
        })
        .collect()
}

/// The report of `d` written as `trms diagnose` writes it, and every
/// fitted record replayed with its `calibrated.toml` in the record's own
/// units (each with its own offsets, from its `[record.offsets."NAME"]`
/// table): the RMSE of the replay against the record, converted to rad,
/// is the report's RMSE after calibration within 3 % (the replay starts
/// at the model's rest and the diagnosis from fitted initial angles, and
/// it rounds the delay to whole rows). A yaw offset taken from another
/// record instead misses by about the difference of the two (0.25-0.55
/// rad, hundreds of floors). The `[record]` table's own offsets are the
/// first record's that logs each angle.
fn assert_replays_reproduce_the_report(
    d: &Diagnosis,
    prepared: &rig::Prepared,
    conventions: &RecordConventions,
    fitted: &[Vec<[f64; 5]>],
) {
    let e = estimated(d, prepared, conventions);
    let dir = std::env::temp_dir().join(format!("trms-diagnose-replay-{}", std::process::id()));
    trms_tools::diagnose::report::write_report(
        &dir,
        d,
        &prepared.record,
        "fitted0, fitted1, fitted2",
        (conventions, &e),
    )
    .unwrap();
    let path = dir.join("calibrated.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    eprintln!("{}", &text[text.find("[record]").unwrap()..]);
    let (config, _, calibrated) = rig::load_config(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(calibrated.per_record.len(), fitted.len());
    let rmse = |c: &RecordConventions, rows: &[[f64; 5]], channel: usize| {
        let replayed = replay(&config, c, rows);
        let errors: Vec<f64> = rows
            .iter()
            .filter(|r| !r[3 + channel].is_nan())
            .map(|r| {
                let k = (r[0] / 0.01).round() as usize;
                assert!((replayed[k][0] - r[0]).abs() < 1e-9);
                (replayed[k][1 + channel] - r[3 + channel]) * c.angle_gain[channel].abs()
            })
            .collect();
        (errors.iter().map(|x| x * x).sum::<f64>() / errors.len() as f64).sqrt()
    };
    for (i, rows) in fitted.iter().enumerate() {
        let own = calibrated.for_record(&format!("fitted{i}")).unwrap();
        for channel in 0..2 {
            let report = d.records[i].rmse_after[channel];
            if report.is_nan() {
                continue;
            }
            let replayed = rmse(&own, rows, channel);
            eprintln!(
                "fitted{i} channel {channel}: replay RMSE {replayed:.3e}, report {report:.3e}"
            );
            assert!(
                (replayed / report - 1.0).abs() < 0.03,
                "fitted{i} channel {channel}: replay {replayed:.3e}, report {report:.3e}"
            );
        }
    }
    // Record 1's yaw offset, the first estimated, is the [record] table's;
    // record 2 replayed with it misses.
    assert_eq!(
        calibrated.offset[1],
        Offset::Given(e.offset[1][1].unwrap().0)
    );
    assert!(rmse(&calibrated, &fitted[2], 1) > 100.0 * d.records[2].rmse_after[1]);
    // A record of no table: none.
    assert!(calibrated.for_record("other.csv").is_none());
}

/// Five 15 s records of one twin rig fitted jointly (main and tail motor
/// records, the gains given), two more held out: every fitted and
/// held-out record within 1.5 quantization floors, and the joint
/// calibration's wall and CPU time printed (the target: within 120 s on a
/// 2-core machine).
#[test]
fn five_records_of_a_twin_rig_are_calibrated_jointly() {
    let truth = twin_truth(4242);
    let fitted = vec![
        rig_record(&truth, 0, 41, (0.2, 0.6)),
        rig_record(&truth, 0, 42, (0.25, 0.55)),
        rig_record(&truth, 0, 43, (0.3, 0.5)),
        rig_record(&truth, 1, 44, (-0.5, 0.5)),
        rig_record(&truth, 1, 45, (-0.3, 0.4)),
    ];
    let held_out = vec![
        rig_record(&truth, 0, 46, (0.25, 0.6)),
        rig_record(&truth, 1, 47, (-0.4, 0.3)),
    ];
    let (wall, cpu) = (std::time::Instant::now(), cpu_seconds());
    let simulations = trms_tools::diagnose::record::simulation_count();
    let (d, _, _, _) = run_jointly(&twin_text(), &fitted, &held_out);
    eprintln!(
        "joint calibration of 5 records of 15 s (2 held out): {:.1} s wall, {:.1} s CPU, {} \
         simulations of all five records (besides those of one record for the Jacobian column \
         of its initial angles)",
        wall.elapsed().as_secs_f64(),
        cpu_seconds() - cpu,
        trms_tools::diagnose::record::simulation_count() - simulations
    );
    let floor = quantization_floor();
    assert_eq!(d.records.len(), 5);
    assert!(d.added.is_empty(), "{:?}", d.added);
    for (source, after) in d
        .records
        .iter()
        .map(|r| (&r.source, r.rmse_after))
        .chain(d.holdout.iter().map(|h| (&h.source, h.rmse_after)))
    {
        for (c, rmse) in after.iter().enumerate() {
            assert!(*rmse <= 1.5 * floor, "{source} channel {c}: {rmse:.2e}");
        }
    }
}

/// The joint test with a hidden effect: a twin rig (every parameter of
/// [`TWIN_FACTORS`] off by a seeded factor in 0.4-2.5) whose truth has
/// the DC motors' reaction torque and the rotors' gyroscopic coupling
/// (docs/model.md section 6, `reaction_torque`), which the given
/// configuration lacks. Three 15 s records fitted jointly (two of the
/// main motor, one of the tail), two more held out; normalized commands
/// whose main gain is to be estimated, the loop's one-sample delay to
/// estimate, 4096-count encoders zeroed at rest, yaw zeroed away from the
/// cable's neutral with its offset to estimate per record. The effect
/// found is the hidden one and only it; the held-out records are
/// predicted within 1.5 quantization floors; the gain, the delay and the
/// offsets come back within three of their reported uncertainties. (The
/// same rig without a hidden effect adds nothing: the test
/// `several_records_of_a_twin_rig_are_fitted_jointly_with_missing_angles_and_held_out_ones`.)
/// Three records of the twin rig of `seed` with a hidden reaction torque
/// fitted jointly, two held out (see the tests below), diagnosed: the
/// diagnosis and its estimates of the conventions, the records' yaw
/// zeros.
fn hidden_reaction_torque_jointly(seed: u64) -> (Diagnosis, rig::Estimated, [f64; 3]) {
    let mut truth = twin_truth(seed);
    truth.effects.set(Effect::ReactionTorque, true);
    let yaw_zero = [0.2, -0.15, 0.3];
    let mut fitted = vec![
        rig_record(&truth, 0, 51, (0.2, 0.6)),
        rig_record(&truth, 0, 52, (0.3, 0.5)),
        rig_record(&truth, 1, 53, (-0.5, 0.5)),
    ];
    for (rows, zero) in fitted.iter_mut().zip(yaw_zero) {
        for r in rows.iter_mut() {
            r[4] -= zero;
        }
    }
    let held_out = vec![
        rig_record(&truth, 0, 54, (0.25, 0.55)),
        rig_record(&truth, 1, 55, (-0.4, 0.3)),
    ];
    let text = format!(
        "{}\n[effects]\nreaction_torque = false\n",
        twin_text()
            .replace("Um_gain = 2.5", "Um_gain = \"estimate\"")
            .replace("yaw_offset = \"start\"", "yaw_offset = \"estimate\"")
            .replace("delay = 0.01", "delay = \"estimate\"")
    );
    let (wall, cpu) = (std::time::Instant::now(), cpu_seconds());
    let (d, prepared, conventions, given) = run_jointly(&text, &fitted, &held_out);
    eprintln!(
        "joint diagnosis of 3 records with a hidden effect (2 held out): {:.1} s wall, {:.1} s \
         CPU",
        wall.elapsed().as_secs_f64(),
        cpu_seconds() - cpu
    );
    assert!(!given.effects.is_on(Effect::ReactionTorque));
    assert_eq!(d.added, vec![Effect::ReactionTorque]);
    let e = estimated(&d, &prepared, &conventions);
    for p in &d.parameters {
        eprintln!(
            "{} {:.4e} (truth {:.4e}) +- {:.2e} (conditional {:.2e}){}",
            p.name,
            p.value,
            truth.parameters.get(p.name).unwrap_or(f64::NAN),
            p.std,
            p.std_conditional,
            if p.informed { "" } else { ", held" }
        );
    }
    eprintln!(
        "conditional deviations (held parameters exact): Um_gain {:?}, delay {:?}, offsets {:?}",
        e.conditional.command_gain[0], e.conditional.delay, e.conditional.offset
    );
    (d, e, yaw_zero)
}

#[test]
fn a_hidden_reaction_torque_is_found_jointly_on_several_records_of_a_twin_rig() {
    let (d, e, yaw_zero) = hidden_reaction_torque_jointly(515);
    assert_held_out_and_drive_within(&d, &e);
    for (i, zero) in yaw_zero.iter().enumerate() {
        let (offset, std) = e.offset[i][1].unwrap();
        eprintln!("record {i}: yaw_offset {offset} +- {std}");
        assert!((offset + zero).abs() <= 3.0 * std, "{offset} +- {std}");
    }
}

/// The twin rig of seed 616: the effect is found and the held-out
/// records predicted to the floor, but the main gain comes back 2.434
/// for 2.5. The records do not inform the main rotor's drag `Cdm` (held
/// at the wide prior's median, within a factor 2.5 of any rig) and the
/// gain trades with it: the rotor speed is not measured, and scaling it
/// by b with the gain by 1/b, the drag by b and the thrust coefficient by
/// b^2 changes the angles only through the rotor's momentum. The reported
/// deviation, which includes the held parameters' prior uncertainty (the
/// consider covariance), covers the truth within three; the deviation
/// conditional on the held values being exact does not (a user would
/// read a confident wrong number).
#[test]
fn the_held_parameters_prior_uncertainty_covers_what_the_estimated_gain_absorbs() {
    let (d, e, _) = hidden_reaction_torque_jointly(616);
    let (gain, std) = e.command_gain[0].unwrap();
    let conditional = e.conditional.command_gain[0].unwrap();
    eprintln!("Um_gain {gain} +- {std} (conditional +- {conditional})");
    assert!((gain - 2.5).abs() <= 3.0 * std, "{gain} +- {std}");
    assert!(
        (gain - 2.5).abs() > 3.0 * conditional,
        "{gain} +- {conditional}: the conditional deviation alone covers the truth"
    );
    // Every parameter's deviation with the consider term is at least its
    // conditional one.
    for p in &d.parameters {
        assert!(p.std >= p.std_conditional * (1.0 - 1e-9), "{}", p.name);
    }
}
