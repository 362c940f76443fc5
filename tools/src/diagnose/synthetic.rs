//! Synthetic measured records for the scenario tests (`tests/diagnose.rs`),
//! the worked example and the benchmark (`benches/diagnose.rs`): a "true
//! rig" simulated with an effect switched on that the handed configuration
//! lacks, its parameters a few percent off, with sensor noise (2e-3 rad)
//! and encoder quantization (4096 counts per turn), under steps and a
//! pseudo-random sequence on both motors (open loop) or under PID control
//! of both angles from the noisy measurements (closed loop), at 100 Hz or
//! 50 Hz, optionally with a dynamic no effect of the library describes
//! ([`Outside`]). Not part of the tool: kept here so the test and the
//! benchmark share one generator.

use trms::config::Config;
use trms::plant::interface::COMMAND_LIMIT;
use trms::plant::Effect;
use trms::simulation::Simulation;

use super::record::{simulate, Initial, Record};

/// Sensor noise standard deviation, rad.
pub const NOISE: f64 = 2e-3;
/// Encoder quantum, rad (4096 counts per turn).
pub const QUANTUM: f64 = 2.0 * std::f64::consts::PI / 4096.0;

/// A reproducible uniform sequence in (0, 1) (xorshift64*).
pub struct Rng(pub u64);

impl Rng {
    /// The next uniform number in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number (Box-Muller).
    pub fn gaussian(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Inputs like the bond-graph paper's experiments: 1 s at rest, then steps of several
/// amplitudes and both signs on each motor (5 s and 4.3 s apart), with a
/// pseudo-random binary sequence of +-0.15 V (0.3 s clock) on top of both.
/// Rows (time, Um, Ut) at 100 Hz.
pub fn inputs(duration: f64, seed: u64) -> Vec<(f64, f64, f64)> {
    inputs_at(duration, seed, 100.0)
}

/// The inputs of [`inputs`] at `rate` rows per second (100 or 50: the
/// sequence's clock, 0.3 s, is a whole number of rows at both).
pub fn inputs_at(duration: f64, seed: u64, rate: f64) -> Vec<(f64, f64, f64)> {
    let dt = 1.0 / rate;
    let clock = ((0.3 * rate).round() as usize).max(1);
    let um_levels = [1.0, 0.5, 1.5, -0.8, 0.8, 0.2, 1.2, -0.5, 1.0, 0.0, 1.3, 0.6];
    let ut_levels = [
        0.6, -0.6, 0.3, 1.0, -0.9, 0.0, 0.5, -0.4, 0.8, -0.2, 0.4, -0.7,
    ];
    let mut rng = Rng(seed);
    let (mut prbs_m, mut prbs_t) = (0.15, -0.15);
    let n = (duration * rate).round() as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 * dt;
            if k % clock == 0 {
                if rng.uniform() < 0.5 {
                    prbs_m = -prbs_m;
                }
                if rng.uniform() < 0.5 {
                    prbs_t = -prbs_t;
                }
            }
            if t < 1.0 {
                return (t, 0.0, 0.0);
            }
            let um = um_levels[((t - 1.0) / 5.0) as usize % um_levels.len()];
            let ut = ut_levels[((t - 1.0) / 4.3) as usize % ut_levels.len()];
            (t, um + prbs_m, ut + prbs_t)
        })
        .collect()
}

/// The "true rig": the given configuration with `hidden` effects on (their
/// parameters 10 % above the library's values) and, when `perturbed`, the
/// re-estimable parameters a few percent off.
pub fn true_rig(given: &Config, hidden: &[Effect], perturbed: bool) -> Config {
    let mut truth = *given;
    for &e in hidden {
        truth.effects.set(e, true);
        // The hidden element's own values differ from the library's too.
        for name in e.parameters() {
            let v = truth.parameters.get(name).unwrap();
            truth.parameters.set(name, v * 1.1).unwrap();
        }
    }
    if perturbed {
        offset(&mut truth, &PERTURBATION);
    }
    truth
}

