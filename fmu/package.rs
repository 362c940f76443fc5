//! Packaging the FMU (FMI 2.0 section 2.3): a zip with
//! `modelDescription.xml`, `binaries/<platform>/TRMS.<ext>` (the crate's
//! cdylib, renamed to the model identifier), `resources/config.toml` (the
//! configuration, read back by the binary at instantiation so that binary
//! and XML start values agree) and `documentation/index.html`.
//!
//! The cdylib is found in `<target>/release/`, where `<target>` is
//! `$CARGO_TARGET_DIR` if set, else the cargo target directory that holds
//! the running executable (the ancestor with cargo's `CACHEDIR.TAG`), else
//! `target/` of this crate. If it is missing or older than the sources
//! (`src/`, `fmu/`, `Cargo.toml`, `Cargo.lock`), it is built with
//! `cargo build --release --lib` first.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use quick_xml::escape::escape;
use thiserror::Error;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use crate::config::Config;
use crate::plant::Effect;
use crate::variables::model_description::DescriptionError;
use crate::variables::model_description::{guid, model_description_xml, real, MODEL_IDENTIFIER};
use crate::variables::{table, Defaults, Value};

/// The default output path, relative to the crate.
pub const DEFAULT_OUT: &str = "target/fmu/TRMS.fmu";

/// Errors of packaging.
#[derive(Error, Debug)]
pub enum PackageError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The zip writer failed.
    #[error("writing the FMU archive: {0}")]
    Zip(#[from] zip::result::ZipError),
    /// The model description could not be generated.
    #[error(transparent)]
    ModelDescription(#[from] DescriptionError),
    /// The library could not be built or found.
    #[error("the FMU binary: {0}")]
    Library(String),
    /// No FMI 2.0 platform name for this target.
    #[error("no FMI 2.0 platform for this target (linux64, darwin64, win64 are supported)")]
    Platform,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PackageError + '_ {
    move |source| PackageError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The FMI 2.0 platform directory, the cdylib's file name from cargo, and
/// the binary's extension.
pub fn platform() -> Result<(&'static str, &'static str, &'static str), PackageError> {
    if cfg!(all(target_os = "linux", target_pointer_width = "64")) {
        Ok(("linux64", "libtrms.so", "so"))
    } else if cfg!(all(target_os = "macos", target_pointer_width = "64")) {
        Ok(("darwin64", "libtrms.dylib", "dylib"))
    } else if cfg!(all(target_os = "windows", target_pointer_width = "64")) {
        Ok(("win64", "trms.dll", "dll"))
    } else {
        Err(PackageError::Platform)
    }
}

/// The cargo target directory (see the module documentation).
pub fn target_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(dir);
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(dir) = exe
            .ancestors()
            .skip(1)
            .find(|a| a.join("CACHEDIR.TAG").is_file())
        {
            return dir.to_path_buf();
        }
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target")
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The newest modification time of the crate's sources, if they exist.
fn sources_modified() -> Option<SystemTime> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut newest = None;
    let mut pending: Vec<PathBuf> = vec![
        root.join("src"),
        root.join("fmu"),
        root.join("Cargo.toml"),
        root.join("Cargo.lock"),
    ];
    while let Some(p) = pending.pop() {
        if p.is_dir() {
            if let Ok(entries) = std::fs::read_dir(&p) {
                pending.extend(entries.filter_map(|e| e.ok().map(|e| e.path())));
            }
        } else if let Some(t) = modified(&p) {
            newest = newest.max(Some(t));
        }
    }
    newest
}

/// The release cdylib, built first if missing or stale.
pub fn library() -> Result<PathBuf, PackageError> {
    let (_, file, _) = platform()?;
    let target = target_dir();
    let lib = target.join("release").join(file);
    let stale = match (modified(&lib), sources_modified()) {
        (None, _) => true,
        (Some(built), Some(sources)) => built < sources,
        (Some(_), None) => false,
    };
    if stale {
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let status = std::process::Command::new(cargo)
            .args(["build", "--release", "--lib", "--manifest-path"])
            .arg(&manifest)
            .env("CARGO_TARGET_DIR", &target)
            .status()
            .map_err(|e| PackageError::Library(format!("running cargo: {e}")))?;
        if !status.success() {
            return Err(PackageError::Library(format!(
                "cargo build --release --lib failed ({status})"
            )));
        }
    }
    if !lib.is_file() {
        return Err(PackageError::Library(format!(
            "{} not found",
            lib.display()
        )));
    }
    Ok(lib)
}

/// Packages the FMU for `config` at `out` (the release library located,
/// or built, as the module documentation says).
pub fn package(config: &Config, out: &Path) -> Result<PathBuf, PackageError> {
    let lib = library()?;
    package_with_library(config, &lib, out)
}

/// Packages the FMU with a given binary (the part of [`package`] that
/// needs no build; the tests use it with any file).
pub fn package_with_library(
    config: &Config,
    library: &Path,
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let (platform, _, ext) = platform()?;
    let binary = std::fs::read(library).map_err(io(library))?;
    let xml = model_description_xml(config)?;
    let toml = config.to_toml();
    let html = documentation(config);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let file = std::fs::File::create(out).map_err(io(out))?;
    let mut zip = ZipWriter::new(file);
    let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    let entries: [(String, &[u8]); 4] = [
        ("modelDescription.xml".into(), xml.as_bytes()),
        (
            format!("binaries/{platform}/{MODEL_IDENTIFIER}.{ext}"),
            &binary,
        ),
        ("resources/config.toml".into(), toml.as_bytes()),
        ("documentation/index.html".into(), html.as_bytes()),
    ];
    for (name, data) in entries {
        zip.start_file(name, options)?;
        zip.write_all(data).map_err(io(out))?;
    }
    zip.finish()?;
    Ok(out.to_path_buf())
}

/// The documentation page: the template `fmu/index.html` with the
/// effects and the variable table filled in from the model.
pub fn documentation(config: &Config) -> String {
    let defaults = Defaults::new(*config);
    let mut effects =
        String::from("<table>\n<tr><th>switch</th><th>effect</th><th>in this FMU</th></tr>\n");
    for e in Effect::ALL {
        effects.push_str(&format!(
            "<tr><td><code>{}.enabled</code></td><td>{}</td><td>{}</td></tr>\n",
            e.id(),
            escape(e.name()),
            if config.effects.is_on(e) { "on" } else { "off" }
        ));
    }
    effects.push_str("</table>");
    let mut vars = String::from(
        "<table>\n<tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>\n",
    );
    for v in table() {
        let start = match v.start(&defaults) {
            Some(Value::Real(x)) => real(x),
            Some(Value::Boolean(b)) => b.to_string(),
            None => String::new(),
        };
        vars.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name.as_str()),
            v.value_reference,
            v.causality.name(),
            v.variability.name(),
            escape(v.unit.unwrap_or("")),
            start,
            escape(v.description.as_str())
        ));
    }
    vars.push_str("</table>");
    include_str!("index.html")
        .replace("{{VERSION}}", env!("CARGO_PKG_VERSION"))
        .replace("{{GUID}}", &guid())
        .replace("{{EFFECTS}}", &effects)
        .replace("{{VARIABLES}}", &vars)
}
