#!/usr/bin/env bash
# The whole benchmark in one command: builds the FMU, runs the Rust bench
# (the FMU through the C API) and the Python side (scipy on the same
# equations, fmpy's simulate_fmu), prints every table and writes
# target/bench/{fmu.json,summary.md}. See docs/benchmarks.md.
#
# `./bench.sh budget` runs only the instruction budgets instead
# (benches/budget/run.sh: callgrind counts per communication step, exit 1
# when a count exceeds its budget in benches/budget/budgets.txt).
#
# Environment: TRMS_BENCH_REPS (repetitions per timing, the minimum is
# reported), PYTHON (interpreter for .venv, default python3).
set -euo pipefail
cd "$(dirname "$0")"
if [[ ${1:-} == budget ]]; then
    echo "== building target/fmu/TRMS.fmu"
    cargo fmu
    echo "== instruction budgets (callgrind)"
    exec benches/budget/run.sh
fi
venv=.venv
req=scripts/bench/requirements.txt
if [[ ! -x $venv/bin/python ]] || ! $venv/bin/python -c 'import fmpy, scipy' 2>/dev/null; then
    echo "== creating $venv with the pinned packages of $req"
    "${PYTHON:-python3}" -m venv "$venv"
    "$venv/bin/pip" install -q -r "$req"
fi
echo "== machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p')"
echo "== building target/fmu/TRMS.fmu"
cargo fmu
echo "== FMU through the C API"
cargo bench --quiet --bench fmu
echo "== scipy and fmpy"
"$venv/bin/python" scripts/bench/run.py
