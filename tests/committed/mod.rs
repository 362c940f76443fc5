//! The check of a generated file that is committed to the repository (the
//! model descriptions, the SSP's structure, the compiled tape): the file
//! equals what its generator emits now, so a reviewer reads what ships.

use std::path::Path;

/// Asserts that the committed file `path` (relative to the repository's
/// root) is `text`, its generator's output; with `TRMS_BLESS` set, writes
/// it first. The failure names the first line that differs and `command`,
/// the command that regenerates the file.
pub fn assert_committed(path: &str, text: &str, command: &str) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path);
    if std::env::var_os("TRMS_BLESS").is_some() {
        if let Some(dir) = file.parent() {
            std::fs::create_dir_all(dir).unwrap();
        }
        std::fs::write(&file, text).unwrap();
    }
    let committed = std::fs::read_to_string(&file).unwrap_or_default();
    if committed == text {
        return;
    }
    let line = committed
        .lines()
        .zip(text.lines())
        .position(|(a, b)| a != b)
        .unwrap_or_else(|| committed.lines().count().min(text.lines().count()));
    panic!(
        "{path} differs from its generator's output from line {}: regenerate it with \
         `{command}` and review the diff",
        line + 1
    );
}
