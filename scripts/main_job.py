#!/usr/bin/env python3
"""The main job: simulates target/fmu/TRMS.fmu through fmpy's simulate_fmu
in Co-Simulation, as users do, for a step and the bond-graph paper's sine cases;
writes CSV results and PNG plots into results/ and prints a table of the
responses. Run by ./run.sh (which builds the FMU first)."""

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import read_model_description, simulate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ["pitch", "yaw", "pitch_rate", "yaw_rate", "omega_main", "omega_tail",
           "i_main", "i_tail", "thrust_main", "thrust_tail", "stored_energy",
           "electrical_power"]


def sine(amplitude, frequency):
    return lambda t: amplitude * np.sin(2 * math.pi * frequency * t)


def const(value):
    return lambda t: np.full_like(t, value)


# id, title, Um(t), Ut(t), duration s
CASES = [
    ("step_main_1.2V", "Um = 1.2 V step", const(1.2), None, 60.0),
    ("step_tail_1V", "Ut = 1 V step", None, const(1.0), 60.0),
    ("sine_main_1.5V_0.16Hz", "Um = 1.5 V sine at 0.16 Hz", sine(1.5, 0.16), None, 60.0),
    ("sine_both_0.8V_0.5V_0.05Hz", "Um = 0.8 V, Ut = 0.5 V sines at 0.05 Hz",
     sine(0.8, 0.05), sine(0.5, 0.05), 60.0),
]


def input_table(duration, dt, Um, Ut):
    """Inputs on the communication grid: fmpy applies the value at each step
    start and holds it over the step."""
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    table = np.zeros(n + 1, dtype=[("time", float), ("Um", float), ("Ut", float)])
    table["time"] = t
    table["Um"] = Um(t) if Um else 0.0
    table["Ut"] = Ut(t) if Ut else 0.0
    return table


def peak(y):
    """The extreme of the excursion from the start value (signed)."""
    return float(y[np.argmax(np.abs(y - y[0]))])


def write_csv(path, result, table):
    names = ["time", "Um", "Ut"] + OUTPUTS
    um = np.interp(result["time"], table["time"], table["Um"])
    ut = np.interp(result["time"], table["time"], table["Ut"])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for k in range(result.size):
            w.writerow([repr(float(result["time"][k])), repr(float(um[k])), repr(float(ut[k]))]
                       + [repr(float(result[n][k])) for n in OUTPUTS])


def plot(path, title, result, table, rest_pitch):
    t = result["time"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax[0].step(table["time"], table["Um"], where="post", label="Um")
    ax[0].step(table["time"], table["Ut"], where="post", label="Ut")
    ax[0].set_ylabel("command (V)")
    ax[1].plot(t, np.degrees(result["pitch"]), label="pitch")
    ax[1].axhline(np.degrees(rest_pitch), color="grey", lw=0.8, ls="--", label="rest pitch")
    ax[1].plot(t, np.degrees(result["yaw"]), label="yaw")
    ax[1].set_ylabel("angle (deg)")
    ax[2].plot(t, result["omega_main"], label="omega_main")
    ax[2].plot(t, result["omega_tail"], label="omega_tail")
    ax[2].set_ylabel("rotor speed (rad/s)")
    ax[3].plot(t, result["thrust_main"], label="thrust_main")
    ax[3].plot(t, result["thrust_tail"], label="thrust_tail")
    ax[3].set_ylabel("thrust (N)")
    ax[3].set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
    fig.suptitle(f"TRMS.fmu (fmpy, Co-Simulation): {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default=str(ROOT / "target" / "fmu" / "TRMS.fmu"))
    ap.add_argument("--out", default=str(ROOT / "results"), help="output folder")
    ap.add_argument("--interval", type=float, default=0.01,
                    help="communication step = output interval, s")
    args = ap.parse_args(argv)
    fmu = Path(args.fmu)
    if not fmu.is_file():
        print(f"error: {fmu} not found; build it with `cargo fmu`",
              file=sys.stderr)
        return 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = read_model_description(str(fmu))
    rows = []
    rest_pitch = None
    for cid, title, Um, Ut, duration in CASES:
        table = input_table(duration, args.interval, Um, Ut)
        started = time.perf_counter()
        result = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=duration,
                              output_interval=args.interval, input=table, output=OUTPUTS,
                              model_description=md)
        wall = time.perf_counter() - started
        if rest_pitch is None:
            rest_pitch = float(result["pitch"][0])
        write_csv(out / f"{cid}.csv", result, table)
        plot(out / f"{cid}.png", title, result, table, rest_pitch)
        p, y = result["pitch"], result["yaw"]
        rows.append((cid, p[-1], p.mean(), peak(p), y[-1], y.mean(), peak(y),
                     result["omega_main"][-1], result["omega_tail"][-1], wall, duration / wall))
    header = ("case", "pitch final", "mean", "peak", "yaw final", "mean", "peak",
              "omega_main", "omega_tail", "wall s", "x real time")
    widths = [max(len(header[0]), *(len(r[0]) for r in rows))] + [11] * (len(header) - 1)
    print(f"TRMS.fmu through fmpy {__import__('fmpy').__version__}, Co-Simulation, "
          f"communication step {args.interval * 1000:g} ms; angles in rad, rotor speeds "
          "(final, relative to the beam) in rad/s; peak = extreme excursion from the start")
    print("  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(header, widths))))
    for r in rows:
        cells = [r[0].ljust(widths[0])]
        cells += [f"{v:11.4f}" for v in r[1:7]]
        speeds = [0.0 if abs(v) < 0.05 else v for v in r[7:9]]  # no "-0.0"
        cells += [f"{speeds[0]:11.1f}", f"{speeds[1]:11.1f}", f"{r[9]:11.3f}", f"{r[10]:11.0f}"]
        print("  ".join(cells))
    print(f"wrote {len(rows)} CSV files and {len(rows)} PNG plots into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
