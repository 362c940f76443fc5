"""The closed loop TRMS.fmu + TRMS_PID.fmu in TRMS_closed_loop.ssp: the SSP
file against the SSP 1.0 schema, fmpy's own SSP runner, libcosim
(libcosimpy) from the SSP file, and a master written on fmpy's FMU2Slave
(scripts/closed_loop.py) that must give libcosim's trajectory to 1e-9 rad.

The bounds on settling time, overshoot and tracking error come from the
physics, not from a run of the FMUs: the plant linearized by `trms
linearize` (A, B at the trim point), discretized exactly over the
communication step (zero-order hold, the matrix exponential), closed by
a PID written here from the bond-graph paper's Fig. 29 (the FMU's discretization,
documented in src/controller/mod.rs) with the same one-step delay a
Jacobi master gives. The linear prediction is made at the operating point
and at the far end of the excursion; the nonlinear loop must fall within
the predictions' spread, widened by a margin.

libcosim crashes the process on an FMU it cannot load: that case runs in a
subprocess.
"""

import json
import math
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import closed_loop as cl  # noqa: E402
from helpers import built as built_artefact  # noqa: E402

H = cl.STEP
#: Seconds from rest to the operating point before the step or the sine
#: starts (the start-up transient saturates Um; 40 s leave < 1e-3 rad).
SETTLE = 40.0
#: Seconds observed after it.
SPAN = 40.0
#: Table 2 and the FMU's defaults: (Kp, Ki, Kd, feed-forward) per axis,
#: derivative filter, limit.
GAINS = [(5.0, 8.0, 10.0, 0.9), (4.0, 3.0, 5.0, 0.0)]
TF, LIMIT = 0.001, 2.5
#: The margin around the linear predictions' spread: 10 % (the spread of
#: the predictions itself covers the plant's nonlinearity across the
#: excursion; the margin covers the rest, e.g. the start-up residue).
MARGIN = 0.10


@pytest.fixture(scope="module")
def built():
    for p in (cl.TRMS_FMU, cl.PID_FMU):
        built_artefact(p, "cargo fmu --ssp")
    return built_artefact(cl.SSP_PATH, "cargo fmu --ssp")


def linear_model(trms_bin, pitch):
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([str(trms_bin), "linearize", "--pitch", repr(pitch), "--json",
                        f"{d}/lin.json", "--mat", f"{d}/lin.mat"],
                       check=True, capture_output=True)
        m = json.loads(Path(d, "lin.json").read_text())
    names = m["states"]
    x0 = np.array([m["operating_point"]["state"][s] for s in names])
    u0 = np.array([m["operating_point"]["inputs"][k] for k in ("Um", "Ut")])
    return np.array(m["A"]), np.array(m["B"]), x0, u0


def linear_loop(model, reference, n, h=H):
    """The sampled linear loop from the trim point: plant x' = A x + B u
    held over each step (exact discretization), the PID sampling (r, y)
    at the start of each step and its command applied from the next one
    (what libcosim's Jacobi steps do with a controller that holds its
    output). Returns rows (pitch, yaw, Um, Ut) after each step."""
    A, B, x0, u_op = model
    k = A.shape[0]
    M = np.zeros((k + 2, k + 2))
    M[:k, :k], M[:k, k:] = A * h, B * h
    E = expm(M)
    phi, gamma = E[:k, :k], E[:k, k:]
    # The PID at the trim point: the integral holds the trim command.
    integral = [u_op[a] - GAINS[a][3] for a in range(2)]
    derivative, previous = [0.0, 0.0], [None, None]

    def sample(a, e):
        kp, ki, kd, ff = GAINS[a]
        d = 0.0 if previous[a] is None else (TF * derivative[a] + kd * (e - previous[a])) / (TF + h)
        v = ff + kp * e + integral[a] + d
        u = min(max(v, -LIMIT), LIMIT)
        integral[a] += h * (ki * e + (u - v) / math.sqrt(kd / ki))
        derivative[a], previous[a] = d, e
        return u

    dx = np.zeros(k)
    y = x0[:2].copy()
    u = u_op.copy()
    out = np.zeros((n, 4))
    for step in range(n):
        r = reference(step * h)
        held = np.array([sample(a, r[a] - y[a]) for a in range(2)])
        dx = phi @ dx + gamma @ (u - u_op)
        u = held
        y = x0[:2] + dx[:2]
        out[step, :2], out[step, 2:] = y, u
    return out


