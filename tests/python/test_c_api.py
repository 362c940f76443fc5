"""The FMI 2.0 C API through fmpy's low-level FMU2Slave: the life cycle,
the state machine (illegal calls return fmi2Error and never crash), input
checks, doStep's rules, FMU states, serialization, several instances,
logging and input derivatives. Expected behaviour is that of the FMI 2.0
standard (Co-Simulation) and of the FMU's interface."""

import math
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest

from fmu_api import ERROR, OK, WARNING, Slave
from trms_model import Model

MODEL = Model()
OUT = ["pitch", "yaw", "pitch_rate", "yaw_rate", "omega_main", "omega_tail",
       "i_main", "i_tail", "thrust_main", "thrust_tail"]


def started(new, stop=None, reals=None, booleans=None, tolerance=None, **kw):
    s = new(**kw)
    s.initialize(stop=stop, reals=reals, booleans=booleans, tolerance=tolerance)
    return s


def run(s, steps, h, inputs=None):
    """doStep `steps` times, setting inputs(t) before each; outputs after each."""
    rows = []
    for _ in range(steps):
        if inputs is not None:
            assert s.set_real(inputs(s.time)) == OK, s.messages[-3:]
        assert s.do_step(h) == OK, s.messages[-3:]
        rows.append(s.get_real(OUT))
    return np.array(rows)


def errors(s):
    return [m for m in s.messages if m.status == ERROR]


# --- life cycle ---------------------------------------------------------------

def test_platform_and_version(new):
    s = new()
    assert s.fmu.getTypesPlatform() == "default"
    assert s.fmu.getVersion() == "2.0"


def test_life_cycle(new):
    s = new()
    assert s.setup(0.0, 10.0) == OK
    assert s.enter_init() == OK
    # initial unknowns are available in initialization mode: the rest state
    assert s.get_real(["pitch", "yaw", "rest_pitch"]) == pytest.approx(
        [MODEL.theta0, 0.0, MODEL.theta0], abs=1e-12)
    assert s.exit_init() == OK
    before = s.get_real(OUT)
    assert before[0] == pytest.approx(MODEL.theta0, abs=1e-12)
    assert before[1:] == pytest.approx([0.0] * 9, abs=1e-12)
    assert s.set_real({"Um": 1.2}) == OK
    out = run(s, 100, 0.01)
    assert out[-1, 4] > 50, "the main rotor spins up within 1 s"
    assert s.terminate() == OK
    assert s.get_real(["pitch"])[0] == out[-1, 0], "outputs readable after fmi2Terminate"
    assert s.reset() == OK
    # after Reset the instance is as instantiated: a new experiment from 0
    s.initialize(stop=10.0)
    assert s.get_real(OUT)[:2] == pytest.approx([MODEL.theta0, 0.0], abs=1e-12)
    assert s.set_real({"Um": 1.2}) == OK
    again = run(s, 100, 0.01)
    assert np.array_equal(again, out), "the same experiment after Reset, bit for bit"


def test_reset_restores_start_values(new):
    """Reset returns every variable to its start value (no leak of
    parameters set before it)."""
    s = started(new, reals={"lm": 0.3, "Cdm": 5e-7})
    s.set_real({"Um": 1.0})
    changed = run(s, 200, 0.01)
    assert s.reset() == OK
    s.initialize()
    s.set_real({"Um": 1.0})
    after = run(s, 200, 0.01)
    fresh = started(new, name="fresh")
    fresh.set_real({"Um": 1.0})
    default = run(fresh, 200, 0.01)
    assert np.array_equal(after, default)
    assert not np.array_equal(changed, default)


def test_instantiate_checks_guid_type_and_name(new, model_description):
    s = new(instantiate=False)
    assert not s.instantiate(guid="{00000000-0000-0000-0000-000000000000}")
    assert any(m.status == ERROR for m in s.messages), "the refusal is logged"
    s.messages.clear()
    assert not s.instantiate(kind=7), "fmuType is fmi2ModelExchange or fmi2CoSimulation"
    assert any(m.status == ERROR for m in s.messages)
    assert not s.instantiate(name=""), "instanceName must be non-empty"
    c = s.instantiate()
    assert c, s.messages


