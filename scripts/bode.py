"""Bode plot of pitch / Um at a trim point: the linear model of
`trms linearize` beside the frequency response measured by simulating the
FMU (Co-Simulation through fmpy) with small sines around the same point.

Usage (from the project root, after `cargo fmu`):
    .venv/bin/python scripts/bode.py [--um 1.2] [--amplitude 0.05] [--out docs/controller-design]

Writes bode_pitch_Um.png and bode_pitch_Um.csv (frequency, linear and
simulated gain and phase) to --out, and prints the largest differences.
"""

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
from helpers import FMU_PATH, TRMS_BIN, harmonic, input_table  # noqa: E402

FREQUENCIES = [0.02, 0.05, 0.1, 0.2, 0.25, 0.29, 0.33, 0.4, 0.6, 1.0, 2.0]  # Hz


def linear_model(um, out):
    path = out / "linear_model.json"
    subprocess.run([str(TRMS_BIN), "linearize", "--um", repr(um), "--json", str(path),
                    "--mat", str(out / "linear_model.mat")], check=True, capture_output=True)
    return json.loads(path.read_text())


def frequency_response(model, f):
    """pitch/Um of the linear model at f Hz: C (jwI - A)^-1 B + D."""
    a, b, c, d = (np.array(model[k]) for k in "ABCD")
    y = model["outputs"].index("pitch")
    s = 2j * math.pi * f
    g = c[y] @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b[:, 0]) + d[y, 0]
    return abs(g), math.atan2(g.imag, g.real)


SETTLE = 150.0  # s before the fit
DT = 0.01       # s, the communication step


def run_fmu(model, duration, um):
    """The FMU from the trim angles (beam at rest there, the rotors spin
    up from rest) with Um(t) on the 10 ms grid."""
    from fmpy import simulate_fmu
    x0 = model["operating_point"]["state"]
    return simulate_fmu(str(FMU_PATH), fmi_type="CoSimulation", stop_time=duration,
                        output_interval=DT, input=input_table(duration, DT, Um=um),
                        output=["pitch"],
                        start_values={"start_at_rest": False, "initial_pitch": x0["pitch"],
                                      "initial_yaw": x0["yaw"]})


def duration_for(f):
    return SETTLE + max(4, math.ceil(30 * f)) / f


def simulated(model, um, amplitude, f, baseline):
    """Amplitude ratio and phase of pitch against Um = um + amplitude
    sin(2 pi f t). The run at constant Um (`baseline`, from the same start)
    is subtracted: what is left is the sine's effect, free of the spin-up
    transient that still rings at the pendulum frequency after SETTLE."""
    duration = duration_for(f)
    res = run_fmu(model, duration, lambda t: um + amplitude * np.sin(2 * math.pi * f * t))
    n = res["time"].size
    y = res["pitch"] - baseline["pitch"][:n]
    # The command is held over each 10 ms step: its fundamental lags the
    # sampled sine by half a step (a zero-order hold), removed here.
    gain, phase, _ = harmonic(res["time"], y, f, SETTLE)
    return gain / amplitude, phase + math.pi * f * DT


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--um", type=float, default=1.2)
    ap.add_argument("--amplitude", type=float, default=0.05)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "controller-design")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    model = linear_model(args.um, args.out)
    dense = np.logspace(math.log10(0.01), math.log10(5.0), 400)
    lin = np.array([frequency_response(model, f) for f in dense])
    baseline = run_fmu(model, max(duration_for(f) for f in FREQUENCIES),
                       lambda t: np.full_like(t, args.um))
    rows = []
    for f in FREQUENCIES:
        g, p = frequency_response(model, f)
        gs, ps = simulated(model, args.um, args.amplitude, f, baseline)
        dp = (ps - p + math.pi) % (2 * math.pi) - math.pi
        rows.append((f, g, p, gs, p + dp))
        print(f"{f:6.3f} Hz: linear {g:.5f} rad/V {math.degrees(p):8.2f} deg, "
              f"FMU {gs:.5f} rad/V {math.degrees(p + dp):8.2f} deg")
    rows = np.array(rows)
    np.savetxt(args.out / "bode_pitch_Um.csv", rows, delimiter=",",
               header="frequency_Hz,linear_gain_rad_per_V,linear_phase_rad,"
                      "fmu_gain_rad_per_V,fmu_phase_rad", comments="")
    rel = np.abs(rows[:, 3] / rows[:, 1] - 1)
    print(f"largest gain difference {rel.max():.2%}, "
          f"largest phase difference {math.degrees(np.abs(rows[:, 4] - rows[:, 2]).max()):.2f} deg")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax1.loglog(dense, lin[:, 0], label="linear model (trms linearize)")
    ax1.loglog(rows[:, 0], rows[:, 3], "o", label=f"FMU, sines of {args.amplitude} V")
    ax1.set_ylabel("|pitch / Um| (rad/V)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax2.semilogx(dense, np.degrees(np.unwrap(lin[:, 1])), label="linear model")
    ph = np.degrees(rows[:, 4])
    ref = np.degrees(np.interp(rows[:, 0], dense, np.unwrap(lin[:, 1])))
    ph = ph + 360 * np.round((ref - ph) / 360)
    ax2.semilogx(rows[:, 0], ph, "o", label="FMU")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax2.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"TRMS pitch / Um at the trim point Um = {args.um} V")
    fig.tight_layout()
    fig.savefig(args.out / "bode_pitch_Um.png", dpi=110)
    print(f"wrote {args.out / 'bode_pitch_Um.png'}")


if __name__ == "__main__":
    main()
