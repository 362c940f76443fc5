#!/usr/bin/env python3
"""The closed loop TRMS.fmu + TRMS_PID.fmu (TRMS_closed_loop.ssp), run by
libcosim (libcosimpy, from the SSP file) and by a master written here on
fmpy's FMU2Slave that takes the same steps in the same order, plus the
figures of merit (settling time, overshoot, tracking error) and the
linear prediction of them from `trms linearize`.

As a command it writes the README's figure:

    cargo fmu --ssp
    .venv/bin/python scripts/closed_loop.py --out docs/figures/closed_loop.png

libcosim's fixed-step algorithm (libcosim 0.10, libcosimpy 0.0.6), as the
master here reproduces it:
- initialization: the initial values are set, then every component's
  outputs are read in initialization mode and passed along the
  connections (pitch, yaw -> PID; Um, Ut -> TRMS), as many times as there
  are components (2), then initialization mode is left;
- each step k from t = k h: the inputs received are set, every component
  steps from t to t + h (Jacobi: all from the values of t), its outputs
  are read, and they are passed along the connections for step k + 1.
The reference is set on the PID (libcosim: the override manipulator, which
acts before each step) to r(k h).
"""

import argparse
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FMU_DIR = Path(os.environ.get("TRMS_FMU_DIR", ROOT / "target" / "fmu"))
SSP_PATH = FMU_DIR / "TRMS_closed_loop.ssp"
TRMS_FMU = FMU_DIR / "TRMS.fmu"
PID_FMU = FMU_DIR / "TRMS_PID.fmu"

#: Value references: TRMS (Um, Ut, pitch, yaw) and TRMS_PID (pitch_ref,
#: yaw_ref, pitch, yaw, Um, Ut); checked against the model descriptions by
#: `value_references`.
TRMS_VR = {"Um": 0, "Ut": 1, "pitch": 2, "yaw": 3}
PID_VR = {"pitch_ref": 0, "yaw_ref": 1, "pitch": 2, "yaw": 3, "Um": 4, "Ut": 5}

#: The operating point of the tests and the figure, rad.
PITCH0 = -0.2
#: The communication step (the controller's sample period), s.
STEP = 0.01


def value_references(fmu):
    """name -> value reference of an FMU's model description."""
    from fmpy import read_model_description
    return {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}


def pitch_step(t0, before, after):
    """A pitch reference from `before` to `after` at t0; yaw held at 0."""
    return lambda t: (before if t < t0 - 1e-9 else after, 0.0)


def pitch_sine(t0, offset, amplitude=0.3, omega=0.2):
    """The bond-graph paper's pitch reference offset + 0.3 sin(0.2 (t - t0)) from t0
    (offset before), yaw held at 0."""
    return lambda t: (offset + (amplitude * math.sin(omega * (t - t0)) if t >= t0 else 0.0), 0.0)