def test_resource_location_with_percent_escapes(new, unzipped, tmp_path):
    """fmuResourceLocation is a URI: a path with a space arrives as %20."""
    import shutil
    d = tmp_path / "dir with space"
    shutil.copytree(unzipped, d)
    from fmpy import read_model_description
    md = read_model_description(str(d / "modelDescription.xml"))
    s = Slave(md, str(d), instantiate=False)
    try:
        uri = (d / "resources").as_uri()
        assert "%20" in uri
        assert s.instantiate(resource_location=uri), s.messages
        s.initialize()
        assert s.do_step(0.1) == OK
    finally:
        s.free()


# --- the state machine ----------------------------------------------------------

def _call(s, what):
    h = {
        "doStep": lambda: s.do_step(0.01),
        "setupExperiment": lambda: s.setup(0.0, None),
        "enterInitializationMode": s.enter_init,
        "exitInitializationMode": s.exit_init,
        "terminate": s.terminate,
        "cancelStep": lambda: __import__("fmu_api").status_of(s.fmu.fmi2CancelStep, s.fmu.component),
        "setReal(lm)": lambda: s.set_real({"lm": 0.25}),
        "setReal(pitch)": lambda: s.set_real({"pitch": 0.1}),
        "setReal(rest_pitch)": lambda: s.set_real({"rest_pitch": 0.1}),
        "setReal(Um)": lambda: s.set_real({"Um": 0.5}),
    }
    return h[what]()


ILLEGAL = {
    # FMI 2.0 CS state machine (section 4.2.4): calls not allowed in a state
    "instantiated": ["doStep", "exitInitializationMode", "terminate", "cancelStep",
                     "setReal(pitch)", "setReal(rest_pitch)"],
    "initializationMode": ["doStep", "setupExperiment", "enterInitializationMode",
                           "terminate", "cancelStep", "setReal(pitch)"],
    "stepComplete": ["setupExperiment", "enterInitializationMode", "exitInitializationMode",
                     "cancelStep", "setReal(lm)", "setReal(pitch)", "setReal(rest_pitch)"],
    "terminated": ["doStep", "setupExperiment", "enterInitializationMode",
                   "exitInitializationMode", "cancelStep", "setReal(Um)", "setReal(lm)"],
}


def into(new, state):
    s = new()
    if state == "instantiated":
        return s
    s.setup(0.0, None)
    s.enter_init()
    if state == "initializationMode":
        return s
    s.exit_init()
    s.do_step(0.01)
    if state == "stepComplete":
        return s
    s.terminate()
    return s


@pytest.mark.parametrize("state, call", [(st, c) for st, cs in ILLEGAL.items() for c in cs])
def test_illegal_call_returns_error_and_logs_why(new, state, call):
    s = into(new, state)
    s.messages.clear()
    assert _call(s, call) == ERROR
    errs = errors(s)
    assert errs, "the reason is logged"
    assert all(m.category == "logStatusError" for m in errs)


def test_after_an_error_only_reset_or_an_earlier_state_continue(new):
    """FMI 2.0 section 2.1.3: after fmi2Error the simulation cannot go on
    with that instance unless it is reset or set to an earlier FMU state."""
    s = started(new)
    s.set_real({"Um": 1.0})
    state = s.get_state()
    t0 = s.time
    expected = run(s, 50, 0.01)
    assert s.set_state(state) == OK
    s.time = t0
    assert s.do_step(-1.0) == ERROR
    assert s.do_step(0.01) == ERROR, "no step in the error state"
    assert s.get_real_status(["pitch"])[0] in (OK, ERROR)  # debugging access may be allowed
    assert s.set_state(state) == OK, "an earlier FMU state recovers"
    s.time = t0
    assert np.array_equal(run(s, 50, 0.01), expected)
    assert s.do_step(math.nan) == ERROR
    assert s.reset() == OK, "Reset recovers"
    s.initialize()
    assert s.do_step(0.01) == OK