def spread(values):
    lo, hi = min(values), max(values)
    return lo - MARGIN * abs(lo), hi + MARGIN * abs(hi)


@pytest.fixture(scope="module")
def runs(built):
    """libcosim and the fmpy master on the step, the sine and the held
    operating point (whose residue is taken off the others)."""
    n = int(round((SETTLE + SPAN) / H))
    cases = {
        "hold": lambda t: (cl.PITCH0, 0.0),
        "step": cl.pitch_step(SETTLE, cl.PITCH0, cl.PITCH0 + 0.05),
        "sine": cl.pitch_sine(SETTLE, cl.PITCH0),
    }
    out = {}
    for name, ref in cases.items():
        t, lc = cl.run_libcosim(ref, n * H)
        _, fm = cl.run_fmpy(ref, n * H)
        out[name] = (t, lc, fm, ref)
    return out


def after_settle(runs, name):
    """Time from the step, and the co-simulated rows from it with the
    held run's deviation from the operating point taken off."""
    t, lc, _, ref = runs[name]
    k0 = int(round(SETTLE / H))
    hold = runs["hold"][1]
    rows = lc[k0:].copy()
    rows[:, 0] -= hold[k0:, 0] - cl.PITCH0
    rows[:, 1] -= hold[k0:, 1]
    return t[k0:] - SETTLE, rows, (lambda s: ref(s + SETTLE))


def test_ssp_is_valid_ssp_1_0(built):
    from fmpy.ssp.ssd import read_ssd
    from fmpy.validation import validate_fmu
    ssd = read_ssd(str(built), validate=True)
    assert ssd.version == "1.0"
    assert sorted(c.name for c in ssd.system.elements) == ["pid", "trms"]
    with zipfile.ZipFile(built) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/TRMS.fmu", "resources/TRMS_PID.fmu"} <= names
    # OMSimulator reads the system's type from OpenModelica's annotation,
    # the system's last child; the schema check above accepted it.
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(built) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
    system = root.find("ssd:System", ns)
    assert system[-1].tag == "{%s}Annotations" % ns["ssd"]
    master = system.find("ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/"
                         "oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", ns)
    assert master is not None and float(master.get("stepSize")) == H
    assert validate_fmu(str(cl.PID_FMU)) == []
    # The value references the masters use are the model descriptions'.
    assert {k: cl.value_references(cl.TRMS_FMU)[k] for k in cl.TRMS_VR} == cl.TRMS_VR
    assert {k: cl.value_references(cl.PID_FMU)[k] for k in cl.PID_VR} == cl.PID_VR


def test_libcosim_equals_the_fmpy_master(runs):
    for name, (_, lc, fm, _) in runs.items():
        d = np.abs(lc[:, :2] - fm[:, :2]).max()
        print(f"{name}: max |libcosim - fmpy master| = {d:.2e} rad")
        assert d < 1e-9, name
        assert np.abs(lc[:, 2:] - fm[:, 2:]).max() < 1e-8, name


