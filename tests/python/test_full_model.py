"""The full 61-state model (`model = full`) through fmpy: the step
and sine cases against the reduced model (an independent derivation of the
same physics, docs/model.md section 4) within the gap that the pads' compliance
explains, the rotor's steady state against this suite's own algebra
(trms_model.py), fmpy's validation on every run, start values, FMU states,
and the refusals (Model Exchange, cross-model states); input ramps."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_api import ERROR, OK
from helpers import FMU_PATH, input_table, sine
from trms_model import Model

FULL = {"model": "full"}
OUT = ["pitch", "yaw", "omega_main", "omega_tail", "i_main", "roll",
       "pivot_deflection_x", "pivot_deflection_y", "pivot_deflection_z"]
MODEL = Model()


def const(v):
    return lambda t: np.full_like(t, v)


def run(duration, Um=None, Ut=None, start_values=None, **kwargs):
    """simulate_fmu in Co-Simulation at 10 ms, fmpy's validation on."""
    return simulate_fmu(
        str(FMU_PATH), fmi_type="CoSimulation", stop_time=duration, output_interval=0.01,
        input=input_table(duration, 0.01, Um, Ut), output=OUT, validate=True,
        start_values=start_values or {}, **kwargs)


# (id, Um, Ut, duration s, bound on |pitch gap|, on |yaw gap|, rad).
# The bounds are twice the largest gap of the table in docs/benchmarks.md
# (both models at rtol 1e-8): that gap falls exactly like 1/stiffness of the
# pads (x10 stiffer pads: /10), so it is the pads' compliance, not an
# integration error (each model's own error at the FMU's default rtol 1e-6
# is below 1e-5 rad on these cases).
CASES = [
    ("step-main-1.2V", const(1.2), None, 60.0, 3.4e-3, 4.9e-3),
    ("step-tail-1.0V", None, const(1.0), 60.0, 2.8e-4, 3.5e-4),
    ("sine-main-1.5V-0.16Hz", sine(1.5, 0.16), None, 100.0, 2.6e-3, 6.1e-3),
    ("sine-tail-0.6V-0.08Hz", None, sine(0.6, 0.08), 150.0, 2.3e-4, 7.4e-5),
]


@pytest.fixture(scope="module")
def pairs():
    return {cid: (run(d, Um, Ut, FULL), run(d, Um, Ut)) for cid, Um, Ut, d, *_ in CASES}


@pytest.mark.parametrize("cid, Um, Ut, duration, pitch_gap, yaw_gap", CASES,
                         ids=[c[0] for c in CASES])
def test_full_model_follows_the_reduced_model_within_the_pad_gap(
        pairs, cid, Um, Ut, duration, pitch_gap, yaw_gap):
    full, reduced = pairs[cid]
    assert np.array_equal(full["time"], reduced["time"])
    gap_pitch = np.abs(full["pitch"] - reduced["pitch"]).max()
    gap_yaw = np.abs(full["yaw"] - reduced["yaw"]).max()
    assert gap_pitch < pitch_gap, gap_pitch
    assert gap_yaw < yaw_gap, gap_yaw
    # It is the full model that ran: the pads give way (a reduced run has
    # no roll and a rigid pivot, and would show no gap at all).
    assert np.abs(full["roll"]).max() > 0 and np.abs(reduced["roll"]).max() == 0
    assert gap_pitch > 0
    # The pivot carries the weight: M g / Cp downwards (Cp = 1e5 N/m).
    p = MODEL.p
    mass = MODEL.m_beam + p["mcb"] + p["mb"] + p["mm"] + p["mmr"] + p["mt"] + p["mtr"]
    dz = full["pivot_deflection_z"]
    assert np.abs(dz + mass * p["g"] / 1e5).max() < 0.05 * mass * p["g"] / 1e5