def test_bad_value_references_and_pointers(new):
    s = started(new)
    st, _ = s.get_real_status([99999])
    assert st == ERROR
    assert s.set_real({99999: 1.0}) == ERROR
    # a Boolean's reference through the Real getter
    st, _ = s.get_real_status([s.vr["reaction_torque.enabled"]])
    assert st == ERROR
    # NULL arrays with nvr > 0
    from fmu_api import status_of
    assert status_of(s.fmu.fmi2GetReal, s.fmu.component, None, 1, None) == ERROR
    assert status_of(s.fmu.fmi2SetReal, s.fmu.component, None, 1, None) == ERROR
    assert len(errors(s)) >= 5, "each refusal is logged"


def test_null_component_is_refused_without_crash(fmu_path, unzipped):
    """Calls on a NULL fmi2Component return fmi2Error (in a subprocess, so a
    crash fails this test rather than the whole run)."""
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmu_api import status_of
        md = read_model_description({str(fmu_path)!r})
        f = FMU2Slave(guid=md.guid, unzipDirectory={str(unzipped)!r}, modelIdentifier="TRMS")
        r = [status_of(f.fmi2DoStep, None, 0.0, 0.1, 1),
             status_of(f.fmi2EnterInitializationMode, None),
             status_of(f.fmi2Terminate, None),
             status_of(f.fmi2GetReal, None, None, 0, None)]
        f.fmi2FreeInstance(None)
        print(r)
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[3, 3, 3, 3]"


# --- inputs -------------------------------------------------------------------

@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_refused_and_value_kept(new, bad):
    s = started(new)
    assert s.set_real({"Um": 1.0}) == OK
    s.messages.clear()
    assert s.set_real({"Um": bad}) == ERROR
    assert s.get_real(["Um"]) == [1.0]
    errs = errors(s)
    assert errs and any("Um" in m.plain for m in errs), "the message names the input"


def test_non_finite_input_in_a_vector_changes_nothing(new):
    """fmi2SetReal(Um = 0.7, Ut = NaN) is refused as a whole or in part, but
    Ut keeps its last valid value (never NaN), and the instance recovers
    through an earlier FMU state to the trajectory of the valid inputs."""
    a = started(new)
    a.set_real({"Um": 1.0, "Ut": 0.4})
    state = a.get_state()
    t0 = a.time
    assert a.set_real({"Um": 0.7, "Ut": math.nan}) == ERROR
    assert a.get_real(["Ut"]) == [0.4]
    assert a.set_state(state) == OK
    a.time = t0
    assert a.get_real(["Um", "Ut"]) == [1.0, 0.4]
    ref = started(new, name="ref")
    ref.set_real({"Um": 1.0, "Ut": 0.4})
    assert np.array_equal(run(a, 100, 0.01), run(ref, 100, 0.01))


@pytest.mark.parametrize("name, value, limit", [("Um", 3.0, 2.5), ("Um", -7.0, -2.5),
                                                ("Ut", 2.6, 2.5), ("Ut", -2.51, -2.5)])
def test_out_of_range_input_clamped_with_warning(new, name, value, limit):
    s = started(new)
    s.messages.clear()
    assert s.set_real({name: value}) == WARNING
    warns = [m for m in s.messages if m.status == WARNING]
    assert warns and all(m.category == "logStatusWarning" for m in warns)
    assert any(name in m.plain for m in warns), "the warning names the input"
    clamped = run(s, 200, 0.01)
    ref = started(new, name="ref")
    assert ref.set_real({name: limit}) == OK
    assert np.array_equal(run(ref, 200, 0.01), clamped), "same as the limit, bit for bit"


