"""Step responses through fmpy's simulate_fmu (Co-Simulation), checked
against docs/model.md section 4 solved in this test suite (trms_model.py):
the algebraic steady state and, over whole trajectories, the state
equations integrated by scipy's Radau."""

import math

import numpy as np
import pytest

from helpers import simulate
from trms_model import Model

MODEL = Model()
SS_MAIN = MODEL.steady_state(1.2, 0.0)
SS_TAIL = MODEL.steady_state(0.0, 1.0)
PERIOD = 2 * math.pi / MODEL.pitch_frequency()   # pitch pendulum, ~3.4 s
SIGMA = MODEL.p["r_theta"] / (2 * MODEL.I_y)    # its decay rate from r_theta, 1/s


def const(v):
    return lambda t: np.full_like(t, v)


def at(res, name, t):
    k = int(np.argmin(np.abs(res["time"] - t)))
    assert abs(res["time"][k] - t) < 1e-9
    return res[name][k]


def whole_period_mean(res, name, t_from):
    """Mean over the whole pitch periods that end at the last sample."""
    t, y = res["time"], res[name]
    n = math.floor((t[-1] - t_from) / PERIOD)
    mask = t > t[-1] - n * PERIOD
    return float(np.mean(y[mask]))


def test_independent_steady_state_matches_model_md_sanity_figures():
    """The test's own algebra reproduces docs/model.md section 5's rough figures
    (guards the transcription itself)."""
    assert SS_MAIN["omega_main"] == pytest.approx(160, rel=0.05)
    assert SS_MAIN["thrust_main"] == pytest.approx(0.3, rel=0.1)
    assert SS_MAIN["pitch"] == pytest.approx(-0.30, abs=0.01)
    assert SS_MAIN["yaw"] == pytest.approx(-0.2, abs=0.01)
    assert SS_TAIL["omega_tail"] == pytest.approx(180, rel=0.05)
    assert SS_TAIL["yaw"] == pytest.approx(1.6, abs=0.02)
    assert MODEL.theta0 == pytest.approx(-0.6737, abs=1e-4)


def test_zero_input_stays_at_rest():
    res = simulate(10.0, 0.01)
    assert np.abs(res["pitch"] - MODEL.theta0).max() < 1e-9
    for name in ("yaw", "pitch_rate", "yaw_rate", "omega_main", "omega_tail", "i_main",
                 "i_tail", "thrust_main", "thrust_tail"):
        assert np.abs(res[name]).max() < 1e-9, name


def test_main_step_60s():
    """Um = 1.2 V for 60 s, as the issue states it. The rotor (time constant
    ~1.5 s) has settled: compare it with the algebra to 1e-4. The pitch
    pendulum is lightly damped (decay time 1/sigma ~ 26 s): at 60 s it still
    swings, so compare the mean over whole periods within [30 s, 60 s]. Its
    amplitude there is at most A0 e^{-30 sigma} with A0 = |theta_ss - theta0|
    ~ 0.38 rad; the mean of a decaying sinusoid over whole periods of length
    T differs from its centre by at most A (1 - e^{-sigma T}) / (omega T),
    ~1.6e-3 rad here; the bound below is twice that."""
    res = simulate(60.0, 0.01, Um=const(1.2))
    for name in ("omega_main", "i_main", "thrust_main"):
        assert at(res, name, 60.0) == pytest.approx(SS_MAIN[name], rel=1e-4), name
    # (the tail rotor is not at rest: its axis is the pitch axis, and the
    # swinging beam drags it, W_t = w_t + theta'; the 400 s test checks it)
    A0 = abs(SS_MAIN["pitch"] - MODEL.theta0)
    omega = MODEL.pitch_frequency()
    window = 60.0 - 30.0
    bound = 2 * A0 * math.exp(-30 * SIGMA) * (1 - math.exp(-SIGMA * window)) / (omega * window)
    assert whole_period_mean(res, "pitch", 30.0) == pytest.approx(SS_MAIN["pitch"], abs=bound)
    # yaw is well damped (damping ratio ~0.25) but driven by the pitch swing
    # through cos(theta) in D_m cos(theta): same bound, scaled by the
    # sensitivity |d yaw_ss / d theta| = |tan(theta) yaw_ss| < 1 rad/rad.
    assert whole_period_mean(res, "yaw", 30.0) == pytest.approx(SS_MAIN["yaw"], abs=bound)
    # the sign conventions (docs/model.md section 1): main rotor up, yaw negative
    # (drag reaction -D_m cos(theta) with cos(theta) > 0)
    assert res["pitch"][-1] > MODEL.theta0 + 0.2
    assert np.all(res["yaw"][res["time"] > 5] < 0)


