//! Memory: a C importer (`tests/memcheck/driver.c`) loads the release FMU
//! binary with dlopen and repeats instantiate / step / get-set FMU state /
//! serialize-deserialize / illegal calls / free, through the fmi2 and the
//! fmi3 functions (and fmi3's derivatives), under valgrind's memcheck:
//! no invalid access, no use of an uninitialised value, no leak (definite,
//! indirect or possible), and every block freed. The one uninitialised use
//! memcheck reports, an optimizer's speculated `sincos` whose result is
//! discarded, is suppressed by `tests/memcheck/speculated_sincos.supp`,
//! which shows why it is harmless. Two control runs, in which the driver
//! itself leaks one block or branches on memory it never wrote, must be
//! caught, so the check is known to be able to fail.
//!
//! valgrind must be installed (`./test.sh` installs it with apt-get when it
//! is missing); without it the test fails and says so, unless
//! `TRMS_SKIP_VALGRIND=1` is set.

use std::path::{Path, PathBuf};
use std::process::Command;

use trms::variables::model_description::guid;
use trms::variables::table;

fn driver(dir: &Path) -> PathBuf {
    let exe = dir.join("driver");
    let source =
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("tests/memcheck/driver.c");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let model = table()
        .into_iter()
        .find(|v| v.name == "model")
        .expect("the table has `model`")
        .value_reference;
    let status = Command::new(cc)
        .arg(format!("-DMODEL_VR={model}"))
        .args(["-Wall", "-Wextra", "-Werror", "-O1", "-g", "-o"])
        .arg(&exe)
        .arg(&source)
        .arg("-ldl")
        .status()
        .expect("a C compiler (cc) to build the driver");
    assert!(status.success(), "building {}", source.display());
    exe
}

/// Runs the driver under memcheck, with the driver's `control` mode
/// (`leak`, `uninit`) if any; returns (exit code, valgrind's report).
fn memcheck(
    driver: &Path,
    library: &Path,
    iterations: u32,
    control: Option<&str>,
) -> (i32, String) {
    let suppressions = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .join("tests/memcheck/speculated_sincos.supp");
    let mut cmd = Command::new("valgrind");
    cmd.args([
        // Invalid reads/writes, uses of uninitialised values and leaks are
        // errors, but for the speculated sincos the suppression file
        // explains.
        "--leak-check=full",
        "--show-leak-kinds=definite,indirect,possible",
        "--errors-for-leak-kinds=definite,indirect,possible",
        "--error-exitcode=97",
    ])
    .arg(format!("--suppressions={}", suppressions.display()))
    .arg(driver)
    .arg(library)
    .arg(guid())
    .arg(iterations.to_string());
    cmd.args(control);
    let out = cmd.output().expect("valgrind runs");
    let report =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    (out.status.code().unwrap_or(-1), report)
}

#[test]
fn instance_life_cycles_under_valgrind_leak_nothing_and_touch_no_invalid_or_uninitialised_memory() {
    let have = Command::new("valgrind").arg("--version").output().is_ok();
    if !have {
        assert!(
            std::env::var_os("TRMS_SKIP_VALGRIND").is_some(),
            "valgrind is not installed: apt-get install valgrind (./test.sh does), or set TRMS_SKIP_VALGRIND=1"
        );
        eprintln!("skipped: valgrind missing and TRMS_SKIP_VALGRIND set");
        return;
    }
    let library = trms_package::library().expect("the release FMU binary");
    let dir = tempfile::tempdir().unwrap();
    let exe = driver(dir.path());

    let (code, report) = memcheck(&exe, &library, 12, None);
    assert_eq!(
        code, 0,
        "memcheck found errors or the driver failed:\n{report}"
    );
    assert!(report.contains("ERROR SUMMARY: 0 errors"), "{report}");
    assert!(report.contains("All heap blocks were freed"), "{report}");
    assert!(
        report.contains("memcheck driver: 12 iterations"),
        "{report}"
    );

    // The control: a leak of the driver's own is reported and fails the run.
    let (code, report) = memcheck(&exe, &library, 1, Some("leak"));
    assert_eq!(code, 97, "the control leak was not caught:\n{report}");
    assert!(report.contains("definitely lost: 64 bytes"), "{report}");

    // The control: a branch on never-written memory is reported, outside the
    // suppression's reach, and fails the run.
    let (code, report) = memcheck(&exe, &library, 1, Some("uninit"));
    assert_eq!(
        code, 97,
        "the control uninitialised use was not caught:\n{report}"
    );
    assert!(
        report.contains("Conditional jump or move depends on uninitialised value"),
        "{report}"
    );
}
