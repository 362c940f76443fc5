#!/usr/bin/env bash
# The main job: builds target/fmu/TRMS.fmu, then simulates it through fmpy
# (scripts/main_job.py): CSV results and PNG plots in results/, and a table
# of the responses on stdout. Extra arguments go to scripts/main_job.py.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/venv.sh
ensure_venv
echo "== building the FMU: cargo fmu"
cargo fmu
exec .venv/bin/python scripts/main_job.py "$@"
