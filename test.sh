#!/usr/bin/env bash
# Runs every test: builds the FMU, runs the Rust tests, then the Python
# tests that load target/fmu/TRMS.fmu through fmpy as users do.
# Exits non-zero if anything fails (pytest's "no tests collected" included).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/venv.sh

# The Rust test command, in this one place: every crate of the workspace,
# with the two test features that need system packages (installed below).
CARGO_TEST=(cargo test --profile test-release --workspace --features trms-tests/importer,trms-tests/memcheck)

ensure_venv

# System packages the tests need: valgrind (the memory check,
# tests/memcheck.rs) and libclang (bindgen, in the build of the `fmi`
# crate, the Rust importer of tests/fmi_crate_importer.rs).
missing=()
command -v valgrind >/dev/null 2>&1 || missing+=(valgrind)
compgen -G "/usr/lib/llvm-*/lib/libclang.so*" >/dev/null \
    || compgen -G "/usr/lib/*/libclang-[0-9]*.so*" >/dev/null \
    || [[ -n "${LIBCLANG_PATH:-}" ]] || missing+=(libclang-dev)
if [[ ${#missing[@]} -gt 0 ]]; then
    if [[ "$(id -u)" == 0 ]] && command -v apt-get >/dev/null 2>&1; then
        echo "== installing ${missing[*]} (apt-get)"
        apt-get update -q
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"
    else
        echo "error: missing ${missing[*]} (sudo apt-get install ${missing[*]})" >&2
        exit 1
    fi
fi

echo "== building the FMUs: cargo fmu (--ssp: TRMS_PID.fmu, TRMS_closed_loop.ssp)"
cargo fmu
cargo fmu --ssp
echo "== building the trms command line (target/release/trms, run by the Python tests)"
cargo build --release --quiet -p trms-tools --bin trms

failed=()
echo "== Rust tests: ${CARGO_TEST[*]}"
"${CARGO_TEST[@]}" || failed+=("${CARGO_TEST[*]}")

echo "== Python tests: pytest tests/python -q"
set +e
.venv/bin/python -m pytest tests/python -q
rc=$?
set -e
if [[ $rc -eq 5 ]]; then
    failed+=("pytest (no tests collected)")
elif [[ $rc -ne 0 ]]; then
    failed+=("pytest (exit $rc)")
fi

if [[ ${#failed[@]} -gt 0 ]]; then
    printf 'FAILED: %s\n' "${failed[@]}" >&2
    exit 1
fi
