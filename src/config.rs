//! The model configuration file: TOML with a `[parameters]` table of
//! docs/model.md names = values, an `[effects]` table of effect ids =
//! true/false, a `[pads]` table of the full model's pad values (the
//! bond-graph paper's Cp and Rp, [`PAD_PARAMETERS`]: used by `model =
//! full` only), and an `[uncertainty]` table of docs/model.md names = relative
//! standard uncertainties of the configured values (read by `trms
//! diagnose` as its prior knowledge; see [`Uncertainty`]). Anything absent
//! keeps its default. The same file configures `trms simulate`, `trms
//! package` (baked into the FMU) and `trms diagnose` (read, and written
//! back calibrated).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::bond_graph::trms::{PadValues, PAD_PARAMETERS};
use crate::plant::{Effect, Effects, Parameters, Plant, PlantError, PARAMETERS};

/// Errors reading or checking a configuration.
#[derive(Error, Debug)]
pub enum ConfigError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The text is not valid TOML of the expected shape.
    #[error("{path}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A name or value the model refuses.
    #[error("{path}: {source}")]
    Model {
        /// The file.
        path: String,
        /// The model's refusal, naming the parameter or effect.
        source: PlantError,
    },
}

/// The file's shape: four optional tables, nothing else.
#[derive(Serialize, Deserialize, Default, Debug)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    parameters: BTreeMap<String, f64>,
    #[serde(default)]
    effects: BTreeMap<String, bool>,
    #[serde(default)]
    pads: BTreeMap<String, f64>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    uncertainty: BTreeMap<String, f64>,
}

/// Number of parameters in the table.
const N_PARAMETERS: usize = PARAMETERS.len();

/// The default relative standard uncertainty of the Table 1 parameters
/// that `trms diagnose` may re-estimate (5 %: "a few percent", the spread
/// of the identified values between the bond-graph paper's rigs).
pub const DEFAULT_RELATIVE_UNCERTAINTY: f64 = 0.05;

/// The parameters with [`DEFAULT_RELATIVE_UNCERTAINTY`] by default: the
/// rotor spin inertias, the beam inertias about the pitch and yaw axes,
/// the thrust and drag coefficients, the bearing frictions, the armature
/// resistances and inductances, the motor constants and the beam's
/// damping and dry friction. Masses, lengths, the cable and interface
/// polynomials, the friction smoothing and g have 0 (held, unless the
/// `[uncertainty]` table asks otherwise).
pub const UNCERTAIN_BY_DEFAULT: [&str; 24] = [
    "Jmrz", "Jtry", "Jmy", "Jmz", "Jty", "Jtz", "Cmtp", "Cmtn", "Cttp", "Cttn", "Cdm", "Cdt",
    "Cmv", "Ctv", "Ram", "Rat", "Lam", "Lat", "Kam", "Kat", "r_theta", "r_psi", "Fc_yaw",
    "Fc_pitch",
];

/// How well each configured parameter value is known: its relative
/// standard uncertainty (the standard deviation of a log-normal prior,
/// in ln units: 0.05 is about 5 %). 0 holds the parameter at its value;
/// infinity (`inf` in TOML) makes its prior flat. `trms diagnose`
/// re-estimates the uncertain parameters that a record informs and
/// regularises the others towards their values (maximum a posteriori).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty {
    relative: [f64; N_PARAMETERS],
}

impl Default for Uncertainty {
    fn default() -> Self {
        let mut relative = [0.0; N_PARAMETERS];
        for (k, spec) in PARAMETERS.iter().enumerate() {
            if UNCERTAIN_BY_DEFAULT.contains(&spec.name) {
                relative[k] = DEFAULT_RELATIVE_UNCERTAINTY;
            }
        }
        Uncertainty { relative }
    }
}

