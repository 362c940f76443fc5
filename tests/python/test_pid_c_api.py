"""TRMS_PID.fmu's C API through fmpy's FMU2Slave (tests/python/fmu_api.py):
the same library as TRMS.fmu, chosen by the GUID. Instantiation by GUID
(its own, TRMS's from the same binary, unknown ones), Co-Simulation only,
the state machine, the law against the bond-graph paper's Fig. 29 written out
here, tunable gains, refused values, FMU states and their bytes."""

import math
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

import closed_loop as cl  # noqa: E402
from fmu_api import CO_SIMULATION, ERROR, MODEL_EXCHANGE, OK, Slave  # noqa: E402
from helpers import built  # noqa: E402

H = 0.01


@pytest.fixture(scope="module")
def pid_md():
    return read_model_description(str(built(cl.PID_FMU, "cargo fmu --pid")))


@pytest.fixture(scope="module")
def pid_dir():
    d = extract(str(cl.PID_FMU), unzipdir=tempfile.mkdtemp(prefix="trms-pid-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def new(pid_md, pid_dir):
    made = []

    def make(**kwargs):
        s = Slave(pid_md, pid_dir, name="pid", **kwargs)
        made.append(s)
        return s
    yield make
    for s in made:
        s.free()


def errors(s):
    return [m.plain for m in s.messages if m.status == ERROR]


def test_model_description(pid_md):
    assert pid_md.coSimulation.modelIdentifier == "TRMS_PID"
    assert pid_md.modelExchange is None
    v = {x.name: x for x in pid_md.modelVariables}
    assert [n for n in v if v[n].causality == "input"] == ["pitch_ref", "yaw_ref", "pitch", "yaw"]
    assert [n for n in v if v[n].causality == "output"] == ["Um", "Ut"]
    # Table 2 (bond-graph paper): pitch Kp 5, Ki 8, Kd 10; yaw Kp 4, Ki 3, Kd 5.
    table2 = {"pitch.Kp": 5, "pitch.Ki": 8, "pitch.Kd": 10, "yaw.Kp": 4, "yaw.Ki": 3, "yaw.Kd": 5}
    for name, value in table2.items():
        assert float(v[name].start) == value and v[name].variability == "tunable", name
    assert float(v["u_max"].start) == 2.5
    # The anti-windup default: Astrom and Hagglund's sqrt(Ti Td) = sqrt(Kd/Ki).
    assert math.isclose(float(v["pitch.Tt"].start), math.sqrt(10 / 8), rel_tol=1e-15)
    assert math.isclose(float(v["yaw.Tt"].start), math.sqrt(5 / 3), rel_tol=1e-15)


def test_guid_chooses_the_model(new, pid_md, pid_dir):
    s = new(instantiate=False)
    trms = read_model_description(str(cl.TRMS_FMU)).guid
    assert trms != pid_md.guid
    # The same binary (TRMS_PID.so) instantiates TRMS when given its GUID.
    c = s.instantiate(guid=trms)
    assert c
    s.fmu.fmi2FreeInstance(c)
    s.fmu.component = None
    assert not s.instantiate(guid="{00000000-0000-0000-0000-000000000000}")
    assert "neither the GUID of TRMS" in s.messages[-1].plain
    assert pid_md.guid in s.messages[-1].plain
    # The PID has no Model-Exchange interface.
    assert not s.instantiate(kind=MODEL_EXCHANGE)
    assert "no Model-Exchange interface" in s.messages[-1].plain
    assert s.instantiate(kind=CO_SIMULATION)


def test_law_is_fig_29_discretized(new):
    """Steps of pitch_ref against a measured pitch that follows a ramp: the
    command of each sample, from the law written here, is held as Um after
    the step; the yaw loop at zero error gives its feed-forward 0."""
    s = new()
    s.initialize(reals={"pitch_ref": -0.2})
    kp, ki, kd, tf, ff = 5.0, 8.0, 10.0, 0.001, 0.9
    tt = math.sqrt(kd / ki)
    integral, derivative, previous = 0.0, 0.0, None
    for k in range(200):
        measured = -0.3 + 0.0005 * k
        assert s.set_real({"pitch": measured}) == OK
        e = -0.2 - measured
        d = 0.0 if previous is None else (tf * derivative + kd * (e - previous)) / (tf + H)
        v = ff + kp * e + integral + d
        u = min(max(v, -2.5), 2.5)
        integral += H * (ki * e + (u - v) / tt)
        derivative, previous = d, e
        assert s.do_step(H) == OK
        um, ut, i, dd = s.get_real(["Um", "Ut", "pitch.integral", "pitch.derivative"])
        assert math.isclose(um, u, rel_tol=1e-14, abs_tol=1e-14), (k, um, u)
        assert math.isclose(i, integral, rel_tol=1e-13, abs_tol=1e-15), k
        assert math.isclose(dd, d, rel_tol=1e-13, abs_tol=1e-15), k
        assert ut == 0.0


def test_outputs_held_between_steps(new):
    s = new()
    s.initialize()
    before = s.get_real(["Um"])[0]
    assert s.set_real({"pitch_ref": 0.3}) == OK
    assert s.get_real(["Um"])[0] == before  # changes only in fmi2DoStep
    assert s.do_step(H) == OK
    assert s.get_real(["Um"])[0] == min(0.9 + 5 * 0.3, 2.5)


def test_tunable_gain_and_refusals(new):
    s = new()
    s.initialize()
    assert s.set_real({"pitch.Kp": 2.0, "pitch_ref": 0.1}) == OK
    assert s.do_step(H) == OK
    assert math.isclose(s.get_real(["Um"])[0], 0.9 + 2.0 * 0.1, rel_tol=1e-15)
    for bad in ({"pitch.Kp": -1.0}, {"yaw.Tf": 0.0}, {"u_max": 0.0}, {"pitch": math.nan},
                {"yaw_ref": math.inf}, {"Um": 1.0}):
        s.reset()
        s.initialize()
        assert s.set_real(bad) == ERROR, bad
        assert errors(s), bad
    s.reset()
    assert s.set_input_derivatives({"pitch": 1.0}) == ERROR
    assert "canInterpolateInputs is false" in errors(s)[-1]


def test_illegal_calls(new):
    s = new()
    assert s.do_step(H) == ERROR
    assert "Illegal call sequence" in errors(s)[-1]
    s.reset()
    s.initialize()
    assert s.do_step(H, t=5.0) == ERROR  # wrong communication point
    assert s.do_step(H) == ERROR  # in the error state now
    assert s.reset() == OK


def test_fmu_state_and_bytes_continue_bit_identically(new):
    s = new()
    s.initialize(reals={"pitch_ref": -0.2, "yaw_ref": 0.1})

    def run(n):
        out = []
        for k in range(n):
            assert s.set_real({"pitch": -0.3 + 0.001 * k, "yaw": 0.05 * math.sin(k / 7)}) == OK
            assert s.do_step(H) == OK
            out.append(s.get_real(["Um", "Ut", "pitch.integral", "yaw.derivative"]))
        return out

    run(30)
    state = s.get_state()
    data = s.serialize(state)
    t0 = s.time
    first = run(40)
    assert s.set_state(state) == OK
    s.time = t0
    assert run(40) == first
    status, restored = s.deserialize_status(data)
    assert status == OK
    assert s.set_state(restored) == OK
    s.time = t0
    assert run(40) == first
    # Corrupted, truncated, or TRMS's bytes are refused.
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 1
    for bad in (bytes(flipped), data[:-1], data + b"\0"):
        assert s.deserialize_status(bad)[0] == ERROR
        s.reset()
