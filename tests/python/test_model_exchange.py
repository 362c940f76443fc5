"""Model Exchange through fmpy: its CVode solver (relative tolerance 1e-8,
absolute tolerances from the FMU's nominals) against Co-Simulation at the
same tolerance and against this suite's scipy reference (trms_model.py,
Radau at 1e-10) on the bond-graph paper's step and sine cases, and fmpy's
forward Euler at small steps converging to the reference at first order."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from helpers import FMU_PATH, held_table, input_table, sine
from trms_model import Model

MODEL = Model()
RTOL = 1e-8
# The bound: ME and CS, and ME and the scipy reference, agree to
# 1e-5 rad (measured: at most 1.2e-6 rad, tail step; CVode at rtol 1e-8
# with absolute tolerances 1e-8 times the nominals is the larger error).
ANGLE_TOL = 1e-5


def run(fmi_type, duration, interval=0.01, Um=None, Ut=None, start_values=None, **kwargs):
    """ME: the held table (input events, recorded on the grid only); CS:
    the grid table, sampled at each step start and held over the step."""
    table = None
    if Um or Ut:
        if fmi_type == "ModelExchange":
            table = held_table(duration, interval, Um, Ut)
            kwargs["record_events"] = False
        else:
            table = input_table(duration, interval, Um, Ut)
    return simulate_fmu(str(FMU_PATH), fmi_type=fmi_type, stop_time=duration,
                        output_interval=interval, relative_tolerance=RTOL,
                        input=table, start_values=start_values or {},
                        output=["pitch", "yaw", "omega_main", "omega_tail"], **kwargs)


STEPS = [("main-1.2V", 1.2, 0.0), ("tail-1V", 0.0, 1.0), ("both", 0.8, -0.6)]


@pytest.mark.parametrize("cid, um, ut", STEPS, ids=[s[0] for s in STEPS])
def test_model_exchange_step_matches_co_simulation_and_scipy(cid, um, ut):
    duration = 30.0
    me = run("ModelExchange", duration, start_values={"Um": um, "Ut": ut})
    cs = run("CoSimulation", duration, start_values={"Um": um, "Ut": ut})
    assert np.allclose(me["time"], cs["time"])
    ref = MODEL.integrate(me["time"], um, ut)
    for k, name in enumerate(["pitch", "yaw"]):
        assert np.abs(me[name] - cs[name]).max() < ANGLE_TOL, name
        assert np.abs(me[name] - ref.y[k]).max() < ANGLE_TOL, name
    # The step did something: the angles moved by far more than the bound.
    assert np.abs(me["pitch"] - MODEL.theta0).max() > 0.01 or np.abs(me["yaw"]).max() > 0.01


SINES = [("main-1.5V-0.16Hz", (1.5, 0.16), None, 30.0),
         ("tail-0.6V-0.08Hz", None, (0.6, 0.08), 30.0),
         ("both-2.5V-1Hz", (2.5, 1.0), (2.5, 1.0), 20.0)]


@pytest.mark.parametrize("cid, Um, Ut, duration", SINES, ids=[s[0] for s in SINES])
def test_model_exchange_sine_matches_co_simulation(cid, Um, Ut, duration):
    """Inputs from a table on the 10 ms grid: fmpy applies them at each
    communication point and holds them (ME: between solver.step calls,
    CS: over each step), so both see the same piecewise-constant input."""
    um = sine(*Um) if Um else None
    ut = sine(*Ut) if Ut else None
    me = run("ModelExchange", duration, Um=um, Ut=ut)
    cs = run("CoSimulation", duration, Um=um, Ut=ut)
    for name in ["pitch", "yaw"]:
        assert np.abs(me[name] - cs[name]).max() < ANGLE_TOL, name
    assert np.abs(me["pitch"] - MODEL.theta0).max() > 0.01


def test_euler_converges_at_first_order():
    """Forward Euler is stable below about twice the armature time constant
    La/Ra = 0.11 ms; at 0.1 ms and 0.05 ms its global error against the
    reference halves with the step (first order). fmpy's Euler takes one
    step per output interval, so the interval is the step."""
    duration = 2.0
    errors = []
    for h in (1e-4, 5e-5):
        res = simulate_fmu(str(FMU_PATH), fmi_type="ModelExchange", solver="Euler",
                           step_size=h, output_interval=h, stop_time=duration,
                           start_values={"Um": 1.2, "Ut": 0.5}, output=["pitch", "yaw"])
        ref = MODEL.integrate(res["time"], 1.2, 0.5)
        errors.append(max(np.abs(res["pitch"] - ref.y[0]).max(),
                          np.abs(res["yaw"] - ref.y[1]).max()))
    assert errors[0] < 1e-3
    assert 1.7 < errors[0] / errors[1] < 2.3, errors