def run_libcosim(reference, duration, h=STEP, ssp=SSP_PATH):
    """libcosim runs the SSP file; the PID's references are set before
    each step by an override manipulator. Returns t (after each step) and
    an array of (pitch, yaw, Um, Ut) rows: the TRMS's angles at t and the
    commands the PID output at t."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(h * 1e9)))
    trms = ex.slave_index_from_instance_name("trms")
    pid = ex.slave_index_from_instance_name("pid")
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator)
    refs = [PID_VR["pitch_ref"], PID_VR["yaw_ref"]]
    r = reference(0.0)
    for vr, x in zip(refs, r):
        assert ex.real_initial_value(pid, vr, x)
    n = int(round(duration / h))
    out = np.zeros((n, 4))
    for k in range(n):
        manipulator.slave_real_values(pid, refs, list(reference(k * h)))
        assert ex.step(), f"libcosim step {k} failed"
        out[k, :2] = observer.last_real_values(trms, [TRMS_VR["pitch"], TRMS_VR["yaw"]])
        out[k, 2:] = observer.last_real_values(pid, [PID_VR["Um"], PID_VR["Ut"]])
    return np.arange(1, n + 1) * h, out


def run_fmpy(reference, duration, h=STEP, trms_fmu=TRMS_FMU, pid_fmu=PID_FMU):
    """The same loop by a master written here (see the module docstring),
    with the two FMUs through fmpy's FMU2Slave. Same return as
    `run_libcosim`."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    dirs, slaves = [], []
    try:
        for name, fmu in (("trms", trms_fmu), ("pid", pid_fmu)):
            md = read_model_description(str(fmu))
            d = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix=f"closed-loop-{name}-"))
            dirs.append(d)
            s = FMU2Slave(guid=md.guid, unzipDirectory=d,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            slaves.append(s)
        trms, pid = slaves
        angles = [TRMS_VR["pitch"], TRMS_VR["yaw"]]
        commands = [PID_VR["Um"], PID_VR["Ut"]]
        refs = [PID_VR["pitch_ref"], PID_VR["yaw_ref"]]
        measured = [PID_VR["pitch"], PID_VR["yaw"]]
        inputs = [TRMS_VR["Um"], TRMS_VR["Ut"]]
        pid.setReal(refs, list(reference(0.0)))
        for s in slaves:
            s.enterInitializationMode()
        y, u = None, None
        for _ in range(len(slaves)):
            if y is not None:
                pid.setReal(measured, y)
                trms.setReal(inputs, u)
            y, u = trms.getReal(angles), pid.getReal(commands)
        for s in slaves:
            s.exitInitializationMode()
        n = int(round(duration / h))
        out = np.zeros((n, 4))
        for k in range(n):
            t = k * h
            pid.setReal(refs, list(reference(t)))
            pid.setReal(measured, y)
            trms.setReal(inputs, u)
            trms.doStep(t, h)
            pid.doStep(t, h)
            y, u = trms.getReal(angles), pid.getReal(commands)
            out[k] = y + u
        for s in slaves:
            s.terminate()
            s.freeInstance()
        return np.arange(1, n + 1) * h, out
    finally:
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)


def settling_time(t, y, target, start, band):
    """The first time after which |y - target| stays within `band` (the
    response starts at `start`, so the time is relative to it)."""
    outside = np.nonzero(np.abs(y - target) > band)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    return math.inf if last + 1 >= len(t) else t[last + 1] - start


def overshoot(y, before, after):
    """The largest excursion past `after`, relative to the step size."""
    sign = math.copysign(1.0, after - before)
    return max(0.0, float(np.max(sign * (y - after)))) / abs(after - before)


def linear_model(trms_bin, pitch):
    """A, B of the plant at the trim point holding `pitch` (yaw 0), and the
    commands there, from `trms linearize --json` (docs/model.md's plant, its
    analytic Jacobians)."""
    import json
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "lin.json"
        subprocess.run([str(trms_bin), "linearize", "--pitch", repr(pitch), "--json", str(out)],
                       check=True, capture_output=True)
        m = json.loads(out.read_text())
    return m


def main():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "closed_loop.png")
    args = p.parse_args()
    settle, span = 40.0, 60.0
    cases = [
        ("pitch set-point step -0.2 -> -0.1 rad at 40 s", pitch_step(settle, PITCH0, PITCH0 + 0.1)),
        ("pitch reference -0.2 + 0.3 sin(0.2 (t - 40)) rad", pitch_sine(settle, PITCH0)),
    ]
    fig, axes = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True)
    for col, (title, ref) in enumerate(cases):
        t, lc = run_libcosim(ref, settle + span)
        _, fm = run_fmpy(ref, settle + span)
        r = np.array([ref(x - STEP)[0] for x in t])
        d = np.max(np.abs(lc[:, :2] - fm[:, :2]))
        ax = axes[0, col]
        ax.plot(t, r, "k--", lw=1, label="reference")
        ax.plot(t, lc[:, 0], label="pitch, libcosim")
        ax.plot(t, fm[:, 0], ":", label=f"pitch, fmpy master (max diff {d:.1e} rad)")
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("pitch (rad)")
        ax.legend(fontsize=7)
        axes[1, col].plot(t, lc[:, 1], color="C2")
        axes[1, col].set_ylabel("yaw (rad)")
        axes[2, col].plot(t, lc[:, 2], label="Um")
        axes[2, col].plot(t, lc[:, 3], label="Ut")
        axes[2, col].set_ylabel("command (V)")
        axes[2, col].set_xlabel("time (s)")
        axes[2, col].legend(fontsize=7)
    fig.suptitle("TRMS_closed_loop.ssp in libcosim: TRMS.fmu under TRMS_PID.fmu (Table 2 gains), h = 10 ms")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