def test_input_at_the_limit_is_not_a_warning(new):
    s = started(new)
    assert s.set_real({"Um": 2.5, "Ut": -2.5}) == OK


# --- doStep -------------------------------------------------------------------

@pytest.mark.parametrize("h", [0.0, -0.01, math.nan, math.inf])
def test_do_step_refuses_non_positive_step(new, h):
    s = started(new)
    assert s.do_step(h) == ERROR
    assert errors(s)


def test_do_step_refuses_wrong_communication_point(new):
    for k, tc in enumerate((0.2, 0.0, 0.1 + 1e-6)):
        s = started(new, name=f"s{k}")
        assert s.do_step(0.1) == OK
        assert s.do_step(0.1, t=tc) == ERROR, f"tc = {tc} is not the FMU's time (0.1)"
        assert errors(s)


def test_do_step_accepts_rounding_of_communication_points(new):
    """Masters accumulate rounding: tc within a relative 1e-12 of the
    FMU's time is its time; and ten steps of 0.1 end at the stop time 1."""
    s = started(new, stop=1.0)
    t = 0.0
    for _ in range(10):
        assert s.do_step(0.1, t=t) == OK, s.messages[-2:]
        t += 0.1          # 0.1 + 0.1 + ... = 0.9999999999999999
    assert t != 1.0
    s2 = started(new, name="b")
    assert s2.do_step(0.1) == OK
    assert s2.do_step(0.1, t=0.1 * (1 + 1e-14)) == OK


def test_do_step_refuses_step_past_stop_time(new):
    s = started(new, stop=1.0)
    assert s.do_step(0.6) == OK
    assert s.do_step(0.6) == ERROR, "0.6 + 0.6 > stopTime 1.0"
    assert errors(s)
    s2 = started(new, name="b", stop=1.0)
    assert s2.do_step(1.0) == OK, "a step exactly to the stop time is allowed"


def test_do_step_reaches_exactly_tc_plus_h(new):
    """Irregular steps add up exactly: the next tc equal to the sum of the
    steps is accepted and the state equals that of a one-step run to the
    same time, to the integrator's tolerance."""
    a = started(new, tolerance=1e-10)
    b = started(new, name="b", tolerance=1e-10)
    for s in (a, b):
        s.set_real({"Um": 1.0, "Ut": 0.5})
    for h in (0.013, 0.25, 0.0007, 0.1, 0.6363):
        assert a.do_step(h) == OK
    assert b.do_step(a.time) == OK
    assert a.do_step(0.01) == OK and b.do_step(0.01) == OK
    np.testing.assert_allclose(a.get_real(OUT), b.get_real(OUT), rtol=1e-7, atol=1e-9)


# --- FMU state ----------------------------------------------------------------

def _inputs(t):
    return {"Um": 1.2 + 0.8 * math.sin(2.0 * t), "Ut": 0.7 * math.cos(1.3 * t)}


def test_get_set_fmu_state_continues_bit_identically(new):
    s = started(new)
    run(s, 300, 0.01, _inputs)
    t_saved = s.time
    state = s.get_state()
    first = run(s, 300, 0.01, _inputs)
    assert s.set_state(state) == OK
    s.time = t_saved
    second = run(s, 300, 0.01, _inputs)
    assert np.array_equal(first, second)
    assert s.free_state(state) == OK


def test_fmu_state_holds_the_inputs_and_parameters(new):
    """A state taken with Um = 2 and reaction_torque off continues so after
    the inputs and switch were changed and the state restored."""
    s = started(new)
    s.set_real({"Um": 2.0})
    assert s.set_boolean({"reaction_torque.enabled": False}) == OK
    run(s, 100, 0.01)
    state = s.get_state()
    t_saved = s.time
    first = run(s, 100, 0.01)
    s.set_real({"Um": -1.0})
    s.set_boolean({"reaction_torque.enabled": True})
    run(s, 50, 0.01)
    assert s.set_state(state) == OK
    s.time = t_saved
    assert s.get_real(["Um"]) == [2.0]
    assert s.get_boolean(["reaction_torque.enabled"]) == [False]
    assert np.array_equal(run(s, 100, 0.01), first)


