"""Shared helpers of the Python tests: running the FMU through fmpy, running
the library's reference CLI, and fitting the response at a frequency."""

import math
import os
import subprocess
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parents[2]
FMU_PATH = Path(os.environ.get("TRMS_FMU", ROOT / "target" / "fmu" / "TRMS.fmu"))
# The same plant as an FMI 3.0 FMU, written beside TRMS.fmu by `cargo fmu`.
FMU3_PATH = Path(os.environ.get("TRMS_FMU3", FMU_PATH.with_name(FMU_PATH.stem + "-fmi3.fmu")))
TRMS_BIN = Path(os.environ.get(
    "TRMS_BIN",
    Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "trms"))

OUTPUTS = ["pitch", "yaw", "pitch_rate", "yaw_rate", "omega_main", "omega_tail",
           "i_main", "i_tail", "thrust_main", "thrust_tail"]



def built(path, command):
    """`path`, which `command` builds (./test.sh runs it before pytest): a
    missing artefact fails the test with that command, never a silent
    skip."""
    import pytest
    if not Path(path).is_file():
        pytest.fail(f"{path} does not exist: build it with `{command}` "
                    "(./test.sh does this first)", pytrace=False)
    return path

def input_table(duration, dt, Um=None, Ut=None):
    """A structured input array for simulate_fmu on the grid k*dt.

    Um and Ut are functions of time (or None for 0 V). On the grid, fmpy's
    linear interpolation returns the exact sample, and fmpy applies the
    value at each step start and holds it over the step: the same held
    sampling as `trms simulate` at --interval dt."""
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    table = np.zeros(n + 1, dtype=[("time", np.float64), ("Um", np.float64), ("Ut", np.float64)])
    table["time"] = t
    if Um is not None:
        table["Um"] = Um(t)
    if Ut is not None:
        table["Ut"] = Ut(t)
    return table


def held_table(duration, dt, Um, Ut):
    """The inputs on the grid k*dt as steps: each grid time appears twice
    (the value before, the value after), which fmpy reads as an input
    event. In Model Exchange it then stops CVode there, applies the new
    value and restarts the solver: the same piecewise-constant input that
    Co-Simulation holds over each step, with the discontinuity announced.
    (Applied without an event, between two CVode calls, the jump in
    di/dt = (V - Ra i - Ka W)/La of 10^3 A/s^2 per 10 mV lands inside
    CVode's history and its error test fails.)"""
    grid = input_table(duration, dt, Um, Ut)
    rows = [grid[0]]
    for k in range(1, grid.size):
        before = grid[k - 1].copy()
        before["time"] = grid[k]["time"]
        rows += [before, grid[k]]
    return np.array(rows, dtype=grid.dtype)


def sine(amplitude, frequency):
    return lambda t: amplitude * np.sin(2 * math.pi * frequency * t)


def simulate(duration, interval, Um=None, Ut=None, start_values=None, **kwargs):
    """simulate_fmu in Co-Simulation with the output interval as the
    communication step, inputs (functions of time) sampled on that grid."""
    table = input_table(duration, interval, Um, Ut)
    return simulate_fmu(
        str(FMU_PATH), fmi_type="CoSimulation", stop_time=duration,
        output_interval=interval, input=table, output=OUTPUTS,
        start_values=start_values or {}, **kwargs)


def reference(tmp_path, duration, interval=0.01, tolerance=1e-10, name="ref",
              signal=None, motor=None, amplitude=None, frequency=None,
              Um=None, Ut=None):
    """A run of the library through `trms simulate` (not through the FMU):
    either a generated --signal or, with Um/Ut functions, an --inputs table
    on the grid k*interval (each row held until the next, as the FMU's
    master holds its inputs)."""
    out = Path(tmp_path) / f"{name}.csv"
    cmd = [str(TRMS_BIN), "simulate", "--duration", repr(duration),
           "--interval", repr(interval), "--tolerance", repr(tolerance), "--out", str(out)]
    if signal is not None:
        cmd += ["--signal", signal, "--motor", motor, "--amplitude", repr(amplitude)]
        if frequency is not None:
            cmd += ["--frequency", repr(frequency)]
    else:
        table = input_table(duration, interval, Um, Ut)
        path = Path(tmp_path) / f"{name}-inputs.csv"
        with open(path, "w") as f:
            f.write("time,Um,Ut\n")
            for row in table:
                f.write(f"{float(row['time'])!r},{float(row['Um'])!r},{float(row['Ut'])!r}\n")
        cmd += ["--inputs", str(path)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return np.genfromtxt(out, delimiter=",", names=True)


def harmonic(t, y, frequency, t_from):
    """Amplitude and phase (rad) of y at `frequency` by least squares of
    y = c + a sin(wt) + b cos(wt) over the whole periods that fit in
    [t_from, t_end] (counted back from the end, so the window is clean)."""
    t = np.asarray(t)
    y = np.asarray(y)
    period = 1.0 / frequency
    n = math.floor((t[-1] - t_from) / period + 1e-9)
    assert n >= 1, "less than one period after the transient"
    start = t[-1] - n * period
    mask = t >= start - 1e-9
    # drop the last sample when the window holds one more sample than whole
    # periods (both ends would be counted: a tiny bias only, but avoidable)
    idx = np.nonzero(mask)[0][:-1]
    w = 2 * math.pi * frequency
    A = np.column_stack([np.ones(idx.size), np.sin(w * t[idx]), np.cos(w * t[idx])])
    coef, *_ = np.linalg.lstsq(A, y[idx], rcond=None)
    return math.hypot(coef[1], coef[2]), math.atan2(coef[2], coef[1]), coef[0]


def phase_difference(a, b):
    """a - b wrapped to (-pi, pi]."""
    d = (a - b + math.pi) % (2 * math.pi) - math.pi
    return d
