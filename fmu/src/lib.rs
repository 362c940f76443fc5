//! Packaging the FMUs (FMI 2.0 section 2.3). `TRMS.fmu`: a zip with
//! `modelDescription.xml`, `binaries/<platform>/TRMS.<ext>` (the crate's
//! cdylib, renamed to the model identifier), `resources/config.toml` (the
//! configuration, read back by the binary at instantiation so that binary
//! and XML start values agree), `documentation/index.html` and the
//! licence texts in `documentation/licenses/` (FMI 2.0 section 2.3).
//! `TRMS-fmi3.fmu` ([`package_fmi3_for`]): the same plant as an FMI 3.0
//! FMU, the same cdylib (its fmi3 functions) at
//! `binaries/<arch>-<sys>/TRMS.<ext>` (FMI 3.0 section 2.5.1, platform
//! tuples such as `x86_64-linux`), the FMI 3.0 description
//! ([`trms::variables::model_description_fmi3`]), the same configuration,
//! documentation and licences.
//! `TRMS_PID.fmu` ([`package_pid_for`]): the same cdylib as
//! `binaries/<platform>/TRMS_PID.<ext>` with the PID model's description
//! ([`trms::fmi2::pid`]; the binary chooses the model by the GUID).
//!
//! The binary's directory is named from the build target (linux64,
//! win64, darwin64; `.so`, `.dll`, `.dylib`), and binaries built on other
//! machines can be merged in (`--add-binary PLATFORM=PATH`), so one FMU
//! serves several platforms.
//!
//! The cdylib is found in `<target>/release/` (`<target>/<triple>/release/`
//! for `--target`), where `<target>` is
//! `$CARGO_TARGET_DIR` if set, else the cargo target directory that holds
//! the running executable (the ancestor with cargo's `CACHEDIR.TAG`), else
//! `target/` of the workspace. This library never builds it: the
//! `trms-package` binary (`cargo fmu`) runs `cargo build --release -p trms`
//! first, and the functions here take the library that build left.

pub mod ssp;

use std::io::Write;
use std::path::{Path, PathBuf};

use quick_xml::escape::escape;
use thiserror::Error;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use trms::config::Config;
use trms::fmi2::pid::variables::MODEL_IDENTIFIER as PID_IDENTIFIER;
use trms::plant::Effect;
use trms::variables::model_description::DescriptionError;
use trms::variables::model_description::{guid, model_description_xml, real, MODEL_IDENTIFIER};
use trms::variables::model_description_fmi3::{
    fmi3_causality, fmi3_description, model_description_fmi3_xml,
};
use trms::variables::{table, Defaults, Value, Variable, TIME_VALUE_REFERENCE};

/// The default output path, relative to the crate.
pub const DEFAULT_OUT: &str = "target/fmu/TRMS.fmu";
/// The default output path of the FMI 3.0 FMU, relative to the crate
/// (beside [`DEFAULT_OUT`], see [`fmi3_path`]).
pub const DEFAULT_FMI3_OUT: &str = "target/fmu/TRMS-fmi3.fmu";
/// The default output path of the PID FMU, relative to the crate.
pub const DEFAULT_PID_OUT: &str = "target/fmu/TRMS_PID.fmu";

