//! The rig's record conventions: the `[record]` table of a configuration
//! file, which says how the columns of a measured record map to the
//! model's inputs and angles (gains and signs, offsets, an input delay,
//! encoder steps), and the one place where they are applied between a
//! record and the model. `trms simulate --config`, `trms diagnose` and
//! the calibrated configuration all go through it, so they agree.
//!
//! The table is a tool's concern, not the FMU's: the configuration parser
//! of the FMU crate does not know it, so [`load_config`] takes it out of
//! the text (keeping every other line where it was, so the parser's
//! errors still name the right line) before handing the rest on.

use std::path::Path;

use rayon::prelude::*;

use trms::config::{Config, Uncertainty};

use super::record::Record;
use super::DiagnoseError;

/// A gain: given, or to be estimated from the records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gain {
    /// Model units per record unit (may be negative: the sign maps a
    /// rotor or encoder turning the other way).
    Given(f64),
    /// Fitted, magnitude and sign, with the physical parameters.
    Estimate,
}

/// An angle's offset: model angle = gain x measured + offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Offset {
    /// A number, rad.
    Given(f64),
    /// Fitted per record (a constant shift of the channel).
    Estimate,
    /// The record starts at rest: its first sample is the model's rest
    /// pitch (for pitch) or yaw 0, the cable's neutral (for yaw).
    Start,
}

/// The offsets of one record, from a `[record.offsets."NAME"]` table:
/// offsets are one value per record, so a calibration of several records
/// writes each one's under its name.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordOffsets {
    /// The record's path as it was given to `trms diagnose`.
    pub name: String,
    /// Its pitch and yaw offsets, rad (None: the `[record]` table's).
    pub offset: [Option<f64>; 2],
}

/// The `[record]` table (every key optional; docs/model.md section 2 for the
/// model's units: V for the commands, rad for the angles).
#[derive(Clone, Debug, PartialEq)]
pub struct RecordConventions {
    /// Model volts per record unit of the Um and Ut columns.
    pub command_gain: [Gain; 2],
    /// Model rad per record unit of the pitch and yaw columns.
    pub angle_gain: [f64; 2],
    /// Offsets of pitch and yaw.
    pub offset: [Offset; 2],
    /// Input delay between the command columns and the motors, s (>= 0;
    /// 0 where it is estimated).
    pub delay: f64,
    /// Whether the delay is estimated (one value for the rig, fitted
    /// with the parameters; see [`super::record::Drive`]).
    pub estimate_delay: bool,
    /// The encoder steps of pitch and yaw in record units, if known (else
    /// detected from the record).
    pub resolution: [Option<f64>; 2],
    /// Offsets of single records by name (`[record.offsets."NAME"]`),
    /// in place of [`Self::offset`] for that record ([`Self::for_record`]).
    pub per_record: Vec<RecordOffsets>,
}

impl Default for RecordConventions {
    /// Records in the model's units: gains 1, offsets 0, no delay.
    fn default() -> Self {
        RecordConventions {
            command_gain: [Gain::Given(1.0); 2],
            angle_gain: [1.0; 2],
            offset: [Offset::Given(0.0); 2],
            delay: 0.0,
            estimate_delay: false,
            resolution: [None; 2],
            per_record: Vec::new(),
        }
    }
}

/// The offset keys of the `[record]` table and of each
/// `[record.offsets."NAME"]` table, pitch and yaw.
const OFFSET_KEYS: [&str; 2] = ["pitch_offset", "yaw_offset"];

/// The keys of the `[record]` table, in the order the report lists them.
pub(crate) const RECORD_KEYS: [&str; 9] = [
    "Um_gain",
    "Ut_gain",
    "pitch_gain",
    "yaw_gain",
    "pitch_offset",
    "yaw_offset",
    "delay",
    "pitch_resolution",
    "yaw_resolution",
];