@pytest.mark.parametrize("Um, Ut", [(1.2, 0.0), (0.0, 1.0), (1.0, 0.8), (-1.5, -1.0)])
def test_step_settles_at_algebraic_steady_state(Um, Ut):
    """400 s (15 pitch decay times): the pendulum has died out to
    ~A0 e^{-400 sigma} < 1e-6 rad; all outputs equal the steady state of
    docs/model.md section 4 (rotor balance, pitch balance, yaw balance)."""
    ss = MODEL.steady_state(Um, Ut)
    res = simulate(400.0, 0.05, Um=const(Um), Ut=const(Ut))
    for name in ("pitch", "yaw"):
        assert res[name][-1] == pytest.approx(ss[name], abs=2e-6), name
    for name in ("pitch_rate", "yaw_rate"):
        assert abs(res[name][-1]) < 1e-6, name
    for name in ("omega_main", "omega_tail", "i_main", "i_tail", "thrust_main", "thrust_tail"):
        # abs: the rotor speeds are relative to the beam (W_t = w_t + theta'),
        # whose rates are < 1e-6 rad/s by now
        assert res[name][-1] == pytest.approx(ss[name], rel=1e-6, abs=1e-6), name


def test_step_energy_audit_at_steady_state():
    """electrical_power = Vm i_m + Vt i_t and stored_energy = H of docs/model.md
    section 4 (kinetic + V(theta) + cable + magnetic) at the steady state."""
    from fmpy import simulate_fmu
    from helpers import FMU_PATH, input_table
    Um, Ut = 1.0, 0.8
    ss = MODEL.steady_state(Um, Ut)
    table = input_table(400.0, 0.05, const(Um), const(Ut))
    res = simulate_fmu(str(FMU_PATH), stop_time=400.0, output_interval=0.05, input=table,
                       output=["stored_energy", "electrical_power"])
    power = MODEL.Vm(Um) * ss["i_main"] + MODEL.Vt(Ut) * ss["i_tail"]
    assert res["electrical_power"][-1] == pytest.approx(power, rel=1e-6)
    assert res["stored_energy"][-1] == pytest.approx(MODEL.stored_energy_at_rest(ss), rel=1e-6)
    # at t = 0 everything is at rest at theta0: H = V(theta0) = -hypot(G1, G2)
    assert res["stored_energy"][0] == pytest.approx(-math.hypot(MODEL.G1, MODEL.G2), rel=1e-9)
    # and no current flows yet (the armature starts at rest)
    assert res["electrical_power"][0] == pytest.approx(0.0, abs=1e-12)


def test_tail_step_60s():
    """Ut = 1 V for 60 s: the tail rotor (~0.45 s) and the yaw (damping
    ratio ~0.5) have settled; pitch gets a small kick from the tail motor's
    reaction torque and rests above theta0 by asin(D_t / hypot(G1, G2))."""
    res = simulate(60.0, 0.01, Ut=const(1.0))
    for name in ("omega_tail", "i_tail", "thrust_tail"):
        assert at(res, name, 60.0) == pytest.approx(SS_TAIL[name], rel=1e-4), name
    # yaw itself is settled (damping ratio ~0.5 at 0.57 rad/s) but follows the
    # small pitch swing through cos(theta): d yaw_ss / d theta =
    # -lt F_t sin(theta) / K(yaw) ~ 1.8, so the same whole-period mean is used
    # and its pitch bound (0.1 lift below) scaled by 2.
    lift = SS_TAIL["pitch"] - MODEL.theta0
    assert whole_period_mean(res, "yaw", 30.0) == pytest.approx(SS_TAIL["yaw"], abs=0.2 * lift)
    assert res["yaw"][-1] > 1.0, "positive tail thrust gives positive yaw (docs/model.md section 1)"
    assert lift > 1e-3
    assert whole_period_mean(res, "pitch", 30.0) == pytest.approx(SS_TAIL["pitch"], abs=0.1 * lift)


def test_reaction_torque_off_decouples_main_rotor_from_yaw():
    """docs/model.md section 6: with reaction_torque off, the -D_m cos(theta)
    and gyroscopic terms vanish; with Ut = 0 nothing else drives yaw, so it
    stays exactly at 0, while with the effect on it reaches yaw_ss < 0."""
    res = simulate(60.0, 0.05, Um=const(1.2), start_values={"reaction_torque.enabled": False})
    assert np.abs(res["yaw"]).max() < 1e-12
    assert res["omega_main"][-1] > 100