/// The licence texts every FMU carries, as FMI 2.0 section 2.3 recommends
/// (`documentation/licenses/`): the project is MIT OR Apache-2.0, and the
/// texts are the repository's `LICENSE-MIT` and `LICENSE-APACHE`.
pub const LICENSES: [(&str, &str); 2] = [
    (
        "documentation/licenses/LICENSE-MIT.txt",
        include_str!("../../LICENSE-MIT"),
    ),
    (
        "documentation/licenses/LICENSE-APACHE.txt",
        include_str!("../../LICENSE-APACHE"),
    ),
];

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
    /// A platform name FMI 2.0 does not define.
    #[error(
        "unknown FMI 2.0 platform {0}: one of linux64, linux32, win64, win32, darwin64, darwin32"
    )]
    UnknownPlatform(String),
    /// A Rust target triple with no FMI 2.0 platform.
    #[error("target {0} has no FMI 2.0 platform (Linux, Windows or macOS, 32 or 64 bit)")]
    Target(String),
    /// A binary added for a platform it was not built for.
    #[error("--add-binary {platform}={path}: the file {why}")]
    WrongBinary {
        /// The platform it was given for.
        platform: &'static str,
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        why: String,
    },
    /// Two binaries for one platform.
    #[error("two binaries for {0}: give each platform once")]
    DuplicatePlatform(&'static str),
    /// A processor FMI 3.0's platform tuples do not name.
    #[error("{0}: no FMI 3.0 architecture (x86, x86_64, aarch32, aarch64) for it")]
    Architecture(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PackageError + '_ {
    move |source| PackageError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// An FMI 2.0 binary platform (section 2.3: `binaries/<name>/`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Platform {
    /// The directory name: linux64, win64, darwin64, ...
    pub name: &'static str,
    /// The binary's extension there (so, dll, dylib).
    pub ext: &'static str,
    /// The cdylib's file name as cargo writes it for such a target.
    pub cargo_file: &'static str,
    /// Pointer width, bits.
    pub bits: u32,
}

/// Every platform FMI 2.0 names (section 2.3).
pub const PLATFORMS: [Platform; 6] = [
    Platform {
        name: "linux64",
        ext: "so",
        cargo_file: "libtrms.so",
        bits: 64,
    },
    Platform {
        name: "linux32",
        ext: "so",
        cargo_file: "libtrms.so",
        bits: 32,
    },
    Platform {
        name: "win64",
        ext: "dll",
        cargo_file: "trms.dll",
        bits: 64,
    },
    Platform {
        name: "win32",
        ext: "dll",
        cargo_file: "trms.dll",
        bits: 32,
    },
    Platform {
        name: "darwin64",
        ext: "dylib",
        cargo_file: "libtrms.dylib",
        bits: 64,
    },
    Platform {
        name: "darwin32",
        ext: "dylib",
        cargo_file: "libtrms.dylib",
        bits: 32,
    },
];

/// The platform of that name.
pub fn platform_named(name: &str) -> Result<Platform, PackageError> {
    PLATFORMS
        .into_iter()
        .find(|p| p.name == name)
        .ok_or_else(|| PackageError::UnknownPlatform(name.to_string()))
}

/// The platform a Rust target triple builds for (`x86_64-pc-windows-msvc`
/// -> win64, `aarch64-apple-darwin` -> darwin64, ...).
pub fn platform_of_target(triple: &str) -> Result<Platform, PackageError> {
    let arch = triple.split('-').next().unwrap_or("");
    let bits = match arch {
        "x86_64" | "aarch64" | "arm64" | "powerpc64" | "powerpc64le" | "riscv64gc" | "s390x"
        | "loongarch64" => 64,
        "i686" | "i586" | "i386" | "arm" | "armv7" | "thumbv7neon" => 32,
        _ => return Err(PackageError::Target(triple.to_string())),
    };
    let os = if triple.contains("-linux") {
        "linux"
    } else if triple.contains("-windows") {
        "win"
    } else if triple.contains("-apple-darwin") {
        "darwin"
    } else {
        return Err(PackageError::Target(triple.to_string()));
    };
    platform_named(&format!("{os}{bits}"))
}

/// The platform of the running build (the default target).
pub fn host_platform() -> Result<Platform, PackageError> {
    let os = if cfg!(target_os = "linux") {
        "linux"
    } else if cfg!(target_os = "windows") {
        "win"
    } else if cfg!(target_os = "macos") {
        "darwin"
    } else {
        return Err(PackageError::Platform);
    };
    platform_named(&format!("{os}{}", usize::BITS))
}

/// The FMI 3.0 architecture (section 2.5.1: the `<arch>` of a platform
/// tuple) of a Rust target triple's processor.
pub fn arch_of_target(triple: &str) -> Result<&'static str, PackageError> {
    let arch = triple.split('-').next().unwrap_or("");
    fmi3_arch(arch).ok_or_else(|| PackageError::Architecture(format!("target {triple}")))
}