/// The relative offsets of the "perturbed" true rig: the thrust
/// coefficients, the beam inertias and dampings, and the four
/// parameters the diagnosis re-estimates (the rotor
/// spin inertias, the main armature resistance, the main drag
/// coefficient), each 3-5 % off.
pub const PERTURBATION: [(&str, f64); 10] = [
    ("Cmtp", 0.04),
    ("Cttp", -0.03),
    ("Jmy", 0.05),
    ("Jmz", -0.04),
    ("r_theta", 0.05),
    ("r_psi", -0.05),
    ("Jmrz", 0.04),
    ("Jtry", -0.035),
    ("Ram", 0.035),
    ("Cdm", -0.04),
];

/// Multiplies each named parameter of `config` by 1 + its offset (any
/// parameter of Table 1).
pub fn offset(config: &mut Config, offsets: &[(&str, f64)]) {
    for &(name, rel) in offsets {
        let v = config
            .parameters
            .get(name)
            .expect("a docs/model.md parameter");
        config
            .parameters
            .set(name, v * (1.0 + rel))
            .expect("an offset within the bound");
    }
}

/// A dynamic of the true rig that no effect of the library describes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outside {
    /// A lightly damped mode on the measured pitch (a flexible mount of
    /// the encoder or of the beam), excited by the main command's jumps:
    /// x'' + 2 zeta w x' + w^2 x = gain w dUm/dt, added to the pitch.
    Resonance {
        /// Natural frequency, Hz.
        hz: f64,
        /// Damping ratio.
        zeta: f64,
        /// Gain, rad/V.
        gain: f64,
    },
    /// A transport delay of both commands (the amplifiers act this late).
    InputDelay {
        /// Seconds (rounded to whole rows).
        seconds: f64,
    },
}

/// How a record is taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Length, s.
    pub duration: f64,
    /// Rows per second (100 or 50).
    pub rate: f64,
    /// The seed of the inputs and the noise.
    pub seed: u64,
    /// Whether PID controllers compute the commands from the noisy angles
    /// (else the open-loop steps and sequence of [`inputs`]).
    pub closed_loop: bool,
    /// A dynamic outside the library, if any.
    pub outside: Option<Outside>,
}

impl Measurement {
    /// An open-loop record at 100 Hz without outside dynamics.
    pub fn open_loop(duration: f64, seed: u64) -> Measurement {
        Measurement {
            duration,
            rate: 100.0,
            seed,
            closed_loop: false,
            outside: None,
        }
    }
}

/// A PID controller with a filtered derivative of the measurement and a
/// clamped integrator (no wind-up at the amplifier's limit).
struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    integral: f64,
    filtered: Option<f64>,
}

impl Pid {
    fn new(kp: f64, ki: f64, kd: f64) -> Pid {
        Pid {
            kp,
            ki,
            kd,
            integral: 0.0,
            filtered: None,
        }
    }

    /// The command for setpoint `r` and measurement `y`, one row `dt` later.
    fn command(&mut self, r: f64, y: f64, dt: f64) -> f64 {
        // Derivative of the measurement through a first-order filter of
        // 0.05 s (the noisy angle's difference would put the noise into the
        // command tenfold).
        let f = self.filtered.get_or_insert(y);
        let before = *f;
        *f += dt / (0.05 + dt) * (y - *f);
        let rate = (*f - before) / dt;
        let e = r - y;
        let u = self.kp * e + self.ki * (self.integral + e * dt) - self.kd * rate;
        if u.abs() < COMMAND_LIMIT {
            self.integral += e * dt;
        }
        u.clamp(-COMMAND_LIMIT, COMMAND_LIMIT)
    }
}

