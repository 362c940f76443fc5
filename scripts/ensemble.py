#!/usr/bin/env python3
"""Monte Carlo ensembles of TRMS.fmu on Dask's distributed scheduler.

N runs of a pitch step response with the parameters PARAMS (default Jmy,
Cmtp, r_theta) drawn uniformly within +-SPREAD (default 5 %) of the FMU's
start values. The runs go to a Dask cluster: a LocalCluster by default,
or the scheduler at --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786) for a
real one. Each worker loads the FMU once with fmpy (a WorkerPlugin: one
extracted copy, one instance) and reuses that instance for all its runs,
going back to the start with fmi2Reset between them. A progress bar
(tqdm) counts finished runs; the results are gathered into one CSV (one
row per run and output time) and a fan plot of pitch (median, 25-75 % and
5-95 % bands).

    .venv/bin/python scripts/ensemble.py -n 200 --out ensemble.csv --plot ensemble.png
    .venv/bin/python scripts/ensemble.py -n 2000 --scheduler tcp://HOST:8786

--serial runs the same runs in this process, without Dask (the test's
reference: both must agree bit for bit, since each run starts from
fmi2Reset whatever ran before it on that instance).
"""

import argparse
import csv
import os
import sys
import threading

import numpy as np
from distributed.diagnostics.plugin import WorkerPlugin

DEFAULT_FMU = os.path.join(os.path.dirname(__file__), "..", "target", "fmu", "TRMS.fmu")
PLUGIN = "trms-fmu"


class TrmsFmu:
    """One extracted FMU and one instance of it, reused across runs."""

    def __init__(self, path):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.description = read_model_description(path)
        self.directory = extract(path)
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.start = {
            v.name: float(v.start)
            for v in self.description.modelVariables
            if v.causality == "parameter" and v.type == "Real" and v.start is not None
        }
        self.slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=self.directory,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName="ensemble",
        )
        self.slave.instantiate()
        self.lock = threading.Lock()
        self.runs = 0
        self.pid = os.getpid()

    def run(self, values, um, stop, step):
        """One run from fmi2Reset: parameters `values` (name -> value), Um
        stepped to `um` at t = 0; returns (times, pitch, yaw)."""
        with self.lock:
            s = self.slave
            if self.runs > 0:
                s.reset()
            self.runs += 1
            s.setupExperiment(startTime=0.0, stopTime=stop)
            names = list(values)
            s.setReal([self.vr[n] for n in names], [values[n] for n in names])
            s.enterInitializationMode()
            s.exitInitializationMode()
            s.setReal([self.vr["Um"]], [um])
            n = int(round(stop / step))
            times = np.arange(1, n + 1) * step
            out = np.empty((n, 2))
            t = 0.0
            for k in range(n):
                s.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                t = times[k]
                out[k] = s.getReal([self.vr["pitch"], self.vr["yaw"]])
            s.terminate()
            return times, out[:, 0], out[:, 1]

    def close(self):
        self.slave.freeInstance()


class FmuPlugin(WorkerPlugin):
    """Dask WorkerPlugin: loads the FMU once per worker, at its start."""

    name = PLUGIN

    def __init__(self, data):
        # The FMU's bytes travel with the plugin, so remote workers need no
        # shared file system.
        self.data = data

    def setup(self, worker):
        import tempfile

        directory = tempfile.mkdtemp(prefix="trms-ensemble-")
        path = os.path.join(directory, "TRMS.fmu")
        with open(path, "wb") as f:
            f.write(self.data)
        self.fmu = TrmsFmu(path)

    def teardown(self, worker):
        self.fmu.close()


def draw(start, params, n, spread, seed):
    """The runs' parameter values: start * U(1 - spread, 1 + spread)."""
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1 - spread, 1 + spread, size=(n, len(params)))
    return [{p: start[p] * f for p, f in zip(params, row)} for row in factors]


def remote_run(index, values, um, stop, step):
    """A task: run `index` on this worker's FMU instance."""
    from distributed import get_worker

    worker = get_worker()
    fmu = worker.plugins[PLUGIN].fmu
    times, pitch, yaw = fmu.run(values, um, stop, step)
    return index, times, pitch, yaw, (worker.address, fmu.pid, id(fmu))