/// The FMI 3.0 architecture of a processor as Rust names it (the first
/// part of a target triple, or `target_arch`).
fn fmi3_arch(arch: &str) -> Option<&'static str> {
    Some(match arch {
        "x86_64" => "x86_64",
        "x86" | "i386" | "i586" | "i686" => "x86",
        "aarch64" | "arm64" => "aarch64",
        a if a.starts_with("arm") || a.starts_with("thumbv7") => "aarch32",
        _ => return None,
    })
}

/// The FMI 3.0 architecture of the running build (the default target).
pub fn host_arch() -> Result<&'static str, PackageError> {
    fmi3_arch(std::env::consts::ARCH).ok_or_else(|| {
        PackageError::Architecture(format!("this machine ({})", std::env::consts::ARCH))
    })
}

/// The FMI 3.0 architectures of a library's code, read from its header
/// (ELF `e_machine`, PE machine, Mach-O CPU type, every slice of a
/// universal Mach-O), for a binary built elsewhere: its FMI 2.0 platform
/// name (`darwin64`) does not say the processor.
pub fn archs_of_binary(bytes: &[u8]) -> Vec<&'static str> {
    let u16_le = |k: usize| {
        bytes
            .get(k..k + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
    };
    let u32_at = |k: usize, big: bool| {
        bytes.get(k..k + 4).map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            if big {
                u32::from_be_bytes(b)
            } else {
                u32::from_le_bytes(b)
            }
        })
    };
    // Mach-O CPU types: x86 7, ARM 12, with the 64-bit flag 0x0100_0000.
    let mach = |cpu: u32| match cpu {
        0x0100_0007 => Some("x86_64"),
        7 => Some("x86"),
        0x0100_000c => Some("aarch64"),
        12 => Some("aarch32"),
        _ => None,
    };
    if bytes.starts_with(b"\x7fELF") {
        // e_machine at 18, little-endian objects (EI_DATA = 1) only.
        let machine = if bytes.get(5) == Some(&1) {
            u16_le(18)
        } else {
            None
        };
        return match machine {
            Some(0x3e) => vec!["x86_64"],
            Some(0x03) => vec!["x86"],
            Some(0xb7) => vec!["aarch64"],
            Some(0x28) => vec!["aarch32"],
            _ => vec![],
        };
    }
    if bytes.starts_with(b"MZ") {
        let pe = u32_at(0x3c, false).map(|o| o as usize);
        return match pe.and_then(|o| u16_le(o + 4)) {
            Some(0x8664) => vec!["x86_64"],
            Some(0x014c) => vec!["x86"],
            Some(0xaa64) => vec!["aarch64"],
            Some(0x01c4) => vec!["aarch32"],
            _ => vec![],
        };
    }
    if bytes.starts_with(&[0xca, 0xfe, 0xba, 0xbe]) {
        // A universal binary: nfat_arch entries of 20 bytes, big-endian.
        let n = u32_at(4, true).unwrap_or(0).min(16) as usize;
        return (0..n)
            .filter_map(|k| u32_at(8 + 20 * k, true).and_then(mach))
            .collect();
    }
    if bytes.starts_with(&[0xcf, 0xfa, 0xed, 0xfe]) || bytes.starts_with(&[0xce, 0xfa, 0xed, 0xfe])
    {
        return u32_at(4, false).and_then(mach).into_iter().collect();
    }
    vec![]
}

/// The `<sys>` of an FMI 3.0 platform tuple for an FMI 2.0 platform.
fn fmi3_system(platform: Platform) -> &'static str {
    match &platform.name[..platform.name.len() - 2] {
        "linux" => "linux",
        "win" => "windows",
        _ => "darwin",
    }
}

