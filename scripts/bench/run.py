"""The Python half of the benchmark: scipy's solve_ivp on the same
equations (baseline.py) and fmpy's simulate_fmu on the FMU, beside the FMU
figures that `cargo bench --bench fmu` wrote to target/bench/fmu.json.

Run by ./bench.sh (after the Rust bench). Prints the tables and writes
target/bench/summary.md. Every error is the max over the 10 ms grid of
max(|d pitch|, |d yaw|) in rad against the exact-input reference
(reference_{step,sine}.csv: the library's Rodas4 at rtol 1e-12).
"""

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import baseline  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(os.environ.get("TRMS_BENCH_OUT", ROOT / "target" / "bench"))
FMU = Path(os.environ.get("TRMS_FMU", ROOT / "target" / "fmu" / "TRMS.fmu"))
REPS = int(os.environ.get("TRMS_BENCH_REPS", "3"))
METHODS = ("LSODA", "Radau")
LADDER = [10.0 ** -k for k in range(3, 11)]  # the work-precision table
# "At equal accuracy": the loosest rtol of this quarter-decade grid (1e-3 ..
# 1e-12) whose error is within the FMU's. A finer grid than the decades of
# the work-precision table, so scipy is not forced a whole decade tighter
# than it needs (which would flatter the FMU).
MATCH = [10.0 ** (-k / 4) for k in range(12, 49)]

lines = []


def say(s=""):
    print(s)
    lines.append(s)


def table(header, rows):
    say("| " + " | ".join(header) + " |")
    say("|" + "|".join("---" for _ in header) + "|")
    for r in rows:
        say("| " + " | ".join(str(c) for c in r) + " |")
    say()


def err(y, ref):
    return float(np.abs(y - ref).max())