def test_pitch_step_settling_and_overshoot(runs, trms_bin):
    t, rows, ref = after_settle(runs, "step")
    before, after = cl.PITCH0, cl.PITCH0 + 0.05
    band = 0.05 * (after - before)
    ts = cl.settling_time(t, rows[:, 0], after, 0.0, band)
    os_ = cl.overshoot(rows[:, 0], before, after)
    yaw = np.abs(rows[:, 1]).max()
    predictions = []
    for pitch in (before, after):
        # The same step about the trim point of each linearization.
        lin = linear_loop(linear_model(trms_bin, pitch),
                          lambda s: (pitch + ref(s)[0] - before, 0.0), len(t))
        y = lin[:, 0] - pitch + before
        predictions.append((cl.settling_time(t, y, after, 0.0, band),
                            cl.overshoot(y, before, after),
                            np.abs(lin[:, 1]).max()))
    print(f"step: settling (5 %) {ts:.2f} s, overshoot {os_:.3f}, yaw {yaw:.4f} rad; "
          f"linear {predictions}")
    lo, hi = spread([p[0] for p in predictions])
    assert lo <= ts <= hi, (ts, predictions)
    lo, hi = spread([p[1] for p in predictions])
    assert lo <= os_ <= hi, (os_, predictions)
    assert yaw <= spread([p[2] for p in predictions])[1], (yaw, predictions)
    # And the step is tracked: the last 5 s within the band.
    assert np.abs(rows[-500:, 0] - after).max() < band


def test_sine_tracking_error(runs, trms_bin):
    t, rows, ref = after_settle(runs, "sine")
    r = np.array([ref(s - H)[0] for s in t])
    steady = t > 20.0
    rms = math.sqrt(np.mean((rows[steady, 0] - r[steady]) ** 2))
    predictions = []
    for pitch in (cl.PITCH0 - 0.3, cl.PITCH0, cl.PITCH0 + 0.3):
        lin = linear_loop(linear_model(trms_bin, pitch),
                          lambda s: (ref(s)[0] - cl.PITCH0 + pitch, 0.0), len(t))
        e = lin[steady, 0] - (r[steady] - cl.PITCH0 + pitch)
        predictions.append(math.sqrt(np.mean(e ** 2)))
    print(f"sine: rms tracking error {rms:.5f} rad; linear {predictions}")
    lo, hi = spread(predictions)
    assert lo <= rms <= hi, (rms, predictions)
    # The sine is tracked: the error is a small part of its amplitude.
    assert rms < 0.1 * 0.3


def test_fmpy_ssp_runner(built):
    """fmpy's own SSP simulation (a Jacobi master, connectors starting at
    0) runs the file; the reference comes in as the PID's start value."""
    from types import SimpleNamespace
    from fmpy.ssp.simulation import simulate_ssp
    ps = SimpleNamespace(parameters=[SimpleNamespace(name="pid.pitch_ref", value=cl.PITCH0)])
    result = simulate_ssp(str(built), stop_time=SETTLE, step_size=H, parameter_set=ps)
    pitch = result["trms.pitch"]
    assert np.all(np.isfinite(pitch))
    # From rest (-0.67 rad) to the reference, within 1e-3 rad at the end.
    assert abs(pitch[-1] - cl.PITCH0) < 1e-3, pitch[-1]


def test_libcosim_refuses_a_wrong_guid_in_a_subprocess(built, tmp_path):
    """An SSP whose PID FMU declares another GUID: the binary refuses the
    instantiation (NULL, logged) and libcosim fails; run in a subprocess,
    since libcosim may take the process down with it."""
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "resources/TRMS_PID.fmu":
                data = _with_guid(data, "{00000000-0000-0000-0000-000000000000}")
            dst.writestr(item, data)
    code = ("import sys; sys.path.insert(0, %r); import closed_loop as cl; "
            "cl.run_libcosim(lambda t: (-0.2, 0.0), 0.1, ssp=%r)") % (str(ROOT / "scripts"), str(bad))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode != 0
    assert "neither the GUID of TRMS" in p.stdout + p.stderr or p.returncode < 0, p.stderr[-2000:]


def _with_guid(fmu_bytes, guid):
    import io
    import re
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "modelDescription.xml":
                data = re.sub(rb'guid="[^"]*"', f'guid="{guid}"'.encode(), data, count=1)
            dst.writestr(item, data)
    return out.getvalue()