fn bad(key: &str, value: &toml::Value, requirement: &str) -> String {
    format!("[record] {key} = {value}: {requirement}")
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The `[record.offsets."NAME"]` tables: per record name, `pitch_offset`
/// and `yaw_offset` as numbers, rad (an offset "start" or "estimate" is
/// the `[record]` table's business, not one record's).
fn per_record_offsets(v: &toml::Value) -> Result<Vec<RecordOffsets>, String> {
    let tables = v.as_table().ok_or_else(|| {
        "[record] offsets: write each record's offsets as a table [record.offsets.\"NAME\"]"
            .to_string()
    })?;
    tables
        .iter()
        .map(|(name, t)| {
            let t = t.as_table().ok_or_else(|| {
                format!("[record.offsets] {name:?}: a table of pitch_offset and yaw_offset")
            })?;
            let mut offset = [None; 2];
            for (key, x) in t {
                let k = match key.as_str() {
                    "pitch_offset" => 0,
                    "yaw_offset" => 1,
                    _ => {
                        return Err(format!(
                            "[record.offsets.{name:?}] has no key '{key}' (known: \
                             pitch_offset, yaw_offset)"
                        ))
                    }
                };
                offset[k] = Some(number(x).filter(|x| x.is_finite()).ok_or_else(|| {
                    format!("[record.offsets.{name:?}] {key} = {x}: a finite number (rad)")
                })?);
            }
            Ok(RecordOffsets {
                name: name.clone(),
                offset,
            })
        })
        .collect()
}

impl RecordConventions {
    /// The conventions of a parsed `[record]` table; every error names the
    /// key and what it must be.
    pub fn from_table(table: &toml::Table) -> Result<RecordConventions, String> {
        let mut c = RecordConventions::default();
        for (key, v) in table {
            let estimate = v.as_str() == Some("estimate");
            let finite = number(v).filter(|x| x.is_finite());
            match key.as_str() {
                "Um_gain" | "Ut_gain" => {
                    let k = usize::from(key == "Ut_gain");
                    c.command_gain[k] = match finite {
                        _ if estimate => Gain::Estimate,
                        Some(x) if x != 0.0 => Gain::Given(x),
                        _ => return Err(bad(key, v, "a finite non-zero number or \"estimate\"")),
                    };
                }
                "pitch_gain" | "yaw_gain" => {
                    let k = usize::from(key == "yaw_gain");
                    c.angle_gain[k] = match finite {
                        Some(x) if x != 0.0 => x,
                        _ => {
                            return Err(bad(
                                key,
                                v,
                                "a finite non-zero number (model rad per record unit; the \
                                 encoder's scale is known, so it is not estimated)",
                            ))
                        }
                    };
                }
                "pitch_offset" | "yaw_offset" => {
                    let k = usize::from(key == "yaw_offset");
                    c.offset[k] = match (finite, v.as_str()) {
                        (Some(x), _) => Offset::Given(x),
                        (_, Some("estimate")) => Offset::Estimate,
                        (_, Some("start")) => Offset::Start,
                        _ => {
                            return Err(bad(
                                key,
                                v,
                                "a finite number (rad), \"estimate\" or \"start\"",
                            ))
                        }
                    };
                }
                "delay" => {
                    match finite {
                        Some(x) if x >= 0.0 => c.delay = x,
                        _ if estimate => c.estimate_delay = true,
                        _ => {
                            return Err(bad(
                                key,
                                v,
                                "a finite number of seconds >= 0 or \"estimate\"",
                            ))
                        }
                    };
                }
                "pitch_resolution" | "yaw_resolution" => {
                    let k = usize::from(key == "yaw_resolution");
                    c.resolution[k] = match finite {
                        Some(x) if x > 0.0 => Some(x),
                        _ => return Err(bad(key, v, "a finite number > 0 (record units)")),
                    };
                }
                "offsets" => c.per_record = per_record_offsets(v)?,
                _ => {
                    return Err(format!(
                        "[record] has no key '{key}' (known: {}, and the tables \
                         [record.offsets.\"NAME\"])",
                        RECORD_KEYS.join(", ")
                    ))
                }
            }
        }
        Ok(c)
    }

    /// The table as TOML text (a `[record]` header and a line per key),
    /// with `estimated` (Um, Ut gains, the delay, and the pitch, yaw
    /// offsets per record where they were estimated) filled in as
    /// numbers. The offsets of the `[record]` table itself are the first
    /// record's (a file that replays the record it was calibrated on; for
    /// an angle the first record does not log, the first record's that
    /// does); with estimated offsets and several records, every record of
    /// `sources` (the fitted records' paths, in order) gets its own in a
    /// `[record.offsets."NAME"]` table, which `trms simulate --config`
    /// takes for the record of that name ([`Self::for_record`]).
    pub fn to_toml(&self, estimated: &Estimated, sources: &[String]) -> String {
        let mut s = String::from("[record]\n");
        for (k, key) in ["Um_gain", "Ut_gain"].iter().enumerate() {
            let value = match (self.command_gain[k], estimated.calibrated_gain[k]) {
                (Gain::Given(x), _) | (Gain::Estimate, Some(x)) => x,
                (Gain::Estimate, None) => continue,
            };
            s.push_str(&format!("{key} = {value:?}\n"));
        }
        for (k, key) in ["pitch_gain", "yaw_gain"].iter().enumerate() {
            s.push_str(&format!("{key} = {:?}\n", self.angle_gain[k]));
        }
        for (k, key) in OFFSET_KEYS.iter().enumerate() {
            // An estimated offset: the first record's that has one (a
            // record that does not log the angle has none).
            match (self.offset[k], estimated.offset.iter().find_map(|o| o[k])) {
                (Offset::Estimate, Some((x, _))) | (Offset::Given(x), _) => {
                    s.push_str(&format!("{key} = {x:?}\n"))
                }
                (Offset::Start, _) => s.push_str(&format!("{key} = \"start\"\n")),
                (Offset::Estimate, None) => s.push_str(&format!(
                    "{key} = 0.0  # no record logs this angle: nothing to estimate\n"
                )),
            }
        }
        let delay = match (self.estimate_delay, estimated.delay) {
            (true, Some((d, _))) => d,
            _ => self.delay,
        };
        s.push_str(&format!("delay = {delay:?}\n"));
        for (k, key) in ["pitch_resolution", "yaw_resolution"].iter().enumerate() {
            if let Some(q) = self.resolution[k] {
                s.push_str(&format!("{key} = {q:?}\n"));
            }
        }
        if self.offset.contains(&Offset::Estimate) && sources.len() > 1 {
            s.push_str(
                "\n# Each fitted record's estimated offsets, rad: `trms simulate --config \
                 THIS --inputs NAME`\n# replays the record NAME with its own (the \
                 [record] table's are the first record's\n# that logs the angle).\n",
            );
            for (name, offsets) in sources.iter().zip(&estimated.offset) {
                s.push_str(&format!(
                    "[record.offsets.{}]\n",
                    toml::Value::from(name.as_str())
                ));
                for (k, key) in OFFSET_KEYS.iter().enumerate() {
                    if let (Offset::Estimate, Some((x, _))) = (self.offset[k], offsets[k]) {
                        s.push_str(&format!("{key} = {x:?}\n"));
                    }
                }
            }
        }
        s
    }

    /// The conventions for replaying the record `name`: the offsets of its
    /// `[record.offsets."NAME"]` table in place of the `[record]` table's
    /// (None: no table of that name). A name matches the table's as given,
    /// or by its file name alone where exactly one table has that file
    /// name (a record replayed from another directory).
    pub fn for_record(&self, name: &str) -> Option<RecordConventions> {
        let file = |n: &str| {
            Path::new(n)
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
        };
        let by_file: Vec<&RecordOffsets> = self
            .per_record
            .iter()
            .filter(|r| file(&r.name).is_some() && file(&r.name) == file(name))
            .collect();
        let entry =
            self.per_record
                .iter()
                .find(|r| r.name == name)
                .or(match by_file.as_slice() {
                    [one] => Some(*one),
                    _ => None,
                })?;
        let mut c = self.clone();
        for k in 0..2 {
            if let Some(x) = entry.offset[k] {
                c.offset[k] = Offset::Given(x);
            }
        }
        Some(c)
    }

    /// The record's command rows converted to model volts: each command
    /// times its gain (a gain to be estimated counts as `estimate_as`),
    /// delayed by [`Self::delay`] (rounded to whole rows of the record's
    /// mean interval; the rows before the delay has passed hold the first
    /// command, as a rig that rested before the record started).
    pub fn commands(
        &self,
        time: &[f64],
        um: &[f64],
        ut: &[f64],
        estimate_as: [f64; 2],
    ) -> [Vec<f64>; 2] {
        let n = time.len();
        let dt = if n > 1 {
            (time[n - 1] - time[0]) / (n - 1) as f64
        } else {
            1.0
        };
        let shift = (self.delay / dt).round() as usize;
        let convert = |k: usize, u: &[f64]| {
            let g = match self.command_gain[k] {
                Gain::Given(g) => g,
                Gain::Estimate => estimate_as[k],
            };
            (0..n).map(|r| g * u[r.saturating_sub(shift)]).collect()
        };
        [convert(0, um), convert(1, ut)]
    }

    /// A record in the rig's units converted to the model's: commands by
    /// [`Self::commands`], angles by model = gain x measured + offset
    /// (an offset "start" puts the first sample at `rest_pitch` and yaw 0;
    /// "estimate" starts there too and is fitted, see
    /// [`Record::free_offset`]), the encoder steps given in record units
    /// scaled to rad. Rows `[time, Um, Ut, pitch, yaw]` as read.
    pub fn to_model(
        &self,
        rows: &[[f64; 5]],
        rest_pitch: f64,
        estimate_as: [f64; 2],
    ) -> Result<Record, DiagnoseError> {
        let column = |j: usize| rows.iter().map(|r| r[j]).collect::<Vec<f64>>();
        let time = column(0);
        let [um, ut] = self.commands(&time, &column(1), &column(2), estimate_as);
        let mut angles = [column(3), column(4)];
        for (c, a) in angles.iter_mut().enumerate() {
            let offset = self.applied_offset(rows, rest_pitch, c);
            // (A missing angle, NaN, stays missing.)
            for v in a.iter_mut() {
                *v = self.angle_gain[c] * *v + offset;
            }
        }
        let mut record = Record::from_rows(
            (0..rows.len()).map(|k| [time[k], um[k], ut[k], angles[0][k], angles[1][k]]),
        )?;
        for c in 0..2 {
            if let Some(q) = self.resolution[c] {
                record.resolution[c] = q * self.angle_gain[c].abs();
            }
            record.free_offset[c] = self.offset[c] == Offset::Estimate;
        }
        Ok(record)
    }

    /// The offset the conversion of [`Self::to_model`] applied to channel
    /// `c` of `rows` (rad): for "start" and "estimate", the one that puts
    /// the first measured sample of the channel (the first row's, unless
    /// that angle is missing) at the rest pitch or yaw 0.
    pub fn applied_offset(&self, rows: &[[f64; 5]], rest_pitch: f64, c: usize) -> f64 {
        let first = rows
            .iter()
            .map(|r| r[3 + c])
            .find(|v| !v.is_nan())
            .unwrap_or(0.0);
        match self.offset[c] {
            Offset::Given(o) => o,
            Offset::Start | Offset::Estimate => [rest_pitch, 0.0][c] - self.angle_gain[c] * first,
        }
    }
}

/// What the diagnosis estimated of the conventions: (value, standard
/// uncertainty) per command gain and per angle offset, where estimated.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Estimated {
    /// Um, Ut gains, model V per record unit.
    pub command_gain: [Option<(f64, f64)>; 2],
    /// Per record, pitch and yaw offsets, rad.
    pub offset: Vec<[Option<(f64, f64)>; 2]>,
    /// The Um, Ut gains the calibrated configuration converts with.
    pub calibrated_gain: [Option<f64>; 2],
    /// The input delay and its standard uncertainty, s, where estimated.
    pub delay: Option<(f64, f64)>,
    /// The standard uncertainties of the same estimates were every held
    /// parameter exactly right (without the consider term): beside the
    /// reported ones, to show what the held parameters' prior
    /// uncertainty adds.
    pub conditional: Conditional,
}