def timed(f, reps):
    best, out = math.inf, None
    for _ in range(reps):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    fmu = json.loads((OUT / "fmu.json").read_text())
    ref = {n: np.loadtxt(OUT / f"reference_{n}.csv", delimiter=",", skiprows=1)[:, 1:]
           for n in ("step", "sine")}
    say(f"reference spread |ref(1e-11) - ref(1e-12)|: step {fmu['reference_spread'][0]:.1e}, "
        f"sine {fmu['reference_spread'][1]:.1e} rad")

    # scipy: one call over 100 s per tolerance.
    runs = {}  # (case, method, rtol) -> (seconds, error, nfev, njev)

    def scipy_run(case, method, rtol, reps=1):
        key = (case, method, rtol)
        if key not in runs or reps > 1:
            s, (y, sol) = timed(lambda: baseline.solve(case, method, rtol), reps)
            runs[key] = (s, err(y, ref[case]), sol.nfev, sol.njev)
        return runs[key]

    for case in ("step", "sine"):
        for m in METHODS:
            for r in LADDER:
                scipy_run(case, m, r)
    # Check of the two transcriptions: scipy Radau at 1e-10 vs the reference.
    say(f"independent transcription check (scipy Radau rtol 1e-10 vs the Rust reference): "
        f"step {runs[('step', 'Radau', 1e-10)][1]:.1e}, sine {runs[('sine', 'Radau', 1e-10)][1]:.1e} rad")
    say()

    # Cost of one Python rhs call, to bound what an analytic Jacobian could save.
    f = baseline.make_rhs(baseline.signal("sine"))
    x0 = baseline.rest_state()
    t_rhs, _ = timed(lambda: [f(0.1 * k, x0) for k in range(10000)], 3)
    t_rhs /= 10000

    def best_scipy(case, target):
        """The fastest scipy run (over methods, loosest tolerance first)
        whose error is within the target; timed again, min of REPS."""
        best = None
        for m in METHODS:
            for r in MATCH:
                s, e, nfev, njev = scipy_run(case, m, r)
                if e <= target:
                    s, e, nfev, njev = scipy_run(case, m, r, reps=REPS)
                    if best is None or s < best[0]:
                        best = (s, e, m, r, nfev, njev)
                    break
        return best

    # The FMU at equal accuracy vs scipy's best.
    say("## FMU vs scipy at equal accuracy (100 s; FMU through the C API, scipy one solve_ivp call)")
    say()
    targets = [r for r in fmu["cases"] if r["signal"] == "step" and r["drive"] == "held"]
    targets += [r for r in fmu["ladder"]]
    targets += [r for r in fmu["cases"] if r["drive"] == "secant"]
    rows = []
    ratios = []
    for t in targets:
        b = best_scipy(t["signal"], t["exact_error"])
        fmu_s = t["seconds"]
        if b is None:
            rows.append([t["signal"], f"{t['drive']} {t['h'] * 1e3:g} ms", f"{t['exact_error']:.1e}",
                         f"{fmu_s * 1e3:.2f}", "not reached at rtol 1e-12", "", "", ""])
            continue
        s, e, m, r, nfev, njev = b
        ratios.append((t, s / fmu_s))
        jac_share = njev * 8 * t_rhs / s
        rows.append([t["signal"], f"{t['drive']} {t['h'] * 1e3:g} ms", f"{t['exact_error']:.1e}",
                     f"{fmu_s * 1e3:.2f}", f"{m} rtol {r:.1e}: err {e:.1e}", f"{s * 1e3:.1f}",
                     f"{s / fmu_s:.0f}x", f"{nfev} ({jac_share:.0%})"])
    table(["input", "FMU drive", "FMU error (rad)", "FMU ms", "scipy best (loosest rtol within the error)",
           "scipy ms", "scipy/FMU", "scipy nfev (FD-Jacobian share)"], rows)
    say(f"(Python rhs call: {t_rhs * 1e6:.1f} us; 'FD-Jacobian share': njev * 8 rhs calls as a share of "
        f"scipy's time, the most an analytic Jacobian could save)")
    say()

    # Work-precision.
    say("## Work-precision (error against the exact-input reference vs wall time for 100 s)")
    say()
    rows = []
    wp = fmu["work_precision"]
    for k, r in enumerate(LADDER):
        row = [f"{r:.0e}"]
        for sig, drive, h in (("step", "held", 0.01), ("sine", "slopes", 0.01), ("sine", "slopes", 0.001)):
            w = next(x for x in wp if x["signal"] == sig and x["drive"] == drive and abs(x["h"] - h) < 1e-12
                     and abs(x["rtol"] / r - 1) < 1e-9)
            row.append(f"{w['exact_error']:.1e} / {w['seconds'] * 1e3:.2f}")
        for case in ("step", "sine"):
            for m in METHODS:
                s, e, *_ = runs[(case, m, r)]
                row.append(f"{e:.1e} / {s * 1e3:.0f}")
        rows.append(row)
    table(["rtol", "FMU step 10 ms", "FMU sine slopes 10 ms", "FMU sine slopes 1 ms",
           "LSODA step", "Radau step", "LSODA sine", "Radau sine"], rows)
    say("(each cell: error rad / milliseconds)")
    say()

    # fmpy's simulate_fmu, held inputs (its input-derivative path crashes in 0.3.32).
    say("## fmpy simulate_fmu (held inputs), and the FMU's own share of its wall time")
    say()
    import fmpy
    rows = []
    for case in ("step", "sine"):
        for h in (0.01, 0.001):
            n = int(round(100 / h))
            if case == "step":
                tab = np.array([(0.0, 1.2, 0.0), (100.0, 1.2, 0.0)],
                               dtype=[("time", "f8"), ("Um", "f8"), ("Ut", "f8")])
            else:
                t = np.arange(n + 1) * h
                u = 2.5 * np.sin(2 * np.pi * t)
                tab = np.zeros(n + 1, dtype=[("time", "f8"), ("Um", "f8"), ("Ut", "f8")])
                tab["time"], tab["Um"], tab["Ut"] = t, u, u
            fmu_row = next(x for x in fmu["cases"] if x["signal"] == case and x["drive"] == "held"
                           and abs(x["h"] - h) < 1e-12)
            for validate in (True, False):
                s, res = timed(lambda: fmpy.simulate_fmu(
                    str(FMU), validate=validate, stop_time=100.0, output_interval=h, input=tab,
                    output=["pitch", "yaw"]), REPS)
                y = np.stack([res["pitch"], res["yaw"]], axis=1)
                every = int(round(0.01 / h))
                e = err(y[every::every][: len(ref[case])], ref[case])
                rows.append([case, f"{h * 1e3:g} ms", "yes" if validate else "no", f"{s * 1e3:.0f}",
                             f"{fmu_row['seconds'] * 1e3:.1f}", f"{fmu_row['seconds'] / s:.1%}",
                             f"{e:.1e}", f"{fmu_row['exact_error']:.1e}"])
    table(["input", "h", "validate", "fmpy ms", "FMU ms (C API, same calls)", "FMU share",
           "fmpy error", "C-API error"], rows)
    say("(FMU share: the same calls - SetReal of both inputs, DoStep, GetReal of pitch and yaw - timed "
        "through the C API by the Rust bench, over fmpy's wall time, which includes unzipping, loading, "
        "instantiating and, with validate=yes, the XML schema check)")
    say()

    (OUT / "summary.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT / 'summary.md'}")


if __name__ == "__main__":
    main()
