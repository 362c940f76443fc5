"""scripts/ensemble.py on Dask: a LocalCluster of 2 worker processes runs a
small ensemble; each worker loads the FMU once and reuses its instance
(fmi2Reset between runs); the results equal the same runs made serially
in this process, bit for bit; the CSV holds every run and time; the fan
plot is written."""

import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import ensemble  # noqa: E402

N = 6
STOP = 3.0
STEP = 0.01


def test_ensemble_on_two_workers_equals_serial_runs_bit_for_bit(fmu_path, tmp_path):
    out = tmp_path / "ens.csv"
    plot = tmp_path / "ens.png"
    results = ensemble.main(["--fmu", str(fmu_path), "-n", str(N), "--stop", str(STOP),
                             "--step", str(STEP), "--workers", "2", "--seed", "3",
                             "--out", str(out), "--plot", str(plot), "--no-progress"])
    serial = ensemble.main(["--fmu", str(fmu_path), "-n", str(N), "--stop", str(STOP),
                            "--step", str(STEP), "--serial", "--seed", "3",
                            "--out", str(tmp_path / "s.csv"), "--plot", str(tmp_path / "s.png")])
    assert [r[0] for r in results] == list(range(N))
    for d, s in zip(results, serial):
        for a, b in zip(d[1:4], s[1:4]):
            assert a.tobytes() == b.tobytes()
    # Two worker processes, each with one FMU instance that did several runs.
    owners = {r[4] for r in results}
    pids = {o[1] for o in owners}
    assert len(pids) == 2, owners
    assert len(owners) == 2, "one FMU instance per worker"
    # The spread is real: the runs differ (the comparison is not vacuous),
    # and pitch rises under the Um step in every run.
    finals = [r[2][-1] for r in results]
    assert len(set(finals)) == N
    assert all(r[2][-1] > r[2][0] for r in results)
    # One CSV: a row per run and output time, the drawn values within +-5 %.
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == N * round(STOP / STEP)
    start = {v.name: float(v.start) for v in ensemble.TrmsFmu(str(fmu_path)).description.modelVariables
             if v.name in ("Jmy", "Cmtp", "r_theta")}
    for row in rows:
        for p, x in start.items():
            assert abs(float(row[p]) / x - 1) <= 0.05
    assert np.isclose(float(rows[-1]["time"]), STOP)
    assert (tmp_path / "s.csv").read_bytes() == out.read_bytes()
    assert plot.stat().st_size > 10_000