/// The standard uncertainties of [`Estimated`]'s estimates conditional on
/// the held parameters, in the same places.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Conditional {
    /// Um, Ut gains, model V per record unit.
    pub command_gain: [Option<f64>; 2],
    /// Per record, pitch and yaw offsets, rad.
    pub offset: Vec<[Option<f64>; 2]>,
    /// The input delay, s.
    pub delay: Option<f64>,
}

/// Splits configuration text into its `[record]` table and the rest. The
/// table's lines are blanked, not removed, so the FMU crate's parser
/// reports errors in the rest at their lines of the file.
fn split(text: &str, origin: &str) -> Result<(String, RecordConventions), DiagnoseError> {
    let parsed: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| DiagnoseError::Record(format!("{origin}: {e}")))?;
    let Some(table) = parsed.get("record") else {
        return Ok((text.to_string(), RecordConventions::default()));
    };
    let table = table.as_table().ok_or_else(|| {
        DiagnoseError::Record(format!("{origin}: 'record' must be a [record] table"))
    })?;
    let conventions = RecordConventions::from_table(table)
        .map_err(|e| DiagnoseError::Record(format!("{origin}: {e}")))?;
    let mut rest = String::with_capacity(text.len());
    let mut inside = false;
    let mut found = false;
    for line in text.lines() {
        let head = line.trim_start();
        if head.starts_with('[') {
            // The [record] table and its [record.offsets."NAME"] tables.
            inside = head.starts_with("[record]") || head.starts_with("[record.");
            found |= inside;
        }
        if !inside {
            rest.push_str(line);
        }
        rest.push('\n');
    }
    if !found {
        return Err(DiagnoseError::Record(format!(
            "{origin}: write the record conventions as a [record] table (one key per line)"
        )));
    }
    Ok((rest, conventions))
}