/// Checks that `bytes` are a shared library of `platform`'s format and
/// pointer width (ELF, PE or Mach-O), so that a binary added from another
/// machine cannot land in the wrong directory unnoticed.
pub fn check_binary(platform: Platform, bytes: &[u8]) -> Result<(), String> {
    let os = &platform.name[..platform.name.len() - 2];
    let wide = platform.bits == 64;
    let ok = match os {
        "linux" => bytes.starts_with(b"\x7fELF") && bytes.get(4) == Some(&if wide { 2 } else { 1 }),
        "win" => {
            // MZ header; at 0x3c the PE header's offset; "PE\0\0", then the
            // machine: x86-64 or ARM64 for win64, i386 for win32.
            let at = |k: usize, n: usize| bytes.get(k..k + n);
            let pe = at(0x3c, 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
            bytes.starts_with(b"MZ")
                && pe.is_some_and(|o| {
                    at(o, 4) == Some(b"PE\0\0")
                        && at(o + 4, 2).is_some_and(|m| {
                            let machine = u16::from_le_bytes([m[0], m[1]]);
                            if wide {
                                machine == 0x8664 || machine == 0xaa64
                            } else {
                                machine == 0x014c
                            }
                        })
                })
        }
        _ => {
            let magic: &[u8] = if wide {
                &[0xcf, 0xfa, 0xed, 0xfe]
            } else {
                &[0xce, 0xfa, 0xed, 0xfe]
            };
            bytes.starts_with(magic) || bytes.starts_with(&[0xca, 0xfe, 0xba, 0xbe])
        }
    };
    let format = match os {
        "linux" => "an ELF",
        "win" => "a PE (Windows DLL)",
        _ => "a Mach-O",
    };
    if ok {
        Ok(())
    } else {
        Err(format!("is not {format} {}-bit library", platform.bits))
    }
}

/// A binary built elsewhere, for `--add-binary PLATFORM=PATH`.
#[derive(Clone, Debug)]
pub struct AddedBinary {
    /// Its platform.
    pub platform: Platform,
    /// Its file.
    pub path: PathBuf,
}

impl std::str::FromStr for AddedBinary {
    type Err = PackageError;
    /// `PLATFORM=PATH`, e.g. `win64=trms.dll`.
    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let (name, path) = spec.split_once('=').ok_or_else(|| {
            PackageError::UnknownPlatform(format!("'{spec}' (expected PLATFORM=PATH)"))
        })?;
        Ok(AddedBinary {
            platform: platform_named(name)?,
            path: PathBuf::from(path),
        })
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
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../target")
}

/// The release cdylib of the running build's target (built by
/// `cargo build --release -p trms`).
pub fn library() -> Result<PathBuf, PackageError> {
    library_for(None).map(|(_, lib)| lib)
}

/// The release cdylib for `target` (a Rust target triple; None: the
/// default target), with its platform; an error that says how to build
/// it if it is missing.
/// A cross build needs that target's standard library and linker
/// (`rustup target add`); the README says how to build on the machine.
pub fn library_for(target: Option<&str>) -> Result<(Platform, PathBuf), PackageError> {
    let platform = match target {
        Some(t) => platform_of_target(t)?,
        None => host_platform()?,
    };
    let root = target_dir();
    let dir = match target {
        Some(t) => root.join(t).join("release"),
        None => root.join("release"),
    };
    let lib = dir.join(platform.cargo_file);
    if !lib.is_file() {
        return Err(PackageError::Library(format!(
            "{} not found (build it: cargo build --release -p trms{})",
            lib.display(),
            target.map(|t| format!(" --target {t}")).unwrap_or_default()
        )));
    }
    Ok((platform, lib))
}

/// Packages the FMU for `config` at `out` (the release library located
/// as the module documentation says).
pub fn package(config: &Config, out: &Path) -> Result<PathBuf, PackageError> {
    package_for(config, None, &[], out)
}

/// Packages the FMU with the binary built for `target` (None: the default
/// target) and the binaries `added` from other machines, one per platform.
pub fn package_for(
    config: &Config,
    target: Option<&str>,
    added: &[AddedBinary],
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let (platform, lib) = library_for(target)?;
    package_with_binaries(config, platform, &lib, added, out)
}

/// Packages the FMU with a given binary for the running build's platform
/// (the part of [`package`] that needs no build; the tests use it with any
/// file).
pub fn package_with_library(
    config: &Config,
    library: &Path,
    out: &Path,
) -> Result<PathBuf, PackageError> {
    package_with_binaries(config, host_platform()?, library, &[], out)
}

/// Packages the FMU: `library` as the binary of `platform` (taken as it
/// is), and each of `added` in its platform's directory once it is checked
/// to be a library of that platform ([`check_binary`]). The model
/// description is the same whatever the binaries: FMI 2.0 lists no
/// platforms in it, every binary is `<modelIdentifier>.<ext>`.
pub fn package_with_binaries(
    config: &Config,
    platform: Platform,
    library: &Path,
    added: &[AddedBinary],
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let binaries = binaries(platform, None, library, added)?;
    let xml = model_description_xml(config)?;
    let entries = fmu_entries(Standard::Fmi2, MODEL_IDENTIFIER, &xml, &binaries)?;
    write_plant_archive(config, entries, &documentation(config), out)
}

/// Where `cargo fmu` writes the FMI 3.0 FMU when the FMI 2.0 one goes to
/// `out`: beside it, `-fmi3` added to its name (`TRMS.fmu` ->
/// `TRMS-fmi3.fmu`).
pub fn fmi3_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| MODEL_IDENTIFIER.to_string());
    out.with_file_name(format!("{stem}-fmi3.fmu"))
}

