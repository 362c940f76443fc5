"""The bond-graph paper's sine cases through fmpy (Co-Simulation, 10 ms steps,
default tolerance) against a reference run of the library (`trms simulate`
at tolerance 1e-10, the same held-input sampling at 10 ms): the amplitude
and phase of pitch and yaw at the input frequency, and the presence of the
cross-couplings that docs/model.md section 4 predicts."""

import math

import numpy as np
import pytest

from helpers import harmonic, phase_difference, reference, simulate, sine

# (id, Um (amplitude V, frequency Hz) or None, Ut likewise, duration s)
CASES = [
    ("main-1.5V-0.16Hz", (1.5, 0.16), None, 100.0),
    ("tail-0.6V-0.08Hz", None, (0.6, 0.08), 150.0),
    ("main-0.8V-tail-0.5V-0.05Hz", (0.8, 0.05), (0.5, 0.05), 200.0),
    ("main-1.0V-0.02Hz", (1.0, 0.02), None, 300.0),
    ("both-2.5V-1Hz", (2.5, 1.0), (2.5, 1.0), 60.0),
]
TRANSIENT = 40.0  # s: fit over the whole periods after this (pitch decay time ~26 s)

# Tolerances. The library itself, at its default tolerance 1e-6 against
# 1e-10, agrees in amplitude to < 1e-7 (relative) and in phase to < 1e-8 rad
# in all five cases; the FMU runs the same integrator between the same held
# inputs. The bounds keep a wide margin and still catch a one-step delay of
# the inputs or outputs (a phase of 2 pi f 10 ms >= 1.3e-3 rad at 0.02 Hz).
AMP_REL = 1e-4
AMP_ABS = 1e-7
PHASE = 1e-4


def run_case(tmp_path, Um, Ut, duration, start_values=None):
    um = sine(*Um) if Um else None
    ut = sine(*Ut) if Ut else None
    res = simulate(duration, 0.01, Um=um, Ut=ut, start_values=start_values)
    return res


def reference_case(tmp_path, Um, Ut, duration):
    if Um and Ut and Um != Ut:
        return reference(tmp_path, duration, Um=sine(*Um), Ut=sine(*Ut))
    motor = "both" if (Um and Ut) else ("main" if Um else "tail")
    amplitude, frequency = Um or Ut
    return reference(tmp_path, duration, signal="sine", motor=motor,
                     amplitude=amplitude, frequency=frequency)


@pytest.fixture(scope="module")
def runs(tmp_path_factory, trms_bin, fmu_path):
    out = {}
    for cid, Um, Ut, duration in CASES:
        d = tmp_path_factory.mktemp(cid)
        out[cid] = (run_case(d, Um, Ut, duration), reference_case(d, Um, Ut, duration))
    return out


@pytest.mark.parametrize("cid, Um, Ut, duration", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("output", ["pitch", "yaw"])
def test_amplitude_and_phase_match_library(runs, cid, Um, Ut, duration, output):
    fmu, ref = runs[cid]
    f = (Um or Ut)[1]
    assert np.allclose(fmu["time"], ref["time"], rtol=0, atol=1e-9)
    a_fmu, p_fmu, _ = harmonic(fmu["time"], fmu[output], f, TRANSIENT)
    a_ref, p_ref, _ = harmonic(ref["time"], ref[output], f, TRANSIENT)
    assert a_ref > 1e-3, "the reference responds at f (else the test is weak)"
    assert a_fmu == pytest.approx(a_ref, rel=AMP_REL, abs=AMP_ABS)
    assert abs(phase_difference(p_fmu, p_ref)) < PHASE


@pytest.mark.parametrize("cid, Um, Ut, duration", CASES, ids=[c[0] for c in CASES])
def test_inputs_seen_by_the_fmu_are_the_reference_inputs(runs, cid, Um, Ut, duration):
    """The whole trajectories agree too (max over the run), which rules out
    an offset or a delay of the held inputs: a 10 ms shift would move yaw by
    |yaw'| 10 ms, > 1e-4 rad in every case."""
    fmu, ref = runs[cid]
    for name in ("pitch", "yaw"):
        shift = 0.01 * np.abs(np.gradient(ref[name], ref["time"])).max()
        assert np.abs(fmu[name] - ref[name]).max() < min(1e-4, shift / 10), name


def test_main_only_input_moves_yaw(runs):
    """Um alone drives yaw through the drag reaction -D_m cos(theta) and
    the rotor gyroscopics (docs/model.md section 4): a sizeable yaw response at f."""
    fmu, _ = runs["main-1.5V-0.16Hz"]
    amp, _, _ = harmonic(fmu["time"], fmu["yaw"], 0.16, TRANSIENT)
    assert amp > 0.05
    fmu2, _ = runs["main-1.0V-0.02Hz"]
    amp2, _, _ = harmonic(fmu2["time"], fmu2["yaw"], 0.02, TRANSIENT)
    assert amp2 > 0.05


def test_main_only_yaw_vanishes_without_reaction_torque(tmp_path):
    """Same Um sine with reaction_torque off: no term of section 4 links the
    main rotor to yaw any more (Ut = 0), so yaw stays exactly 0."""
    res = run_case(tmp_path, (1.5, 0.16), None, 60.0,
                   start_values={"reaction_torque.enabled": False})
    assert np.abs(res["yaw"]).max() < 1e-12
    assert np.ptp(res["pitch"]) > 0.1


def test_tail_only_input_moves_pitch_less_but_nonzero(runs, tmp_path):
    """Ut alone acts on pitch only through the tail motor's reaction torque
    (h_t in theta' and +D_t, docs/model.md section 4) and the centrifugal term
    (I_x - I_z) psi'^2 sin cos, which is even in psi' (2f and DC, not f).
    So pitch responds at f, much less than yaw does (the direct yaw moment
    lt F_t is ~100 times the drag reaction D_t), and switching the
    reaction torque off removes most of the response at f."""
    fmu, _ = runs["tail-0.6V-0.08Hz"]
    a_pitch, _, _ = harmonic(fmu["time"], fmu["pitch"], 0.08, TRANSIENT)
    a_yaw, _, _ = harmonic(fmu["time"], fmu["yaw"], 0.08, TRANSIENT)
    assert 1e-3 < a_pitch < a_yaw / 10
    off = run_case(tmp_path, None, (0.6, 0.08), 150.0,
                   start_values={"reaction_torque.enabled": False})
    a_off, _, _ = harmonic(off["time"], off["pitch"], 0.08, TRANSIENT)
    assert a_off < a_pitch / 3
    # the centrifugal coupling remains: pitch still moves (at 2f and DC)
    assert np.ptp(off["pitch"][off["time"] > TRANSIENT]) > 1e-3