/// Reads a configuration file with its `[uncertainty]` and `[record]`
/// tables.
pub fn load_config(path: &Path) -> Result<(Config, Uncertainty, RecordConventions), DiagnoseError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| DiagnoseError::Record(format!("{origin}: {e}")))?;
    parse_config(&text, &origin)
}

/// Parses configuration text with its `[uncertainty]` and `[record]`
/// tables.
pub fn parse_config(
    text: &str,
    origin: &str,
) -> Result<(Config, Uncertainty, RecordConventions), DiagnoseError> {
    let (rest, conventions) = split(text, origin)?;
    let (config, uncertainty) = Config::parse_with_uncertainty(&rest, origin)?;
    Ok((config, uncertainty, conventions))
}

/// Reads a record in the rig's units (header naming
/// `time,Um,Ut,pitch,yaw`) as rows; an empty or `nan` angle cell is a
/// missing angle (NaN). Every error names the file and line.
pub fn read_rows(path: &Path) -> Result<Vec<[f64; 5]>, DiagnoseError> {
    use super::record::COLUMNS;
    let rows = crate::experiment::read_columns_with_missing(path, &COLUMNS, &COLUMNS[3..])?;
    Ok(rows
        .iter()
        .map(|r| [r[0], r[1], r[2], r[3], r[4]])
        .collect())
}