/// Packages the FMI 3.0 FMU (`TRMS-fmi3.fmu`) with the binary built for
/// `target` (None: the default target) and the binaries `added`, as
/// [`package_for`] does for FMI 2.0: the same library, whose fmi3
/// functions serve this archive.
pub fn package_fmi3_for(
    config: &Config,
    target: Option<&str>,
    added: &[AddedBinary],
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let (platform, lib) = library_for(target)?;
    let arch = match target {
        Some(t) => arch_of_target(t)?,
        None => host_arch()?,
    };
    package_fmi3_with_binaries(config, platform, arch, &lib, added, out)
}

/// Packages the FMI 3.0 FMU: `library` (taken as it is) at
/// `binaries/<arch>-<sys>/TRMS.<ext>` for `platform`'s system and the
/// processor `arch`, and each of `added` checked as [`package_with_binaries`]
/// does, at the platform tuple of every processor its header names
/// ([`archs_of_binary`]; a universal Mach-O lands in each). Besides, what
/// the FMI 2.0 FMU holds: the configuration, the documentation page (its
/// FMI 3.0 version, [`documentation_fmi3`]) and the licences.
pub fn package_fmi3_with_binaries(
    config: &Config,
    platform: Platform,
    arch: &'static str,
    library: &Path,
    added: &[AddedBinary],
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let binaries = binaries(platform, Some(arch), library, added)?;
    let xml = model_description_fmi3_xml(config)?;
    let entries = fmu_entries(Standard::Fmi3, MODEL_IDENTIFIER, &xml, &binaries)?;
    write_plant_archive(config, entries, &documentation_fmi3(config), out)
}

/// Writes the plant's archive: `entries` ([`fmu_entries`]), the
/// configuration the binary reads back and the documentation page.
fn write_plant_archive(
    config: &Config,
    entries: Vec<(String, &[u8])>,
    html: &str,
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let toml = config.to_toml();
    let mut entries = entries;
    entries.push(("resources/config.toml".into(), toml.as_bytes()));
    entries.push(("documentation/index.html".into(), html.as_bytes()));
    write_archive(out, &entries)
}

/// The version of the standard an archive follows: it names the binary
/// directories.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Standard {
    /// FMI 2.0 (section 2.3): `binaries/linux64/`, ...
    Fmi2,
    /// FMI 3.0 (section 2.5.1): `binaries/x86_64-linux/`, ...
    Fmi3,
}

/// A binary of an FMU.
struct Binary {
    /// Its FMI 2.0 platform (the system and pointer width).
    platform: Platform,
    /// The FMI 3.0 architectures it runs on (empty: not known, which only
    /// an FMI 3.0 archive refuses).
    archs: Vec<&'static str>,
    /// Where it was read from.
    path: PathBuf,
    /// Its bytes.
    bytes: Vec<u8>,
}