impl Uncertainty {
    fn index(name: &str) -> Result<usize, PlantError> {
        PARAMETERS
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| PlantError::UnknownParameter(name.to_string()))
    }

    /// The relative standard uncertainty of `name`.
    pub fn get(&self, name: &str) -> Result<f64, PlantError> {
        Ok(self.relative[Self::index(name)?])
    }

    /// Sets the relative standard uncertainty of `name`: a number >= 0
    /// (0 holds it, infinity frees it); NaN and negative values are refused.
    pub fn set(&mut self, name: &str, relative: f64) -> Result<(), PlantError> {
        let k = Self::index(name)?;
        if relative.is_nan() || relative < 0.0 {
            return Err(PlantError::InvalidParameter {
                name: PARAMETERS[k].name,
                value: relative,
                requirement: "an uncertainty >= 0 (0: held, inf: no prior)",
            });
        }
        self.relative[k] = relative;
        Ok(())
    }

    /// Every parameter with a non-zero uncertainty, in table order.
    pub fn uncertain(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        PARAMETERS
            .iter()
            .zip(self.relative)
            .filter(|(_, u)| *u > 0.0)
            .map(|(s, u)| (s.name, u))
    }
}

/// A checked model configuration: parameter values, effect switches and
/// the full model's pads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Config {
    /// Every parameter (defaults where the file is silent).
    pub parameters: Parameters,
    /// Every effect switch (defaults where the file is silent).
    pub effects: Effects,
    /// The full model's pad values (the bond-graph paper's where the file
    /// is silent); the reduced model, whose joints are rigid, has none.
    pub pads: PadValues,
}