/// The interface's input range: commands are clamped to +-2.5 V
/// (docs/model.md section 2, interface gain).
const INPUT_RANGE: f64 = 2.5;

/// The records ready for the diagnosis: converted to the model's units
/// and joined into one record of segments (one per record, each with its
/// own offsets), and the magnitude and sign each estimated gain was
/// converted with.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The records in model units, joined ([`Record::join`]).
    pub record: Record,
    /// The priors (as configured).
    pub uncertainty: Uncertainty,
    /// The gain each command was converted with (the given one, or the
    /// search's for an estimated one).
    pub gain: [f64; 2],
    /// Per record, the offset the conversion applied to pitch and yaw, rad.
    pub offset: Vec<[f64; 2]>,
}

/// Converts `records` ((source, rows) in the rig's units) for one
/// diagnosis of `config` that fits them all.
///
/// A gain to be estimated is found in two stages. Here, before the
/// diagnosis: its sign and magnitude that make the given model's
/// simulation of every record closest to the records (noise-weighted sum
/// of squares over all of them), each sign searched on a grid of
/// ln |gain| ([`GAIN_GRID`] points) over a factor of 10 either way of the
/// gain that maps the records' largest command to the interface's limit
/// of 2.5 V (a duty of [-1, 1] to [-2.5, 2.5] V, the range the interface
/// polynomial is defined on), then by golden section around the best
/// grid point; a wrong sign turns the beam the other way, which no
/// parameter undoes. Then, in the diagnosis, a factor on the converted
/// command ([`super::record::Drive`]) is fitted with the physical
/// parameters, so the gain's final value and its uncertainty come from
/// the joint fit (see [`estimated`]). The factor acts before the
/// interface clamps the command to 2.5 V and before its polynomial: a
/// saturated command saturates where the rig's did.
///
/// A delay to be estimated is fitted the same way (from 0, in
/// fractions of a row).
pub fn prepare(
    conventions: &RecordConventions,
    records: &[(String, Vec<[f64; 5]>)],
    config: &Config,
    uncertainty: &Uncertainty,
    rtol: f64,
) -> Result<Prepared, DiagnoseError> {
    let rest_pitch = config.plant()?.rest_state()[0];
    let mut gain = [1.0; 2];
    let mut estimated = Vec::new();
    for (k, g) in gain.iter_mut().enumerate() {
        match conventions.command_gain[k] {
            Gain::Given(x) => *g = x,
            Gain::Estimate => {
                let largest = records
                    .iter()
                    .flat_map(|(_, rows)| rows)
                    .fold(0.0f64, |m, r| m.max(r[1 + k].abs()));
                if largest == 0.0 {
                    return Err(DiagnoseError::Record(format!(
                        "{0}_gain = \"estimate\", but the {0} column is 0 throughout: the \
                         records cannot tell its gain; give it as a number",
                        ["Um", "Ut"][k]
                    )));
                }
                *g = INPUT_RANGE / largest;
                estimated.push(k);
            }
        }
    }
    let convert = |gain: [f64; 2]| -> Result<Record, DiagnoseError> {
        let parts = records
            .iter()
            .map(|(source, rows)| {
                conventions
                    .to_model(rows, rest_pitch, gain)
                    .map(|r| r.named(source))
                    .map_err(|e| DiagnoseError::Record(format!("{source}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Record::join(parts)
    };
    // The given model's misfit with the commands converted by `gain`.
    let misfit = |gain: [f64; 2]| -> Result<f64, DiagnoseError> {
        let record = convert(gain)?;
        let first = record.first_angles(rest_pitch);
        let tr = match super::record::simulate(config, &record, &first, rtol) {
            Ok(tr) => tr,
            Err(DiagnoseError::TooCostly { .. }) => return Ok(f64::INFINITY),
            Err(e) => return Err(e),
        };
        Ok((0..2)
            .map(|c| {
                let w = 1.0 / record.noise_floor(c).max(1e-6);
                record.sse(c, tr.channel(c), 0..record.len()) * w * w
            })
            .sum())
    };
    for &k in &estimated {
        let start = gain[k];
        let mut best = (f64::INFINITY, start);
        for sign in [1.0, -1.0] {
            let at = |ln: f64| {
                let mut g = gain;
                g[k] = sign * start * ln.exp();
                misfit(g)
            };
            // A grid first (the misfit of a model far from the rig is not
            // unimodal in the gain: a gain that drives the beam over the
            // top has a valley of its own), then golden section between
            // the best grid point's neighbours.
            let reach = GAIN_SEARCH.ln();
            let spacing = 2.0 * reach / (GAIN_GRID - 1) as f64;
            let grid: Vec<(f64, f64)> = (0..GAIN_GRID)
                .into_par_iter()
                .map(|j| {
                    let ln = -reach + j as f64 * spacing;
                    at(ln).map(|v| (ln, v))
                })
                .collect::<Result<_, _>>()?;
            let centre = grid
                .iter()
                .copied()
                .fold((0.0, f64::INFINITY), |b, p| if p.1 < b.1 { p } else { b })
                .0;
            let (ln, value) = golden_section(&at, centre - spacing, centre + spacing)?;
            if value < best.0 {
                best = (value, sign * start * ln.exp());
            }
        }
        gain[k] = best.1;
    }
    let mut record = convert(gain)?;
    for &k in &estimated {
        record.free_drive[k] = true;
    }
    record.free_drive[2] = conventions.estimate_delay;
    let uncertainty = *uncertainty;
    let offset = records
        .iter()
        .map(|(_, rows)| [0, 1].map(|c| conventions.applied_offset(rows, rest_pitch, c)))
        .collect();
    Ok(Prepared {
        record,
        uncertainty,
        gain,
        offset,
    })
}

/// How far the search of an estimated gain reaches either way of its
/// start: a factor of 10.
const GAIN_SEARCH: f64 = 10.0;

/// Points of the grid over ln |gain| that starts the search of an
/// estimated gain, per sign: 25 over a factor of 10 either way (a factor
/// of 1.21 apart).
const GAIN_GRID: usize = 25;

/// Golden-section iterations of the gain search: the bracket of two grid
/// spacings (ln 1.47) shrinks by 0.618 per step, to 1e-5 (relative) in 20.
const GOLDEN_STEPS: usize = 20;

/// The minimum of `f` on [a, b] by golden section (`f` unimodal there;
/// otherwise a local minimum): (argument, value).
fn golden_section(
    f: &dyn Fn(f64) -> Result<f64, DiagnoseError>,
    mut a: f64,
    mut b: f64,
) -> Result<(f64, f64), DiagnoseError> {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    for _ in 0..GOLDEN_STEPS {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - r * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + r * (b - a);
            fd = f(d)?;
        }
    }
    Ok(if fc < fd { (c, fc) } else { (d, fd) })
}

/// What the diagnosis `d` of a [`Prepared`] record estimated of the
/// conventions, each value with its standard uncertainty, which includes
/// the effect of the held parameters' prior uncertainty (the consider
/// covariance of [`super::prior::posterior`]: a parameter held at a
/// given value that is wrong moves the estimates, and the uncertainty
/// says by how much), and the uncertainty conditional on the held
/// parameters being exactly right beside it ([`Estimated::conditional`]).
///
/// An estimated gain is the search's gain times the fitted factor
/// ([`prepare`]), its uncertainty the factor's times the search's gain.
/// An estimated delay is the fitted one, s. Their deviations are the
/// posterior's, whose data information is deflated for the residual's
/// serial correlation ([`super::stats::correlation_inflation`]).
///
/// An estimated offset (one per record) is the conversion's minus the
/// trajectory's shift of the record's segment
/// ([`super::record::Trajectory::shift`], the mean residual of the
/// segment); its variance is that of the mean of the segment's residual,
/// RMSE^2 / n over its measured rows inflated by the residual's
/// integrated autocorrelation time (the same correction), at least the
/// encoder step over sqrt(12) squared, plus what the fitted and held
/// quantities' uncertainty moves the shift by.
pub fn estimated(
    conventions: &RecordConventions,
    prepared: &Prepared,
    d: &super::engine::Diagnosis,
) -> Estimated {
    let mut out = Estimated::default();
    let estimates = &d.last.estimates;
    let residual = [&d.after[0].residual[..], &d.after[1].residual[..]];
    let shift = &d.last.trajectory.shift;
    let find = |name: &str| estimates.iter().find(|e| e.name == name);
    for k in 0..2 {
        if conventions.command_gain[k] != Gain::Estimate {
            continue;
        }
        let (Some(e), Some(dev)) = (find(super::record::DRIVE_TERMS[k]), d.drive_deviation[k])
        else {
            continue;
        };
        let g = prepared.gain[k];
        out.command_gain[k] = Some((g * e.value, (g * dev.std).abs()));
        out.conditional.command_gain[k] = Some((g * dev.conditional).abs());
        out.calibrated_gain[k] = Some(g * e.value);
    }
    if conventions.estimate_delay {
        if let (Some(e), Some(dev)) = (find(super::record::DRIVE_TERMS[2]), d.drive_deviation[2]) {
            out.delay = Some((e.value.abs(), dev.std));
            out.conditional.delay = Some(dev.conditional);
        }
    }
    out.offset = vec![[None; 2]; prepared.offset.len()];
    out.conditional.offset = vec![[None; 2]; prepared.offset.len()];
    for i in 0..prepared.offset.len() {
        let rows = prepared.record.segment_rows(i);
        for c in 0..2 {
            if conventions.offset[c] != Offset::Estimate {
                continue;
            }
            let e = super::stats::measured(&residual[c][rows.clone()]);
            if e.is_empty() {
                // The record does not measure the angle: no offset.
                continue;
            }
            let n = e.len().max(2) as f64;
            let rms = super::stats::rms(&e);
            let tau = super::stats::integrated_autocorrelation_time(&e);
            // Never below the rounding of one encoder step: a beam at rest
            // sits on one count, and where within it the angle lies no
            // record of that encoder tells.
            let noise =
                (rms / n.sqrt() * tau.sqrt()).max(prepared.record.resolution[c] / 12f64.sqrt());
            let spread = d.offset_shift_deviation.get(i).map_or(
                super::prior::Deviation {
                    std: 0.0,
                    conditional: 0.0,
                },
                |s| s[c],
            );
            let moved = shift.get(i).map_or(0.0, |s| s[c]);
            offsets_set(&mut out, i, c, prepared.offset[i][c] - moved, noise, spread);
        }
    }
    out
}

/// Sets offset `c` of record `i` of `out` to `value`, its deviation the
/// mean residual's `noise` and the parameters' `spread` added in
/// quadrature (independent to first order: the fit's residual has each
/// segment's mean taken out).
fn offsets_set(
    out: &mut Estimated,
    i: usize,
    c: usize,
    value: f64,
    noise: f64,
    spread: super::prior::Deviation,
) {
    let total = |s: f64| (noise * noise + s * s).sqrt();
    out.offset[i][c] = Some((value, total(spread.std)));
    out.conditional.offset[i][c] = Some(total(spread.conditional));
}

/// Another record of the same rig converted like `prepared`'s: the same
/// command gains (an estimated one with the sign and magnitude chosen
/// there), its own offsets (a "start" or estimated offset from its own
/// first sample), the same encoder steps.
pub fn prepare_like(
    conventions: &RecordConventions,
    prepared: &Prepared,
    rows: &[[f64; 5]],
    config: &Config,
) -> Result<Record, DiagnoseError> {
    let rest_pitch = config.plant()?.rest_state()[0];
    conventions.to_model(rows, rest_pitch, prepared.gain)
}

impl RecordConventions {
    /// The command gains for a simulation: an estimated gain is refused
    /// (a simulation needs its number: the calibrated configuration of a
    /// diagnosis carries it).
    pub fn given_command_gains(&self) -> Result<[f64; 2], String> {
        if self.estimate_delay {
            return Err(
                "[record] delay = \"estimate\": a simulation needs a number (the \
                        calibrated.toml of `trms diagnose` carries the estimate)"
                    .into(),
            );
        }
        let mut g = [1.0; 2];
        for (k, gain) in self.command_gain.iter().enumerate() {
            g[k] = match gain {
                Gain::Given(x) => *x,
                Gain::Estimate => {
                    return Err(format!(
                        "[record] {}_gain = \"estimate\": a simulation needs a number (the \
                         calibrated.toml of `trms diagnose` carries the estimate)",
                        ["Um", "Ut"][k]
                    ))
                }
            };
        }
        Ok(g)
    }

    /// A simulated response as a record in the rig's units: CSV text with
    /// header `time,Um,Ut,pitch,yaw`, each command divided by its gain
    /// (and taken back by the delay), each angle converted by
    /// measured = (model - offset) / gain, an offset "start" meaning the
    /// rig's zero at rest (the model's rest pitch `rest_pitch`, yaw 0).
    /// An estimated offset is refused like an estimated gain.
    pub fn replay_csv(
        &self,
        samples: &[crate::experiment::Sample],
        rest_pitch: f64,
    ) -> Result<String, String> {
        let gains = self.given_command_gains()?;
        let mut offset = [0.0; 2];
        for c in 0..2 {
            offset[c] = match self.offset[c] {
                Offset::Given(o) => o,
                Offset::Start => [rest_pitch, 0.0][c],
                Offset::Estimate => {
                    return Err(format!(
                        "[record] {}_offset = \"estimate\": a simulation needs a number or \
                         \"start\"",
                        ["pitch", "yaw"][c]
                    ))
                }
            };
        }
        let n = samples.len();
        let dt = if n > 1 {
            (samples[n - 1].time - samples[0].time) / (n - 1) as f64
        } else {
            1.0
        };
        let shift = (self.delay / dt).round() as usize;
        let mut s = String::from("time,Um,Ut,pitch,yaw\n");
        for (k, x) in samples.iter().enumerate() {
            // The command applied at row k + shift left the rig at row k.
            let later = &samples[(k + shift).min(n - 1)];
            // (+ 0.0 writes a negative zero as 0.)
            s.push_str(&format!(
                "{},{},{},{},{}\n",
                x.time,
                later.um / gains[0] + 0.0,
                later.ut / gains[1] + 0.0,
                (x.outputs.pitch - offset[0]) / self.angle_gain[0] + 0.0,
                (x.outputs.yaw - offset[1]) / self.angle_gain[1] + 0.0,
            ));
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PER_RECORD: &str = "\
[parameters]
Ram = 8.0

[record]
yaw_offset = \"estimate\"
delay = 0.01

[record.offsets.\"runs/a.csv\"]
yaw_offset = 0.3
[record.offsets.\"b.csv\"]
pitch_offset = -0.1
yaw_offset = -0.25
[record.offsets.\"other/b.csv\"]
yaw_offset = 1.0
";

    #[test]
    fn per_record_offsets_parse_and_replace_the_tables_own_for_their_record() {
        let (config, _, c) = parse_config(PER_RECORD, "calibrated.toml").unwrap();
        // The FMU crate's parser saw none of the record tables.
        assert_eq!(config.parameters.Ram, 8.0);
        assert_eq!(c.per_record.len(), 3);
        assert_eq!(c.offset[1], Offset::Estimate);
        let a = c.for_record("runs/a.csv").unwrap();
        assert_eq!(a.offset, [Offset::Given(0.0), Offset::Given(0.3)]);
        // By file name alone where one table has it: a.csv from elsewhere.
        let moved = c.for_record("/data/a.csv").unwrap();
        assert_eq!(moved.offset[1], Offset::Given(0.3));
        // Two tables named b.csv: the path decides, the file name does not.
        let b = c.for_record("b.csv").unwrap();
        assert_eq!(b.offset, [Offset::Given(-0.1), Offset::Given(-0.25)]);
        assert_eq!(
            c.for_record("other/b.csv").unwrap().offset[1],
            Offset::Given(1.0)
        );
        assert!(c.for_record("third/b.csv").is_none());
        assert!(c.for_record("c.csv").is_none());
        // The rest of the table is the record's too.
        assert_eq!(b.delay, 0.01);
    }

    #[test]
    fn per_record_offsets_refuse_what_is_not_a_number_in_rad() {
        let err = |tail: &str| {
            parse_config(&format!("[record]\ndelay = 0.0\n{tail}"), "x.toml")
                .unwrap_err()
                .to_string()
        };
        let e = err("[record.offsets.\"a.csv\"]\nyaw_ofset = 0.1\n");
        assert!(e.contains("no key 'yaw_ofset'"), "{e}");
        let e = err("[record.offsets.\"a.csv\"]\nyaw_offset = \"start\"\n");
        assert!(e.contains("a finite number (rad)"), "{e}");
        let e = err("[record.offsets.\"a.csv\"]\npitch_offset = nan\n");
        assert!(e.contains("pitch_offset = nan"), "{e}");
        let e = err("[record.offsets]\n\"a.csv\" = 1.0\n");
        assert!(e.contains("a table of pitch_offset and yaw_offset"), "{e}");
    }

    #[test]
    fn a_calibration_of_several_records_writes_each_ones_offsets_and_reads_back() {
        let (_, _, c) = parse_config(
            "[record]\npitch_offset = \"start\"\nyaw_offset = \"estimate\"\n",
            "x.toml",
        )
        .unwrap();
        let estimated = Estimated {
            // The first record logs no yaw: the table takes the second's.
            offset: vec![
                [None, None],
                [None, Some((0.2, 1e-3))],
                [None, Some((-0.4, 1e-3))],
            ],
            ..Estimated::default()
        };
        let sources = ["p.csv", "q.csv", "r.csv"].map(String::from);
        let text = c.to_toml(&estimated, &sources);
        let (_, _, back) = parse_config(&text, "calibrated.toml").unwrap();
        assert_eq!(back.offset, [Offset::Start, Offset::Given(0.2)]);
        assert_eq!(
            back.for_record("r.csv").unwrap().offset[1],
            Offset::Given(-0.4)
        );
        assert_eq!(
            back.for_record("q.csv").unwrap().offset[1],
            Offset::Given(0.2)
        );
        assert_eq!(
            back.for_record("p.csv").unwrap().offset[1],
            Offset::Given(0.2)
        );
        // One record: the single-record form, no per-record tables.
        let one = c.to_toml(
            &Estimated {
                offset: vec![[None, Some((0.2, 1e-3))]],
                ..Estimated::default()
            },
            &sources[..1],
        );
        assert!(!one.contains("[record.offsets"), "{one}");
        let (_, _, back) = parse_config(&one, "calibrated.toml").unwrap();
        assert_eq!(back.offset[1], Offset::Given(0.2));
    }
}