def test_reaction_torque_off_removes_tail_drag_from_pitch():
    """Tail step, reaction_torque off: the +D_t pitch term vanishes, so the
    beam returns to theta0 exactly (centrifugal term ~ yaw_rate^2 -> 0)."""
    res = simulate(400.0, 0.05, Ut=const(1.0), start_values={"reaction_torque.enabled": False})
    ss = MODEL.steady_state(0.0, 1.0, reaction_torque=False)
    assert ss["pitch"] == MODEL.theta0
    assert res["pitch"][-1] == pytest.approx(MODEL.theta0, abs=2e-6)
    assert res["yaw"][-1] == pytest.approx(ss["yaw"], abs=2e-6)


@pytest.mark.parametrize("overrides", [
    {"lm": 0.27}, {"Cdm": 4.8e-7}, {"K0": 0.05, "K1": -0.03}, {"Ram": 6.0, "Kam": 0.025},
    {"a1": 6.0, "a2": 0.5}, {"b1": 4.5}, {"g": 9.0, "mcb": 0.08}, {"Cmtp": 1.0e-5, "lt": 0.3},
])
def test_parameters_are_honoured(overrides):
    """Parameters set through simulate_fmu's start_values change the steady
    state exactly as docs/model.md's algebra with those values predicts (derived
    quantities - m_beam, inertias, G1, G2 - recomputed)."""
    model = Model(**overrides)
    ss = model.steady_state(1.0, 0.8)
    default = MODEL.steady_state(1.0, 0.8)
    res = simulate(400.0, 0.05, Um=const(1.0), Ut=const(0.8), start_values=overrides)
    moved = False
    for name in ("pitch", "yaw"):
        assert res[name][-1] == pytest.approx(ss[name], abs=2e-6), name
        moved |= abs(ss[name] - default[name]) > 1e-3
    for name in ("omega_main", "omega_tail"):
        assert res[name][-1] == pytest.approx(ss[name], rel=1e-6), name
        moved |= abs(ss[name] / default[name] - 1) > 1e-3
    assert moved, "the override must change the expected steady state"


def test_step_trajectory_matches_state_equations():
    """Both motors stepped (Um = 1.2 V, Ut = 1 V) for 30 s: the whole
    trajectory equals docs/model.md section 4's state equations integrated by
    scipy's Radau (rtol 1e-10) - an integrator independent of the FMU's.
    The FMU runs at tolerance 1e-9: the bounds leave ~100x margin for the
    FMU's error at that tolerance."""
    t_eval = np.round(np.arange(0, 3000 + 1) * 0.01, 10)
    sol = MODEL.integrate(t_eval, 1.2, 1.0)
    res = simulate(30.0, 0.01, Um=const(1.2), Ut=const(1.0), relative_tolerance=1e-9)
    assert np.allclose(res["time"], t_eval, rtol=0, atol=1e-9)
    flows = np.array([MODEL.flows(sol.y[:, k]) for k in range(t_eval.size)])
    assert np.abs(res["pitch"] - sol.y[0]).max() < 1e-6
    assert np.abs(res["yaw"] - sol.y[1]).max() < 1e-6
    assert np.abs(res["pitch_rate"] - flows[:, 0]).max() < 1e-5
    assert np.abs(res["yaw_rate"] - flows[:, 1]).max() < 1e-5
    assert np.abs(res["omega_main"] - flows[:, 2]).max() < 1e-4
    assert np.abs(res["omega_tail"] - flows[:, 3]).max() < 1e-4
    assert np.abs(res["i_main"] - sol.y[6]).max() < 1e-6
    assert np.abs(res["i_tail"] - sol.y[7]).max() < 1e-6


def test_free_beam_swing_matches_state_equations():
    """No input, released from (theta0 + 0.3, yaw 0.5) with reaction_torque
    off: the beam alone (gravity, cable, damping, centrifugal coupling of
    yaw rate into pitch, J_psi(theta)) against scipy's Radau."""
    th, ps = MODEL.theta0 + 0.3, 0.5
    t_eval = np.round(np.arange(0, 2000 + 1) * 0.01, 10)
    sol = MODEL.integrate(t_eval, 0.0, 0.0, x0=MODEL.rest_state(th, ps), reaction_torque=False)
    res = simulate(20.0, 0.01, relative_tolerance=1e-9, start_values={
        "start_at_rest": False, "initial_pitch": th, "initial_yaw": ps,
        "reaction_torque.enabled": False})
    assert res["pitch"][0] == pytest.approx(th, abs=1e-12)
    assert res["yaw"][0] == pytest.approx(ps, abs=1e-12)
    assert np.abs(res["pitch"] - sol.y[0]).max() < 1e-6
    assert np.abs(res["yaw"] - sol.y[1]).max() < 1e-6
    # the swing really is large and coupled (the test would be weak otherwise)
    assert np.ptp(res["yaw"]) > 0.5 and np.ptp(res["pitch"]) > 0.5