/// The model description, the binaries of an FMU, each binary as
/// `binaries/<platform>/<identifier>.<ext>` (FMI 2.0) or
/// `binaries/<arch>-<sys>/<identifier>.<ext>` (FMI 3.0), and the
/// [`LICENSES`].
fn fmu_entries<'a>(
    standard: Standard,
    identifier: &str,
    xml: &'a str,
    binaries: &'a [Binary],
) -> Result<Vec<(String, &'a [u8])>, PackageError> {
    let mut entries: Vec<(String, &[u8])> = vec![("modelDescription.xml".into(), xml.as_bytes())];
    for b in binaries {
        let ext = b.platform.ext;
        match standard {
            Standard::Fmi2 => entries.push((
                format!("binaries/{}/{identifier}.{ext}", b.platform.name),
                &b.bytes,
            )),
            Standard::Fmi3 => {
                if b.archs.is_empty() {
                    return Err(PackageError::Architecture(b.path.display().to_string()));
                }
                let sys = fmi3_system(b.platform);
                for arch in &b.archs {
                    entries.push((
                        format!("binaries/{arch}-{sys}/{identifier}.{ext}"),
                        &b.bytes,
                    ));
                }
            }
        }
    }
    for (name, text) in LICENSES {
        entries.push((name.into(), text.as_bytes()));
    }
    Ok(entries)
}

/// The binaries of an FMU: `library` for `platform` (running on `arch`,
/// when known) and each of `added` once checked ([`check_binary`]), one
/// per platform.
fn binaries(
    platform: Platform,
    arch: Option<&'static str>,
    library: &Path,
    added: &[AddedBinary],
) -> Result<Vec<Binary>, PackageError> {
    let mut binaries = vec![Binary {
        platform,
        archs: arch.into_iter().collect(),
        path: library.to_path_buf(),
        bytes: std::fs::read(library).map_err(io(library))?,
    }];
    for a in added {
        if binaries.iter().any(|b| b.platform.name == a.platform.name) {
            return Err(PackageError::DuplicatePlatform(a.platform.name));
        }
        let bytes = std::fs::read(&a.path).map_err(io(&a.path))?;
        check_binary(a.platform, &bytes).map_err(|why| PackageError::WrongBinary {
            platform: a.platform.name,
            path: a.path.clone(),
            why,
        })?;
        binaries.push(Binary {
            platform: a.platform,
            archs: archs_of_binary(&bytes),
            path: a.path.clone(),
            bytes,
        });
    }
    Ok(binaries)
}

/// Writes a zip of `entries` (name, bytes) at `out`, deflated.
pub fn write_archive(out: &Path, entries: &[(String, &[u8])]) -> Result<PathBuf, PackageError> {
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let file = std::fs::File::create(out).map_err(io(out))?;
    let mut zip = ZipWriter::new(file);
    let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    for (name, data) in entries {
        zip.start_file(name.as_str(), options)?;
        zip.write_all(data).map_err(io(out))?;
    }
    zip.finish()?;
    Ok(out.to_path_buf())
}

/// Packages `TRMS_PID.fmu` with the binary built for `target` (None: the
/// default target) and the binaries `added`, as [`package_for`] does for
/// `TRMS.fmu`.
pub fn package_pid_for(
    target: Option<&str>,
    added: &[AddedBinary],
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let (platform, lib) = library_for(target)?;
    package_pid_with_binaries(platform, &lib, added, out)
}

/// Packages `TRMS_PID.fmu`: `library` (the crate's cdylib) as
/// `binaries/<platform>/TRMS_PID.<ext>`, the PID model's description and
/// its documentation page.
pub fn package_pid_with_binaries(
    platform: Platform,
    library: &Path,
    added: &[AddedBinary],
    out: &Path,
) -> Result<PathBuf, PackageError> {
    let binaries = binaries(platform, None, library, added)?;
    let xml = trms::fmi2::pid::variables::model_description_xml()?;
    let html = pid_documentation();
    let mut entries = fmu_entries(Standard::Fmi2, PID_IDENTIFIER, &xml, &binaries)?;
    entries.push(("documentation/index.html".into(), html.as_bytes()));
    write_archive(out, &entries)
}