/// The setpoints of the closed-loop records: pitch steps above its rest
/// and yaw steps up and down, each 8 s long, the yaw's 4 s after the
/// pitch's, rad.
pub fn setpoints(t: f64, rest_pitch: f64) -> (f64, f64) {
    let pitch = [0.15, 0.3, 0.1, 0.35, 0.2, 0.05];
    let yaw = [0.3, 0.05, 0.45, 0.15, 0.35, 0.0];
    (
        rest_pitch
            + if t < 1.0 {
                0.0
            } else {
                pitch[((t - 1.0) / 8.0) as usize % pitch.len()]
            },
        if t < 5.0 {
            0.0
        } else {
            yaw[((t - 5.0) / 8.0) as usize % yaw.len()]
        },
    )
}

/// A record of `truth` taken as `m` says: noise and quantization on both
/// angles, the outside dynamic if any. In closed loop, the PID of each
/// angle (pitch: 2 V/rad, 1.5 V/(rad s), 1.5 V s/rad; yaw: 3, 1.5, 2)
/// computes its command from the noisy angle of the same row, with a
/// +-0.1 V pseudo-random dither on top; the record holds the commands as
/// applied (held to the next row).
pub fn measure_with(truth: &Config, m: &Measurement) -> Record {
    let dt = 1.0 / m.rate;
    let mut rng = Rng(m.seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut noisy = |y: f64| ((y + NOISE * rng.gaussian()) / QUANTUM).round() * QUANTUM;
    let plant = truth.plant().unwrap();
    let rest = plant.rest_state();
    let delay = match m.outside {
        Some(Outside::InputDelay { seconds }) => (seconds * m.rate).round() as usize,
        _ => 0,
    };
    let mut rows: Vec<[f64; 3]> = Vec::new();
    let mut measured: Vec<(f64, f64)> = Vec::new();
    let mut sim = Simulation::new(plant, rest, 0.0, 1e-8).unwrap();
    let program = inputs_at(m.duration, m.seed, m.rate);
    let mut pids = (Pid::new(2.0, 1.5, 1.5), Pid::new(3.0, 1.5, 2.0));
    let mut dither = Rng(m.seed.wrapping_mul(31) | 1);
    let (mut dm, mut dtl) = (0.1, -0.1);
    let clock = ((0.3 * m.rate).round() as usize).max(1);
    for (k, &(t, um0, ut0)) in program.iter().enumerate() {
        if k > 0 {
            sim.advance_to(t).unwrap();
        }
        let o = sim.outputs();
        let y = (noisy(o.pitch), noisy(o.yaw));
        measured.push(y);
        let (um, ut) = if m.closed_loop {
            if k % clock == 0 {
                if dither.uniform() < 0.5 {
                    dm = -dm;
                }
                if dither.uniform() < 0.5 {
                    dtl = -dtl;
                }
            }
            let (rp, ry) = setpoints(t, rest[0]);
            (
                (pids.0.command(rp, y.0, dt) + dm).clamp(-COMMAND_LIMIT, COMMAND_LIMIT),
                (pids.1.command(ry, y.1, dt) + dtl).clamp(-COMMAND_LIMIT, COMMAND_LIMIT),
            )
        } else {
            (um0, ut0)
        };
        rows.push([t, um, ut]);
        // The rig applies the command `delay` rows late.
        let (ua, ta) = if k >= delay {
            (rows[k - delay][1], rows[k - delay][2])
        } else {
            (0.0, 0.0)
        };
        sim.set_inputs(ua, ta).unwrap();
    }
    if let Some(Outside::Resonance { hz, zeta, gain }) = m.outside {
        // The mode driven by the held command's jumps (an impulse of
        // gain w dUm in x'), integrated by semi-implicit Euler at dt/20
        // (stable; its frequency error (w h)^2/24 is 1e-5 at 3 Hz).
        let w = 2.0 * std::f64::consts::PI * hz;
        let (mut x, mut v) = (0.0f64, 0.0f64);
        let sub = 20;
        let h = dt / sub as f64;
        for k in 0..rows.len() {
            if k > 0 {
                v += gain * w * (rows[k][1] - rows[k - 1][1]);
            }
            measured[k].0 = ((measured[k].0 + x) / QUANTUM).round() * QUANTUM;
            for _ in 0..sub {
                v += h * (-2.0 * zeta * w * v - w * w * x);
                x += h * v;
            }
        }
    }
    Record::from_rows(
        rows.iter()
            .zip(&measured)
            .map(|(r, y)| [r[0], r[1], r[2], y.0, y.1]),
    )
    .unwrap()
}

/// A measured record of `truth`: simulated from its rest, plus noise,
/// quantized (open loop, 100 Hz; as the scenario records).
pub fn measure(truth: &Config, duration: f64, seed: u64) -> Record {
    let rows = inputs(duration, seed);
    let clean = Record::from_rows(rows.iter().map(|r| [r.0, r.1, r.2, 0.0, 0.0])).unwrap();
    let rest = truth.plant().unwrap().rest_state();
    let sim = simulate(truth, &clean, &Initial::at(vec![(rest[0], rest[1])]), 1e-8).unwrap();
    let mut rng = Rng(seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut noisy = |y: f64| ((y + NOISE * rng.gaussian()) / QUANTUM).round() * QUANTUM;
    Record::from_rows(
        rows.iter()
            .enumerate()
            .map(|(k, r)| [r.0, r.1, r.2, noisy(sim.pitch[k]), noisy(sim.yaw[k])]),
    )
    .unwrap()
}

/// The given configuration: the defaults with `missing` effects off.
pub fn given_without(missing: &[Effect]) -> Config {
    let mut c = Config::default();
    for &e in missing {
        c.effects.set(e, false);
    }
    c
}

/// The noise's RMS: Gaussian noise plus the quantization's q^2/12.
pub fn noise_rms() -> f64 {
    (NOISE * NOISE + QUANTUM * QUANTUM / 12.0).sqrt()
}

/// The worked example's rig: the reaction torque and the pitch damping
/// hidden from the given configuration (returned first), seed 31.
pub fn worked_example() -> (Config, Config, [Effect; 2]) {
    let hidden = [Effect::ReactionTorque, Effect::PitchDamping];
    let given = given_without(&hidden);
    let truth = true_rig(&given, &hidden, true);
    (given, truth, hidden)
}

/// The seed of the worked example's records.
pub const WORKED_EXAMPLE_SEED: u64 = 31;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_loop_stays_bounded_and_50_hz_has_half_the_rows() {
        let truth = Config::default();
        let m = Measurement {
            closed_loop: true,
            ..Measurement::open_loop(40.0, 3)
        };
        let r = measure_with(&truth, &m);
        let rest = truth.plant().unwrap().rest_state()[0];
        // The loops are stable (the beam stays within 1.5 rad of its rest
        // and 2 rad of yaw 0), the commands stay inside the amplifier's range,
        // and the controllers act (the main command moves over 0.5 V).
        // How closely they track is not asserted: the axes are coupled.
        for k in 0..r.len() {
            assert!(
                (r.pitch[k] - rest).abs() < 1.5 && r.yaw[k].abs() < 2.0,
                "row {k}: pitch {}, yaw {}",
                r.pitch[k],
                r.yaw[k]
            );
            assert!(r.um[k].abs() <= COMMAND_LIMIT && r.ut[k].abs() <= COMMAND_LIMIT);
        }
        let (lo, hi) =
            r.um.iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi - lo > 0.5, "{lo} {hi}");
        let slow = measure_with(
            &truth,
            &Measurement {
                rate: 50.0,
                ..Measurement::open_loop(10.0, 3)
            },
        );
        assert_eq!(slow.len(), 501);
        assert!((slow.time[1] - 0.02).abs() < 1e-12);
    }
}