impl Config {
    /// Reads and checks a configuration file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: name.clone(),
            source,
        })?;
        Config::parse(&text, &name)
    }

    /// Parses and checks configuration text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Config, ConfigError> {
        Config::parse_with_uncertainty(text, origin).map(|c| c.0)
    }

    /// Reads a configuration file with its `[uncertainty]` table
    /// (defaults where the table is silent).
    pub fn load_with_uncertainty(path: &Path) -> Result<(Config, Uncertainty), ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: name.clone(),
            source,
        })?;
        Config::parse_with_uncertainty(&text, &name)
    }

    /// Parses and checks configuration text with its `[uncertainty]` table.
    pub fn parse_with_uncertainty(
        text: &str,
        origin: &str,
    ) -> Result<(Config, Uncertainty), ConfigError> {
        let file: ConfigFile = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        let model = |source| ConfigError::Model {
            path: origin.to_string(),
            source,
        };
        let mut config = Config::default();
        for (name, value) in &file.parameters {
            config.parameters.set(name, *value).map_err(model)?;
        }
        for (id, on) in &file.effects {
            config.effects.set(Effect::from_id(id).map_err(model)?, *on);
        }
        for (name, value) in &file.pads {
            config.pads.set(name, *value).map_err(model)?;
        }
        config.plant().map_err(model)?;
        let mut uncertainty = Uncertainty::default();
        for (name, value) in &file.uncertainty {
            uncertainty.set(name, *value).map_err(model)?;
        }
        Ok((config, uncertainty))
    }

    /// The plant this configuration describes.
    pub fn plant(&self) -> Result<Plant, PlantError> {
        Plant::new(self.parameters, self.effects)
    }

    /// The configuration as TOML text, every parameter, effect and pad
    /// value written out (so a calibrated file says everything it assumes).
    pub fn to_toml(&self) -> String {
        self.toml_text(None)
    }

    /// The configuration as TOML text with an `[uncertainty]` table of
    /// every parameter (0: held; the calibrated file of `trms diagnose`
    /// carries the posterior uncertainties, a prior for the next record).
    pub fn to_toml_with(&self, uncertainty: &Uncertainty) -> String {
        self.toml_text(Some(uncertainty))
    }

    fn toml_text(&self, uncertainty: Option<&Uncertainty>) -> String {
        let file = ConfigFile {
            uncertainty: uncertainty
                .map(|u| {
                    PARAMETERS
                        .iter()
                        .zip(u.relative)
                        .map(|(s, v)| (s.name.to_string(), v))
                        .collect()
                })
                .unwrap_or_default(),
            parameters: PARAMETERS
                .iter()
                .map(|s| (s.name.to_string(), (s.get)(&self.parameters)))
                .collect(),
            effects: Effect::ALL
                .iter()
                .map(|e| (e.id().to_string(), self.effects.is_on(*e)))
                .collect(),
            pads: PAD_PARAMETERS
                .iter()
                .map(|s| (s.name.to_string(), (s.get)(&self.pads)))
                .collect(),
        };
        // Serializing two maps of plain values cannot fail.
        toml::to_string(&file).expect("maps of numbers and booleans serialize")
    }

    /// Writes the configuration to a file.
    pub fn save(&self, path: &Path) -> Result<(), ConfigError> {
        std::fs::write(path, self.to_toml()).map_err(|source| ConfigError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absent_names_keep_defaults_and_present_ones_apply() {
        let c = Config::parse(
            "[parameters]\nRam = 7.5\n[effects]\nyaw_coulomb_friction = true\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.parameters.Ram, 7.5);
        assert_eq!(c.parameters.Rat, Parameters::default().Rat);
        assert!(c.effects.is_on(Effect::YawCoulombFriction));
        assert!(c.effects.is_on(Effect::CableStiffness));
        assert_eq!(Config::parse("", "t").unwrap(), Config::default());
    }

    #[test]
    fn errors_name_what_is_wrong() {
        let err = |text: &str| Config::parse(text, "cfg.toml").unwrap_err().to_string();
        assert!(err("[parameters]\nRamm = 1.0\n").contains("unknown parameter 'Ramm'"));
        assert!(err("[parameters]\nmm = -1.0\n").contains("mm = -1"));
        assert!(err("[effects]\nmagic = true\n").contains("unknown effect 'magic'"));
        assert!(err("[parameters]\nRam = \"eight\"\n").starts_with("cfg.toml:"));
        assert!(err("[solver]\nrtol = 1\n").contains("solver"));
        assert!(err("[uncertainty]\nRamm = 0.1\n").contains("unknown parameter 'Ramm'"));
        assert!(err("[uncertainty]\nRam = -0.1\n").contains("Ram = -0.1"));
        assert!(err("[uncertainty]\nRam = nan\n").contains("Ram = NaN"));
        assert!(err("[pads]\nCp = 1e6\n").contains("unknown parameter 'Cp'"));
        for bad in ["0", "-1e5", "nan", "inf"] {
            let e = err(&format!("[pads]\nCp_translational = {bad}\n"));
            assert!(e.contains("Cp_translational") && e.contains("> 0"), "{e}");
        }
    }

    #[test]
    fn pads_are_read_and_written() {
        let c = Config::parse(
            "[pads]\nCp_rotational = 100.0\nRp_translational = 2.5\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.pads.rotational_stiffness, 100.0);
        assert_eq!(c.pads.translational_damping, 2.5);
        // The others keep the bond-graph paper's values.
        assert_eq!(c.pads.translational_stiffness, 1e5);
        assert_eq!(c.pads.rotational_damping, 0.01);
        assert_eq!(Config::parse(&c.to_toml(), "round trip").unwrap(), c);
    }

    #[test]
    fn uncertainty_defaults_and_overrides() {
        let (c, u) = Config::parse_with_uncertainty(
            "[parameters]\nRam = 7.5\n[uncertainty]\nRam = 0.2\nmm = 0.01\nCmtp = 0\nKat = inf\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.parameters.Ram, 7.5);
        assert_eq!(u.get("Ram").unwrap(), 0.2);
        assert_eq!(u.get("mm").unwrap(), 0.01);
        assert_eq!(u.get("Cmtp").unwrap(), 0.0);
        assert!(u.get("Kat").unwrap().is_infinite());
        // Untouched: the defaults (Table 1 dynamics uncertain, geometry held).
        assert_eq!(u.get("Rat").unwrap(), DEFAULT_RELATIVE_UNCERTAINTY);
        assert_eq!(u.get("lm").unwrap(), 0.0);
        assert_eq!(u.get("K0").unwrap(), 0.0);
        // The uncertainty table round-trips through the written file.
        let (c2, u2) = Config::parse_with_uncertainty(&c.to_toml_with(&u), "rt").unwrap();
        assert_eq!((c2, u2), (c, u));
    }

    #[test]
    fn written_file_reads_back_identically() {
        let mut c = Config::default();
        c.parameters.Cmtp = 1.234567890123e-5;
        c.effects.set(Effect::RotorDrag, false);
        assert_eq!(Config::parse(&c.to_toml(), "round trip").unwrap(), c);
    }
}