def run_serial(path, runs, um, stop, step):
    fmu = TrmsFmu(path)
    try:
        return [(k, *fmu.run(v, um, stop, step), ("serial", fmu.pid, id(fmu))) for k, v in enumerate(runs)]
    finally:
        fmu.close()


def run_dask(path, runs, um, stop, step, scheduler=None, workers=2, progress=True):
    """The runs on Dask: returns the results in run order."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        # Workers import this module from the upload (a real cluster's
        # workers do not have the project checked out).
        client.upload_file(os.path.abspath(__file__))
        with open(path, "rb") as f:
            data = f.read()
        import ensemble  # the uploaded module's name, so workers unpickle it

        client.register_plugin(ensemble.FmuPlugin(data), name=PLUGIN)
        futures = [client.submit(ensemble.remote_run, k, v, um, stop, step, pure=False)
                   for k, v in enumerate(runs)]
        results = [None] * len(runs)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(runs), unit="run", desc="TRMS ensemble")
        for future in as_completed(futures):
            r = future.result()
            results[r[0]] = r
            if bar:
                bar.update(1)
        if bar:
            bar.close()
        return results
    finally:
        client.close()
        if cluster:
            cluster.close()


def write_csv(path, params, runs, results):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", *params, "time", "pitch", "yaw"])
        for (k, times, pitch, yaw, _), values in zip(results, runs):
            for t, p, y in zip(times, pitch, yaw):
                w.writerow([k, *(repr(float(values[q])) for q in params),
                            repr(float(t)), repr(float(p)), repr(float(y))])


def fan_plot(path, results, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    times = results[0][1]
    pitch = np.degrees(np.array([r[2] for r in results]))
    q = np.percentile(pitch, [5, 25, 50, 75, 95], axis=0)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.fill_between(times, q[0], q[4], alpha=0.25, color="C0", label="5-95 %")
    ax.fill_between(times, q[1], q[3], alpha=0.45, color="C0", label="25-75 %")
    ax.plot(times, q[2], color="C0", label="median")
    ax.set_xlabel("time, s")
    ax.set_ylabel("pitch, deg")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    a = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    a.add_argument("--fmu", default=DEFAULT_FMU)
    a.add_argument("-n", "--runs", type=int, default=100)
    a.add_argument("--params", default="Jmy,Cmtp,r_theta",
                   help="comma-separated Real parameters to vary")
    a.add_argument("--spread", type=float, default=0.05, help="relative half-width (0.05: +-5 %%)")
    a.add_argument("--seed", type=int, default=1)
    a.add_argument("--um", type=float, default=1.0, help="main-motor step, V")
    a.add_argument("--stop", type=float, default=20.0)
    a.add_argument("--step", type=float, default=0.01)
    a.add_argument("--scheduler", help="address of a Dask scheduler (default: a LocalCluster)")
    a.add_argument("--workers", type=int, default=os.cpu_count() or 2,
                   help="LocalCluster worker processes")
    a.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    a.add_argument("--out", default="ensemble.csv")
    a.add_argument("--plot", default="ensemble.png")
    a.add_argument("--no-progress", action="store_true")
    args = a.parse_args(argv)
    if not (args.runs > 0 and 0 <= args.spread < 1 and args.stop > 0 and args.step > 0):
        a.error("need --runs > 0, 0 <= --spread < 1, --stop > 0, --step > 0")
    params = [p.strip() for p in args.params.split(",") if p.strip()]
    from fmpy import read_model_description

    md = read_model_description(args.fmu)
    start = {v.name: float(v.start) for v in md.modelVariables
             if v.causality == "parameter" and v.type == "Real" and v.start is not None}
    unknown = [p for p in params if p not in start]
    if unknown:
        a.error(f"not Real parameters of the FMU: {', '.join(unknown)}")
    runs = draw(start, params, args.runs, args.spread, args.seed)
    if args.serial:
        results = run_serial(args.fmu, runs, args.um, args.stop, args.step)
    else:
        results = run_dask(args.fmu, runs, args.um, args.stop, args.step, args.scheduler,
                           args.workers, not args.no_progress)
    write_csv(args.out, params, runs, results)
    fan_plot(args.plot, results,
             f"TRMS pitch, Um = {args.um} V step, {args.runs} runs, "
             f"{', '.join(params)} +-{100 * args.spread:g} %")
    print(f"wrote {args.out} and {args.plot}", file=sys.stderr)
    return results


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    main()