/// The PID FMU's documentation page: the law and the variable table.
pub fn pid_documentation() -> String {
    use trms::fmi2::pid::variables::{table, Tuning};
    let tuning = Tuning::default();
    let mut vars = String::from(
        "<table>\n<tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>\n",
    );
    for v in table() {
        vars.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name.as_str()),
            v.value_reference,
            v.causality.name(),
            v.variability.name(),
            escape(v.unit.unwrap_or_default()),
            v.start(&tuning).map(real).unwrap_or_default(),
            escape(v.description.as_str())
        ));
    }
    vars.push_str("</table>");
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>TRMS_PID {version}</title></head><body>\n\
<h1>TRMS_PID {version}: PID control of the twin-rotor MIMO system</h1>\n\
<p>GUID <code>{guid}</code>. The controller of Srinivasarao, Samantaray and Ghoshal, \
&quot;Multi-body dynamics and control of a twin rotor system based on an integrated multi-energy domain bond graph model&quot; \
(section 4, Fig. 29, Table 2), per axis: \
<code>u = clamp(u0 + Kp e + I + D, -u_max, u_max)</code> with <code>e = reference - measured</code>, \
the derivative of the error through a first-order filter of time constant <code>Tf</code> (backward Euler), \
the integral by forward Euler over each communication step with back-calculation anti-windup \
(<code>I += h (Ki e + (u - v)/Tt)</code>). It samples at every fmi2DoStep(t, h): the commands \
computed from the inputs as set at t become the outputs Um, Ut and are held until the next step \
(one step of computation delay, so Jacobi and Gauss-Seidel masters see the same controller), and the \
memory moves over the step. In initializationMode the outputs follow the inputs as set (the first sample). \
Connect <code>Um</code>, <code>Ut</code> to TRMS.fmu's inputs and TRMS's <code>pitch</code>, <code>yaw</code> \
to the inputs of the same names; <code>TRMS_closed_loop.ssp</code> does that.</p>\n\
<h2>Variables</h2>\n{vars}\n</body></html>\n",
        version = env!("CARGO_PKG_VERSION"),
        guid = trms::fmi2::pid::variables::guid(),
    )
}

/// The model reference as it ships in the FMU: sections 1 to 6 of
/// `docs/model.md` (frames and signs, parameters, composite inertias,
/// state equations, sanity figures, effects), the same text the
/// repository's documentation shows.
pub const MODEL_REFERENCE: &str = include_str!("../../docs/model.md");

/// Sections 1 to 6 of [`MODEL_REFERENCE`] as HTML, the headings one level
/// down (they sit under the page's own section) and links and images
/// reduced to their text: they point into the repository, which the FMU
/// does not carry.
pub fn model_reference_html() -> String {
    use pulldown_cmark::{html, Event, HeadingLevel, Options, Parser, Tag, TagEnd};
    let start = MODEL_REFERENCE.find("\n## 1.").map_or(0, |i| i + 1);
    let end = MODEL_REFERENCE
        .find("\n## 7.")
        .unwrap_or(MODEL_REFERENCE.len());
    let down = |level: HeadingLevel| match level {
        HeadingLevel::H1 | HeadingLevel::H2 => HeadingLevel::H3,
        HeadingLevel::H3 => HeadingLevel::H4,
        HeadingLevel::H4 => HeadingLevel::H5,
        _ => HeadingLevel::H6,
    };
    let mut in_image = false;
    let events =
        Parser::new_ext(&MODEL_REFERENCE[start..end], Options::ENABLE_TABLES).filter_map(|event| {
            match event {
                Event::Start(Tag::Image { .. }) => {
                    in_image = true;
                    None
                }
                Event::End(TagEnd::Image) => {
                    in_image = false;
                    None
                }
                _ if in_image => None,
                Event::Start(Tag::Link { .. }) | Event::End(TagEnd::Link) => None,
                Event::Start(Tag::Heading {
                    level,
                    id,
                    classes,
                    attrs,
                }) => Some(Event::Start(Tag::Heading {
                    level: down(level),
                    id,
                    classes,
                    attrs,
                })),
                Event::End(TagEnd::Heading(level)) => {
                    Some(Event::End(TagEnd::Heading(down(level))))
                }
                other => Some(other),
            }
        });
    let mut out = String::new();
    html::push_html(&mut out, events);
    out
}

