#!/usr/bin/env python3
"""Writes the fmi-cross-check-style results folder of TRMS.fmu:

    cross-check/fmus/2.0/cs/linux64/TRMS/<version>/TRMS/
        TRMS_in.csv    the input signals (Um, Ut: staircases, jumps as
                       repeated time rows)
        TRMS_ref.csv   the reference result (time, pitch, yaw)
        TRMS_ref.opt   StartTime, StopTime, StepSize, RelTol
        ReadMe.md      what the case is and how the files were made
        TRMS.fmu       a copy of target/fmu/TRMS.fmu (not committed)

The reference comes from `trms simulate --inputs TRMS_in.csv` (the
library's own simulation, no FMI call on the way) at RelTol 1e-8, each
input row held until the next, as a co-simulation master holds inputs
over a step; an importer that runs the FMU with the same options and
inputs must reproduce it (tests/python/test_cross_check.py does so with
fmpy).

    .venv/bin/python scripts/cross_check.py [--out DIR] [--trms target/release/trms]
"""

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
VERSION = "0.1.0"
CASE = os.path.join("fmus", "2.0", "cs", "linux64", "TRMS", VERSION, "TRMS")
START, STOP, STEP, RELTOL = 0.0, 20.0, 0.01, 1e-8
# (time, Um, Ut) after each jump; the values hold until the next row.
STAIRS = [(0.0, 1.0, 0.0), (4.0, 1.0, 0.5), (8.0, 1.6, 0.5), (12.0, 1.6, -0.3), (14.0, 0.6, -0.3)]

README = """# TRMS.fmu: fmi-cross-check case

The twin-rotor MIMO system (Feedback Instruments 33-220) plant, FMI 2.0
Co-Simulation, linux64, version {version}.

- `TRMS_in.csv`: the commands Um and Ut, V: staircases; a jump is two rows
  at the same time (the value before, then after); between rows a value
  holds.
- `TRMS_ref.opt`: StartTime {start}, StopTime {stop}, StepSize {step} (the
  communication step), RelTol {reltol:g} (fmi2SetupExperiment's tolerance).
- `TRMS_ref.csv`: time, pitch and yaw (rad) at every communication point,
  from the project's own simulation (`trms simulate --inputs TRMS_in.csv
  --interval {step} --tolerance {reltol:g}`), not through an importer.

An importer passes when it runs TRMS.fmu with these options, applies each
input at the start of the step it holds over, and its pitch and yaw
agree with the reference to 1e-6 rad (fmpy 0.3.32 does, to 1.1e-8 rad).

Regenerate with `.venv/bin/python scripts/cross_check.py` after
`cargo fmu`; `tests/python/test_cross_check.py`
checks that this folder is what the command writes, that the files keep
the cross-check rules (quoted CSV headers, monotonic time, under 1 MB),
and that fmpy reproduces the reference.
"""


def write_inputs(path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, quoting=csv.QUOTE_NONNUMERIC)
        w.writerow(["time", "Um", "Ut"])
        previous = None
        for t, um, ut in STAIRS:
            if previous is not None:
                w.writerow([t, *previous])
            w.writerow([t, um, ut])
            previous = (um, ut)
        w.writerow([STOP, *previous])


def write_reference(path, inputs, trms):
    with tempfile.TemporaryDirectory() as tmp:
        plain = os.path.join(tmp, "in.csv")
        # The CLI holds each row until the next and wants increasing times:
        # of two rows at one time (a jump) it gets the later.
        with open(inputs) as f:
            rows = list(csv.reader(f, quoting=csv.QUOTE_NONNUMERIC))[1:]
        last = {}
        for t, um, ut in rows:
            last[t] = (um, ut)
        with open(plain, "w") as g:
            g.write("time,Um,Ut\n")
            for t, (um, ut) in sorted(last.items()):
                g.write(f"{t!r},{um!r},{ut!r}\n")
        out = os.path.join(tmp, "sim.csv")
        subprocess.run([trms, "simulate", "--inputs", plain, "--duration", repr(STOP),
                        "--interval", repr(STEP), "--tolerance", repr(RELTOL), "--out", out],
                       check=True, capture_output=True)
        with open(out) as f:
            rows = list(csv.DictReader(f))
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        f.write('"time","pitch","yaw"\n')
        for r in rows:
            w.writerow([repr(float(r["time"])), repr(float(r["pitch"])), repr(float(r["yaw"]))])


def main(argv=None):
    a = argparse.ArgumentParser(description="Write the cross-check/ results folder")
    a.add_argument("--out", default=os.path.join(ROOT, "cross-check"))
    a.add_argument("--trms", default=os.path.join(ROOT, "target", "release", "trms"))
    a.add_argument("--fmu", default=os.path.join(ROOT, "target", "fmu", "TRMS.fmu"))
    args = a.parse_args(argv)
    case = os.path.join(args.out, CASE)
    os.makedirs(case, exist_ok=True)
    inputs = os.path.join(case, "TRMS_in.csv")
    write_inputs(inputs)
    write_reference(os.path.join(case, "TRMS_ref.csv"), inputs, args.trms)
    with open(os.path.join(case, "TRMS_ref.opt"), "w") as f:
        f.write(f"StartTime, {START!r}\nStopTime, {STOP!r}\nStepSize, {STEP!r}\nRelTol, {RELTOL!r}\n")
    with open(os.path.join(case, "ReadMe.md"), "w") as f:
        f.write(README.format(version=VERSION, start=START, stop=STOP, step=STEP, reltol=RELTOL))
    if os.path.isfile(args.fmu):
        shutil.copyfile(args.fmu, os.path.join(case, "TRMS.fmu"))
    print(f"wrote {case}", file=sys.stderr)
    return case


if __name__ == "__main__":
    main()
