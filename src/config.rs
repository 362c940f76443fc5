//! The model configuration file: TOML with a `[parameters]` table of
//! MODEL.md names = values and an `[effects]` table of effect ids =
//! true/false. Anything absent keeps its default. The same file
//! configures `trms simulate`, `trms package` (baked into the FMU) and
//! `trms diagnose` (read, and written back calibrated).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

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

/// The file's shape: two optional tables, nothing else.
#[derive(Serialize, Deserialize, Default, Debug)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    parameters: BTreeMap<String, f64>,
    #[serde(default)]
    effects: BTreeMap<String, bool>,
}

/// A checked model configuration: parameter values and effect switches.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Config {
    /// Every parameter (defaults where the file is silent).
    pub parameters: Parameters,
    /// Every effect switch (defaults where the file is silent).
    pub effects: Effects,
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
        config.plant().map_err(model)?;
        Ok(config)
    }

    /// The plant this configuration describes.
    pub fn plant(&self) -> Result<Plant, PlantError> {
        Plant::new(self.parameters, self.effects)
    }

    /// The configuration as TOML text, every parameter and effect written
    /// out (so a calibrated file says everything it assumes).
    pub fn to_toml(&self) -> String {
        let file = ConfigFile {
            parameters: PARAMETERS
                .iter()
                .map(|s| (s.name.to_string(), (s.get)(&self.parameters)))
                .collect(),
            effects: Effect::ALL
                .iter()
                .map(|e| (e.id().to_string(), self.effects.is_on(*e)))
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
    }

    #[test]
    fn written_file_reads_back_identically() {
        let mut c = Config::default();
        c.parameters.Cmtp = 1.234567890123e-5;
        c.effects.set(Effect::RotorDrag, false);
        assert_eq!(Config::parse(&c.to_toml(), "round trip").unwrap(), c);
    }
}