/// The documentation page of `TRMS.fmu` (FMI 2.0): the template
/// `fmu/index.html` with the model reference ([`model_reference_html`]),
/// the effects as packaged and the variable table (the one table of
/// [`trms::variables`]) filled in.
pub fn documentation(config: &Config) -> String {
    page(config, Standard::Fmi2)
}

/// The documentation page of `TRMS-fmi3.fmu`: the FMI 2.0 page's text with
/// a section on what FMI 3.0 changes at the interface (the function
/// names, the structural parameter, the types), and the variable table
/// with the FMI 3.0 causalities and descriptions.
pub fn documentation_fmi3(config: &Config) -> String {
    page(config, Standard::Fmi3)
}

/// What the FMI 3.0 page adds after its first paragraph.
const FMI3_NOTES: &str = "<h2>This archive: FMI 3.0</h2>
<p>The binary is the one of <code>TRMS.fmu</code> (FMI 2.0); its fmi3
functions serve this archive, with the same model, variables and value
references. Where this page names an fmi2 function, its FMI 3.0 counterpart
applies: <code>fmi3DoStep</code>; the tolerance and stop time are arguments
of <code>fmi3EnterInitializationMode</code> (FMI 3.0 has no
<code>fmi2SetupExperiment</code>); <code>fmi3GetDirectionalDerivative</code>,
and <code>fmi3GetAdjointDerivative</code> for the transposed product;
warnings are <code>fmi3Warning</code>. FMI 3.0 Co-Simulation has no input
derivatives: inputs are held over each step. Real variables are
<code>Float64</code>, the effect switches <code>Boolean</code>,
<code>model</code> is a <code>String</code> with
<code>causality=\"structuralParameter\"</code>: set it after
instantiation, directly or in Configuration Mode
(<code>fmi3EnterConfigurationMode</code>, then
<code>fmi3ExitConfigurationMode</code>), before initialization. The
independent variable <code>time</code> has value reference {{TIME_VR}}. The
binaries sit in FMI 3.0 platform-tuple directories
(<code>binaries/x86_64-linux/</code>).</p>
";

/// The documentation page for `standard`.
fn page(config: &Config, standard: Standard) -> String {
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
    let causality = |v: &Variable| match standard {
        Standard::Fmi2 => v.causality.name(),
        Standard::Fmi3 => fmi3_causality(v),
    };
    let description = |v: &Variable| match standard {
        Standard::Fmi2 => v.description.clone(),
        Standard::Fmi3 => fmi3_description(v),
    };
    let mut vars = String::from(
        "<table>\n<tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>\n",
    );
    for v in table() {
        let start = match v.start(&defaults) {
            Some(Value::Real(x)) => real(x),
            Some(Value::Boolean(b)) => b.to_string(),
            Some(Value::String(t)) => escape(t.to_string_lossy().as_ref()).into_owned(),
            None => String::new(),
        };
        vars.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name.as_str()),
            v.value_reference,
            causality(&v),
            v.variability.name(),
            escape(v.unit.unwrap_or("")),
            start,
            escape(description(&v).as_str())
        ));
    }
    vars.push_str("</table>");
    let (name, token, notes) = match standard {
        Standard::Fmi2 => ("FMI 2.0", "GUID", ""),
        Standard::Fmi3 => ("FMI 3.0", "instantiation token", FMI3_NOTES),
    };
    include_str!("../index.html")
        .replace("{{VERSION}}", env!("CARGO_PKG_VERSION"))
        .replace("{{STANDARD_NOTES}}", notes)
        .replace("{{TIME_VR}}", &TIME_VALUE_REFERENCE.to_string())
        .replace("{{STANDARD}}", name)
        .replace("{{TOKEN}}", token)
        .replace("{{GUID}}", &guid())
        .replace("{{MODEL}}", &model_reference_html())
        .replace("{{EFFECTS}}", &effects)
        .replace("{{VARIABLES}}", &vars)
}