def test_serialized_state_restores_in_a_fresh_instance(new):
    s = started(new)
    run(s, 300, 0.01, _inputs)
    t_saved = s.time
    data = s.serialize(s.get_state())
    expected = run(s, 300, 0.01, _inputs)
    f = started(new, name="fresh")
    st, state = f.deserialize_status(data)
    assert st == OK, f.messages[-3:]
    assert f.set_state(state) == OK, f.messages[-3:]
    f.time = t_saved
    assert np.array_equal(run(f, 300, 0.01, _inputs), expected)


def _corruptions(data):
    n = len(data)
    flip = lambda k: data[:k] + bytes([data[k] ^ 0x01]) + data[k + 1:]
    yield "empty", b""
    yield "first byte", flip(0)
    yield "middle byte", flip(n // 2)
    yield "last byte", flip(n - 1)
    yield "truncated by 1", data[:-1]
    yield "half", data[: n // 2]
    yield "one byte more", data + b"\0"
    yield "zeros", bytes(n)
    yield "random", bytes(np.random.default_rng(7).integers(0, 256, n, dtype=np.uint8))


def test_corrupted_or_truncated_state_refused(new):
    s = started(new)
    run(s, 100, 0.01, _inputs)
    data = s.serialize(s.get_state())
    assert len(data) > 16
    for what, bad in _corruptions(data):
        f = started(new, name=f"f-{what.replace(' ', '-')}")
        f.messages.clear()
        st, _ = f.deserialize_status(bad)
        assert st == ERROR, f"{what}: accepted"
        assert errors(f), f"{what}: the refusal is logged"


def test_state_restored_in_another_process(new, fmu_path, unzipped, tmp_path):
    """A child process runs 3 s, writes its serialized state and its next
    3 s to files; this process restores the bytes and continues identically
    (the state holds no pointers)."""
    state_file, out_file = tmp_path / "state.bin", tmp_path / "next.npy"
    code = textwrap.dedent(f"""
        import sys, math
        import numpy as np
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from fmpy import read_model_description
        from fmu_api import Slave
        import test_c_api as t
        md = read_model_description({str(fmu_path)!r})
        s = Slave(md, {str(unzipped)!r}, name="child")
        s.initialize()
        t.run(s, 300, 0.01, t._inputs)
        open({str(state_file)!r}, "wb").write(s.serialize(s.get_state()))
        np.save({str(out_file)!r}, t.run(s, 300, 0.01, t._inputs))
        s.free()
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=str(Path(__file__).parent))
    assert p.returncode == 0, p.stderr
    data = state_file.read_bytes()
    expected = np.load(out_file)
    f = started(new, name="parent")
    st, state = f.deserialize_status(data)
    assert st == OK, f.messages[-3:]
    assert f.set_state(state) == OK
    f.time = 300 * 0.01   # the child's time: run() uses tc = the sum of its steps
    f.time = sum([0.01] * 300)
    got = run(f, 300, 0.01, _inputs)
    assert np.array_equal(got, expected)
    # and it is the trajectory of an uninterrupted run in this process
    u = started(new, name="whole")
    run(u, 300, 0.01, _inputs)
    assert np.array_equal(run(u, 300, 0.01, _inputs), expected)


# --- several instances ----------------------------------------------------------

def test_two_instances_with_different_parameters(new):
    a = started(new, name="a")
    b = started(new, name="b", reals={"lm": 0.3, "Kam": 0.025},
                booleans={"cable_stiffness.enabled": False})
    ra, rb = [], []
    for k in range(400):           # interleaved, in one process
        for s, rows in ((a, ra), (b, rb)):
            s.set_real(_inputs(s.time))
            assert s.do_step(0.01) == OK
            rows.append(s.get_real(OUT))
    alone_a = started(new, name="a2")
    alone_b = started(new, name="b2", reals={"lm": 0.3, "Kam": 0.025},
                      booleans={"cable_stiffness.enabled": False})
    assert np.array_equal(np.array(ra), run(alone_a, 400, 0.01, _inputs))
    assert np.array_equal(np.array(rb), run(alone_b, 400, 0.01, _inputs))
    assert np.abs(np.array(ra)[:, 0] - np.array(rb)[:, 0]).max() > 1e-2


def test_instances_on_two_threads(new):
    """Instances may run on different threads at once (ctypes releases the
    GIL during each FMI call): results equal the sequential ones."""
    cfgs = [({}, {}), ({"lm": 0.28}, {"rotor_drag.enabled": False})]
    slaves = [started(new, name=f"t{k}", reals=r, booleans=b) for k, (r, b) in enumerate(cfgs)]
    results = [None, None]

    def work(k):
        results[k] = run(slaves[k], 1000, 0.01, _inputs)
    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k, (r, b) in enumerate(cfgs):
        seq = started(new, name=f"s{k}", reals=r, booleans=b)
        assert np.array_equal(results[k], run(seq, 1000, 0.01, _inputs))


# --- logging ------------------------------------------------------------------

def test_logger_messages_have_declared_categories(new, model_description):
    declared = {c.name for c in model_description.logCategories}
    s = new(logging_on=True)
    assert s.set_debug_logging(True, []) == OK
    s.initialize(stop=1.0)
    s.set_real({"Um": 3.0})            # a warning
    s.do_step(0.5)
    s.do_step(-1.0)                    # an error
    st = s.get_state()
    s.serialize(st)
    s.set_state(st)
    s.free_state(st)
    s.terminate()
    s.reset()
    assert len(s.messages) >= 3
    statuses = {m.status for m in s.messages}
    assert {WARNING, ERROR} <= statuses
    for m in s.messages:
        assert m.category in declared, m
        assert m.instance == s.name, m
        assert m.text, m
        # preformatted: every % doubled (importers may printf the text)
        assert "%" not in m.text.replace("%%", ""), m


def test_percent_in_text_is_doubled(new):
    """An unknown category name with % in it comes back in the refusal with
    every % doubled, so a printf-formatting importer shows it as given."""
    s = new()
    name = "no%such%dcategory"
    assert s.set_debug_logging(True, [name]) == ERROR
    errs = errors(s)
    assert errs
    assert any(name in m.plain for m in errs), errs
    assert all("%" not in m.text.replace("%%", "") for m in errs)


@pytest.mark.parametrize("cats", [["logNothing"], ["logEvents", "bogus"], [""]])
def test_set_debug_logging_refuses_unknown_category(new, cats):
    s = new()
    assert s.set_debug_logging(True, cats) == ERROR
    assert errors(s)


def test_set_debug_logging_is_honoured(new, model_description):
    """Off: no informational (fmi2OK) message. On for logEvents only: the
    informational messages are all logEvents. Warnings are always logged."""
    declared = [c.name for c in model_description.logCategories]
    for cat in declared:
        assert new(name=f"c-{cat}").set_debug_logging(True, [cat]) == OK

    def life(s):
        s.initialize(stop=1.0)
        s.set_real({"Um": 2.7})
        s.do_step(0.1)
        s.terminate()
        s.reset()

    quiet = new(name="quiet", logging_on=False)
    assert quiet.set_debug_logging(False, []) == OK
    life(quiet)
    assert [m for m in quiet.messages if m.status == OK] == []
    assert [m for m in quiet.messages if m.status == WARNING], "warnings always logged"

    events = new(name="events", logging_on=False)
    assert events.set_debug_logging(True, ["logEvents"]) == OK
    life(events)
    info = [m for m in events.messages if m.status == OK]
    assert info, "life-cycle events are logged when logEvents is on"
    assert all(m.category == "logEvents" for m in info)


# --- input derivatives ------------------------------------------------------------

def _sine_run(new, h, derivatives, T=5.0, every=0.01):
    """Um = 1.2 + sin(2 pi t) at steps h, held or with its slope set by
    fmi2SetRealInputDerivatives (order 1) at each step start; (pitch,
    omega_main) every 10 ms."""
    w = 2 * math.pi
    s = started(new, name=f"h{h}-{derivatives}")
    out, k_every = [], int(round(every / h))
    for k in range(int(round(T / h))):
        t = k * h
        assert s.set_real({"Um": 1.2 + math.sin(w * t)}) == OK
        if derivatives:
            assert s.set_input_derivatives({"Um": w * math.cos(w * t)}) == OK, s.messages[-2:]
        assert s.do_step(h, t=t) == OK
        if (k + 1) % k_every == 0:
            out.append(s.get_real(["pitch", "omega_main"]))
    s.free()
    return np.array(out)


def test_input_derivatives_make_a_1hz_sine_far_more_accurate(new):
    """A held input is a first-order approximation of the sine (error
    ~ u' h / 2), an input extrapolated with its derivative a second-order
    one (error ~ u'' h^2 / 6: 3 / (omega h) ~ 48 times less at 10 ms).
    Reference: held-input runs at 0.1 ms and 0.2 ms combined by Richardson
    extrapolation (2 y(0.1 ms) - y(0.2 ms)), which cancels their first-order
    error without using input derivatives at all. Checked: at 10 ms the
    derivative run is far closer (>= 5x in pitch, >= 10x in rotor speed),
    and halving the step halves the held error (order 1) but quarters the
    derivative error (order 2)."""
    ref = 2 * _sine_run(new, 1e-4, False) - _sine_run(new, 2e-4, False)
    err = {(h, d): np.abs(_sine_run(new, h, d) - ref).max(axis=0)
           for h in (0.01, 0.005) for d in (False, True)}
    held, interp = err[(0.01, False)], err[(0.01, True)]
    assert held[1] > 0.1, "held inputs are visibly late (rad/s)"
    assert interp[0] < held[0] / 5 and interp[1] < held[1] / 10, (interp, held)
    order_held = err[(0.01, False)] / err[(0.005, False)]
    order_interp = err[(0.01, True)] / err[(0.005, True)]
    assert np.all((1.6 < order_held) & (order_held < 2.4)), order_held
    assert np.all((3.2 < order_interp) & (order_interp < 4.8)), order_interp


def test_input_derivative_rules(new):
    s = new()
    assert s.set_input_derivatives({"pitch": 1.0}) == ERROR, "outputs have no input derivative"
    s2 = started(new, name="b")
    assert s2.set_input_derivatives({"Um": 1.0}, order=0) == ERROR, "order >= 1"


# --- exports, capabilities not offered, parameter checks ---------------------------

COMMON = ["GetTypesPlatform", "GetVersion", "SetDebugLogging", "Instantiate", "FreeInstance",
          "SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "Terminate",
          "Reset", "GetReal", "GetInteger", "GetBoolean", "GetString", "SetReal", "SetInteger",
          "SetBoolean", "SetString", "GetFMUstate", "SetFMUstate", "FreeFMUstate",
          "SerializedFMUstateSize", "SerializeFMUstate", "DeSerializeFMUstate",
          "GetDirectionalDerivative"]
CO_SIM = ["SetRealInputDerivatives", "GetRealOutputDerivatives", "DoStep", "CancelStep",
          "GetStatus", "GetRealStatus", "GetIntegerStatus", "GetBooleanStatus", "GetStringStatus"]


def test_every_common_and_co_simulation_function_is_exported(unzipped):
    import ctypes
    so = ctypes.CDLL(str(Path(unzipped) / "binaries" / "linux64" / "TRMS.so"))
    missing = [f"fmi2{n}" for n in COMMON + CO_SIM if not hasattr(so, f"fmi2{n}")]
    assert missing == []


def test_capabilities_not_offered_answer_error(new):
    """maxOutputDerivativeOrder is 0: fmi2GetRealOutputDerivatives is
    exported but refused with a reason; fmi2GetStatus (only defined after
    fmi2Pending) likewise. fmi2GetDirectionalDerivative is provided: with
    respect to a parameter (no state, no input) it is refused."""
    from fmu_api import status_of
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference
    s = started(new)
    vr = (fmi2ValueReference * 1)(s.vr["pitch_rate"])
    kn = (fmi2ValueReference * 1)(s.vr["lm"])
    dk, dv = (fmi2Real * 1)(1.0), (fmi2Real * 1)()
    assert status_of(s.fmu.fmi2GetDirectionalDerivative, s.fmu.component, vr, 1, kn, 1, dk,
                     dv) == ERROR
    assert errors(s)
    s2 = started(new, name="b")
    assert status_of(s2.fmu.getRealOutputDerivatives, [s2.vr["pitch"]], [1]) == ERROR
    assert errors(s2)
    s3 = started(new, name="c")
    assert s3.do_step(0.1) == OK
    assert status_of(s3.fmu.getStatus, 0) == ERROR


def test_parameter_values_are_checked(new, model_description):
    """Values outside a declared min (lm >= 0) and integrator tolerances
    outside the declared [min, max] of `tolerance` are refused."""
    s = new()
    assert s.setup() == OK
    assert s.set_real({"lm": -1.0}) == ERROR
    tol = {v.name: v for v in model_description.modelVariables}["tolerance"]
    s2 = new(name="b")
    assert s2.setup(0.0, None, float(tol.max) * 10) == ERROR
    s3 = new(name="c")
    assert s3.set_real({"tolerance": float(tol.min) / 10}) == ERROR


def test_fixed_parameters_cannot_change_after_initialization(new):
    s = started(new)
    assert s.set_boolean({"start_at_rest": False}) == ERROR
    s2 = started(new, name="b")
    assert s2.set_real({"initial_pitch": 0.1}) == ERROR


def test_tunable_effect_switch_acts_mid_run(new):
    """armature_inductance switched off at t = 1 s (a tunable parameter, set
    in stepComplete): from then on the current is quasi-static,
    i = (Vm(Um) - Kam W_m) / Ram (docs/model.md section 6), exactly."""
    s = started(new)
    s.set_real({"Um": 1.0})
    run(s, 100, 0.01)
    assert s.set_boolean({"armature_inductance.enabled": False}) == OK
    out = run(s, 50, 0.01)
    p = MODEL.p
    i_expected = (MODEL.Vm(1.0) - p["Kam"] * out[:, 4]) / p["Ram"]
    np.testing.assert_allclose(out[:, 6], i_expected, rtol=1e-9, atol=1e-12)
    assert s.get_boolean(["armature_inductance.enabled"]) == [False]


def test_null_logger_is_safe(fmu_path, unzipped):
    """An importer that gives no logger: errors and warnings are still
    returned, nothing crashes (in a subprocess) and nothing is printed."""
    code = textwrap.dedent(f"""
        import sys, math
        from ctypes import byref
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from fmpy import read_model_description
        from fmpy.fmi2 import fmi2CallbackFunctions
        from fmu_api import Slave
        md = read_model_description({str(fmu_path)!r})
        s = Slave(md, {str(unzipped)!r}, instantiate=False)
        s.callbacks = fmi2CallbackFunctions()   # every pointer NULL
        assert s.instantiate(), "instantiate with a NULL logger"
        s.initialize()
        r = [s.set_real({{"Um": 3.0}}), s.do_step(0.1), s.do_step(-1.0)]
        s.free()
        sys.stderr.write(repr(r))
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip() == "[1, 0, 3]"
    assert p.stdout == "", "the FMU writes nothing to stdout"
