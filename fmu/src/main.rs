//! `trms-package` (`cargo fmu`): builds the FMU crate's release library,
//! then writes the FMUs and the SSP around it with the `trms_package`
//! library. The one place that runs cargo: the library itself only takes
//! the binary a build left (see its documentation).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;

use trms::config::Config;
use trms_package::{
    fmi3_path, package_fmi3_for, package_for, package_pid_for, ssp, target_dir, AddedBinary,
    PackageError, DEFAULT_OUT, DEFAULT_PID_OUT,
};

/// Builds the TRMS plant model's release library (`cargo build --release
/// -p trms`) and packages it: TRMS.fmu (FMI 2.0 Co-Simulation and Model
/// Exchange) and TRMS-fmi3.fmu (the same as FMI 3.0) beside it,
/// TRMS_PID.fmu, or the closed loop TRMS_closed_loop.ssp.
#[derive(Parser)]
#[command(name = "trms-package", version, about, long_about = None)]
struct Cli {
    /// Model configuration baked into the FMU: its values become the
    /// parameters' start values and the binary's defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Where to write the FMU [default: target/fmu/TRMS.fmu, with --pid
    /// target/fmu/TRMS_PID.fmu, with --ssp target/fmu/TRMS_closed_loop.ssp];
    /// the FMI 3.0 FMU goes beside TRMS.fmu, `-fmi3` added to its name.
    #[arg(long, value_name = "PATH")]
    out: Option<PathBuf>,
    /// Package the PID controller, TRMS_PID.fmu (the same binary, its own
    /// model description; the bond-graph paper's Table 2 gains as start values).
    #[arg(long, conflicts_with_all = ["config", "ssp"])]
    pid: bool,
    /// Package the closed loop, TRMS_closed_loop.ssp (SSP 1.0): TRMS.fmu and
    /// TRMS_PID.fmu, both also written beside it, and SystemStructure.ssd.
    #[arg(long)]
    ssp: bool,
    /// Build the binary for this Rust target triple (default: this
    /// machine's); its FMI platform directory follows (linux64, win64, darwin64).
    #[arg(long, value_name = "TRIPLE")]
    target: Option<String>,
    /// Also ship a binary built on another machine, e.g. win64=trms.dll
    /// (checked to be a library of that platform). Repeatable.
    #[arg(long, value_name = "PLATFORM=PATH")]
    add_binary: Vec<AddedBinary>,
}

fn main() -> ExitCode {
    let args = Cli::parse();
    match build_library(args.target.as_deref()).and_then(|()| package(&args)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// `cargo build --release -p trms --lib [--target T]` into the target
/// directory that holds this binary, so the library found next is the one
/// of these sources (cargo itself decides whether anything is stale).
fn build_library(target: Option<&str>) -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../Cargo.toml");
    let mut command = std::process::Command::new(cargo);
    command
        .args([
            "build",
            "--release",
            "--lib",
            "-p",
            "trms",
            "--manifest-path",
        ])
        .arg(&manifest)
        .env("CARGO_TARGET_DIR", target_dir());
    if let Some(t) = target {
        command.args(["--target", t]);
    }
    let status = command
        .status()
        .map_err(|e| format!("running cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "cargo build --release -p trms --lib{} failed ({status})",
            target.map(|t| format!(" --target {t}")).unwrap_or_default()
        ))
    }
}

fn package(args: &Cli) -> Result<(), String> {
    let (target, added) = (args.target.as_deref(), &args.add_binary[..]);
    let e = |e: PackageError| e.to_string();
    let default = |p: &str| args.out.clone().unwrap_or_else(|| PathBuf::from(p));
    if args.pid {
        let path = package_pid_for(target, added, &default(DEFAULT_PID_OUT)).map_err(e)?;
        eprintln!("wrote {}", path.display());
        return Ok(());
    }
    let config = match &args.config {
        Some(p) => Config::load(p).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
    if !args.ssp {
        let out = default(DEFAULT_OUT);
        let path = package_for(&config, target, added, &out).map_err(e)?;
        eprintln!("wrote {}", path.display());
        let path = package_fmi3_for(&config, target, added, &fmi3_path(&out)).map_err(e)?;
        eprintln!("wrote {}", path.display());
        return Ok(());
    }
    let out = default(ssp::DEFAULT_SSP_OUT);
    let dir = out.parent().unwrap_or(Path::new("."));
    let trms_fmu = package_for(&config, target, added, &dir.join("TRMS.fmu")).map_err(e)?;
    let pid_fmu = package_pid_for(target, added, &dir.join("TRMS_PID.fmu")).map_err(e)?;
    let path = ssp::write_ssp(&trms_fmu, &pid_fmu, &out).map_err(e)?;
    for p in [&trms_fmu, &pid_fmu, &path] {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