def test_main_rotor_reaches_the_algebraic_steady_state(pairs):
    """The rotor's torque balance does not involve the pads: its speed at
    60 s is docs/model.md section 4's algebraic steady state (this suite's own
    solution of it)."""
    full, _ = pairs["step-main-1.2V"]
    ss = MODEL.steady_state(1.2, 0.0)
    assert full["omega_main"][-1] == pytest.approx(ss["omega_main"], rel=1e-3)
    assert full["i_main"][-1] == pytest.approx(ss["i_main"], rel=1e-3)


def test_start_values_of_the_full_model():
    res = run(0.5, start_values={**FULL, "start_at_rest": False,
                                 "initial_pitch": -0.3, "initial_yaw": 0.2})
    assert res["pitch"][0] == -0.3 and res["yaw"][0] == 0.2
    assert res["roll"][0] == 0.0
    # Held at -0.3 rad away from its rest pitch (-0.674), the beam falls.
    assert res["pitch"][-1] < -0.3 - 0.01


def test_model_exchange_refuses_the_full_model():
    with pytest.raises(Exception):
        simulate_fmu(str(FMU_PATH), fmi_type="ModelExchange", stop_time=0.1,
                     start_values=FULL)


def _inputs(t):
    return {"Um": 1.2 + 0.8 * math.sin(2.0 * t), "Ut": 0.7 * math.cos(1.3 * t)}


def steps(s, n):
    rows = []
    for _ in range(n):
        assert s.set_real(_inputs(s.time)) == OK
        assert s.do_step(0.01) == OK, s.messages[-3:]
        rows.append(s.get_real(OUT))
    return np.array(rows)


def test_fmu_state_round_trip_of_the_full_model(new):
    s = new()
    s.initialize(strings=FULL)
    assert s.get_string(["model"]) == ["full"]
    steps(s, 50)
    t_saved = s.time
    state = s.get_state()
    data = s.serialize(state)
    first = steps(s, 50)
    assert s.set_state(state) == OK
    s.time = t_saved
    assert np.array_equal(steps(s, 50), first)
    fresh = new(name="fresh")
    fresh.initialize(strings=FULL)
    st, restored = fresh.deserialize_status(data)
    assert st == OK, fresh.messages[-3:]
    assert fresh.set_state(restored) == OK, fresh.messages[-3:]
    fresh.time = t_saved
    assert np.array_equal(steps(fresh, 50), first)
    # Into an instance running the reduced model: refused, saying why.
    reduced = new(name="reduced")
    reduced.initialize()
    st, restored = reduced.deserialize_status(data)
    assert st == OK
    assert reduced.set_state(restored) == ERROR
    assert "saved with model = full, this instance has model = reduced" in \
        reduced.messages[-1].text


def test_model_is_fixed_after_initialization_and_names_are_checked(new):
    s = new()
    assert s.set_string({"model": "Full"}) == ERROR
    assert "it must be 'reduced' or 'full'" in s.messages[-1].text
    s = new(name="second")
    s.initialize(strings=FULL)
    assert s.set_string({"model": "reduced"}) == ERROR
    assert "cannot be set in state stepComplete" in s.messages[-1].text


def test_input_derivatives_ramp_the_full_models_inputs(new):
    # fmi2SetRealInputDerivatives with model = full: Um ramps at 0.5 V/s
    # from 1 V over the coming steps (0.5 s: to 1.25 V), until a new value
    # holds it again.
    s = new()
    s.initialize(strings=FULL)
    assert s.set_real({"Um": 1.0}) == OK
    assert s.set_input_derivatives({"Um": 0.5}) == OK
    for _ in range(50):
        assert s.do_step(0.01) == OK, s.messages[-3:]
    assert abs(s.get_real(["Um"])[0] - 1.25) < 1e-12
    assert s.set_real({"Um": 0.8}) == OK
    for _ in range(10):
        assert s.do_step(0.01) == OK
    assert s.get_real(["Um"])[0] == 0.8
