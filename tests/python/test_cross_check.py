"""The cross-check/ folder (fmi-cross-check style): it is what
scripts/cross_check.py writes now, its files keep the cross-check rules,
and fmpy, given only those files and the FMU, reproduces the reference."""

import csv
import filecmp
import sys
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import cross_check  # noqa: E402

CASE = ROOT / "cross-check" / cross_check.CASE


def read_opt(path):
    opts = {}
    for line in path.read_text().splitlines():
        key, value = (s.strip() for s in line.split(","))
        opts[key] = float(value)
    return opts


def test_folder_is_what_the_command_writes(tmp_path, trms_bin):
    case = Path(cross_check.main(["--out", str(tmp_path), "--trms", str(trms_bin),
                                  "--fmu", str(tmp_path / "none.fmu")]))
    for name in ["TRMS_in.csv", "TRMS_ref.csv", "TRMS_ref.opt", "ReadMe.md"]:
        assert filecmp.cmp(case / name, CASE / name, shallow=False), \
            f"cross-check/{cross_check.CASE}/{name} is stale: run scripts/cross_check.py"


def test_files_keep_the_cross_check_rules():
    opts = read_opt(CASE / "TRMS_ref.opt")
    assert set(opts) == {"StartTime", "StopTime", "StepSize", "RelTol"}
    assert opts["StartTime"] < opts["StopTime"] and opts["StepSize"] > 0
    for name, columns in [("TRMS_in.csv", ["time", "Um", "Ut"]),
                          ("TRMS_ref.csv", ["time", "pitch", "yaw"])]:
        text = (CASE / name).read_text()
        assert text.splitlines()[0] == ",".join(f'"{c}"' for c in columns)
        assert len(text.encode()) < 1_000_000
        t = np.array([float(r[0]) for r in list(csv.reader(text.splitlines()))[1:]])
        assert np.all(np.diff(t) >= 0) and t[0] == opts["StartTime"]
        assert t[-1] == opts["StopTime"]
    ref = np.loadtxt(CASE / "TRMS_ref.csv", delimiter=",", skiprows=1)
    assert np.allclose(np.diff(ref[:, 0]), opts["StepSize"])


def test_fmpy_reproduces_the_reference(fmu_path):
    opts = read_opt(CASE / "TRMS_ref.opt")
    rows = np.loadtxt(CASE / "TRMS_in.csv", delimiter=",", skiprows=1)
    signals = np.array([tuple(r) for r in rows],
                       dtype=[("time", np.float64), ("Um", np.float64), ("Ut", np.float64)])
    result = simulate_fmu(str(fmu_path), start_time=opts["StartTime"], stop_time=opts["StopTime"],
                          output_interval=opts["StepSize"], relative_tolerance=opts["RelTol"],
                          input=signals, output=["pitch", "yaw"])
    ref = np.loadtxt(CASE / "TRMS_ref.csv", delimiter=",", skiprows=1)
    assert len(result) == len(ref)
    assert np.allclose(result["time"], ref[:, 0], rtol=0, atol=1e-9)
    err = max(np.max(np.abs(result["pitch"] - ref[:, 1])), np.max(np.abs(result["yaw"] - ref[:, 2])))
    print(f"fmpy vs the cross-check reference: max |error| {err:.2e} rad")
    assert err < 1e-6
    # The case exercises both loops: pitch and yaw move by tenths of a radian.
    assert np.ptp(ref[:, 1]) > 0.1 and np.ptp(ref[:, 2]) > 0.1
