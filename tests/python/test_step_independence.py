"""Results do not depend on the communication step beyond the sampling of
the inputs (canHandleVariableCommunicationStepSize): runs at 1 ms, 10 ms
and 50 ms through simulate_fmu."""

import math

import numpy as np
import pytest

from helpers import simulate

STEPS = (0.001, 0.01, 0.05)
DURATION = 60.0
F = 0.05  # Hz


def smooth_um(t):
    # raised cosine: starts at 0 V with zero slope, so no step transient
    return 0.5 * (1 - np.cos(2 * math.pi * F * t)) / 2


def smooth_ut(t):
    return 0.3 * (1 - np.cos(2 * math.pi * F * t)) / 2


@pytest.fixture(scope="module")
def smooth_runs(fmu_path):
    return {h: simulate(DURATION, h, Um=smooth_um, Ut=smooth_ut) for h in STEPS}


def common(fine, coarse, name):
    """fine[name] at coarse's times (every coarse time is a fine time)."""
    k = int(round((coarse["time"][1] - coarse["time"][0]) / (fine["time"][1] - fine["time"][0])))
    assert np.allclose(fine["time"][::k], coarse["time"], rtol=0, atol=1e-9)
    return fine[name][::k]


@pytest.mark.parametrize("h", STEPS[1:])
@pytest.mark.parametrize("name", ["pitch", "yaw"])
def test_smooth_input_agrees_to_1e_3_rad(smooth_runs, h, name):
    """A master holds each input over the step, i.e. delays it by h/2 on
    average: the response then differs from the 1 ms run by about
    (h - 1 ms)/2 * max|y'|. For this gentle input (0.05 Hz, up to 0.5 V and
    0.3 V) that is below 1e-3 rad even at 50 ms, which the test checks
    first, then that the difference stays below both 1e-3 rad and 1.25 times
    that first-order estimate (nothing else depends on the step)."""
    fine, coarse = smooth_runs[STEPS[0]], smooth_runs[h]
    y_fine = common(fine, coarse, name)
    rate = np.abs(np.gradient(fine[name], fine["time"])).max()
    estimate = (h - STEPS[0]) / 2 * rate
    assert estimate < 1e-3
    diff = np.abs(coarse[name] - y_fine).max()
    assert diff < 1e-3
    assert diff <= 1.25 * estimate + 1e-6


@pytest.mark.parametrize("h", STEPS[1:])
@pytest.mark.parametrize("name", ["pitch", "yaw"])
def test_smooth_input_after_half_step_delay_agrees_to_1e_5_rad(smooth_runs, h, name):
    """Compensating that half-step delay (the 1 ms run read at
    t - (h - 1 ms)/2) leaves only second-order terms, O(h^2 y''), ~1e-6 rad
    at 50 ms: a bound of 1e-5 shows that the step size changes nothing but
    the input sampling."""
    fine, coarse = smooth_runs[STEPS[0]], smooth_runs[h]
    shifted = np.interp(coarse["time"] - (h - STEPS[0]) / 2, fine["time"], fine[name])
    mask = coarse["time"] > 1.0
    assert np.abs(coarse[name] - shifted)[mask].max() < 1e-5


def test_piecewise_constant_input_is_step_independent(fmu_path):
    """An input that changes only at multiples of 50 ms is held identically
    by all three step sizes: the runs then differ only by the integrator's
    error (tolerance 1e-6, restarts at each communication point). The
    library shows < 2e-8 rad for this; the bound is 1e-6 rad."""
    rng = np.random.default_rng(2024)
    levels_m = rng.uniform(-1.0, 2.0, size=int(DURATION / 0.05) + 2)
    levels_t = rng.uniform(-1.0, 1.0, size=levels_m.size)
    um = lambda t: levels_m[np.floor(t / 0.05 + 1e-9).astype(int)]
    ut = lambda t: levels_t[np.floor(t / 0.05 + 1e-9).astype(int)]
    runs = {h: simulate(DURATION, h, Um=um, Ut=ut) for h in STEPS}
    for h in STEPS[1:]:
        for name in ("pitch", "yaw"):
            assert np.abs(runs[h][name] - common(runs[STEPS[0]], runs[h], name)).max() < 1e-6
        for name in ("omega_main", "omega_tail"):
            assert np.abs(runs[h][name] - common(runs[STEPS[0]], runs[h], name)).max() < 1e-4


def test_variable_communication_steps(fmu_path):
    """canHandleVariableCommunicationStepSize: a table with jumps between the
    0.1 s output points (repeated time rows) makes fmpy step exactly to each
    jump, i.e. irregular steps. The same held input on a regular 1 ms grid
    (every jump is on it) gives the same trajectory to the integrator's
    error. Both runs use relative tolerance 1e-9, so that error (two
    different step sequences, each with a global error of a few times the
    tolerance) stays far below the bound of 1e-6 rad: at the default 1e-6
    the two runs differ by about 1e-6 rad from the integrator alone."""
    from fmpy import simulate_fmu
    jumps = [(0.0, 0.0, 0.0), (1.234, 1.5, 0.0), (3.007, 0.5, 0.7), (4.5, -0.8, 0.2)]
    rows = []
    for k, (t, um, ut) in enumerate(jumps):
        if k:
            rows.append((t, jumps[k - 1][1], jumps[k - 1][2]))
        rows.append((t, um, ut))
    rows.append((10.0, jumps[-1][1], jumps[-1][2]))
    table = np.array(rows, dtype=[("time", np.float64), ("Um", np.float64), ("Ut", np.float64)])
    steps = []
    res = simulate_fmu(str(fmu_path), stop_time=10.0, output_interval=0.1, input=table,
                       output=["pitch", "yaw"], relative_tolerance=1e-9,
                       step_finished=lambda t, recorder: steps.append(t) or True)
    sizes = np.diff([0.0] + steps)
    assert sizes.min() < 0.099, "fmpy made irregular steps (else the test is void)"

    def held(t, column):
        out = np.zeros(t.size)
        for row in jumps:
            out[t >= row[0] - 1e-9] = row[column]
        return out

    fine = simulate(10.0, 0.001, Um=lambda t: held(t, 1), Ut=lambda t: held(t, 2),
                    relative_tolerance=1e-9)
    for name in ("pitch", "yaw"):
        ref = np.interp(res["time"], fine["time"], fine[name])
        assert np.abs(res[name] - ref).max() < 1e-6
        assert np.ptp(res[name]) > 0.05
