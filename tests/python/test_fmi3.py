"""The FMI 3.0 FMU (TRMS-fmi3.fmu) as fmpy reads, validates and runs it,
against the FMI 2.0 FMU (TRMS.fmu) built from the same variable table and
the same binary: fmpy.validation finds no problem; every variable is the
2.0 variable with the FMI 3.0 type (Real -> Float64) and the same value
reference, and the model structure lists the same dependencies; fmpy's
simulate_fmu runs it as Co-Simulation (the same steps as the 2.0 FMU:
equal to 1e-12 rad) and as Model Exchange with CVode (against the 2.0
Co-Simulation reference: 1e-5 rad) on the bond-graph paper's step and
sine cases."""

import ctypes
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu, supported_platforms
from fmpy.validation import validate_fmu

from helpers import FMU3_PATH, FMU_PATH, built, held_table, input_table, sine
from test_model_exchange import RTOL, SINES, STEPS
from test_sine_cases import CASES as LONG_SINES

# FMI 3.0 section 2.4.7: the 2.0 type -> the 3.0 type of the same variable.
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
# Co-Simulation: the same binary, steps and inputs; anything above rounding
# would be a difference in how the two faces drive the one instance.
CS_ANGLE_TOL = 1e-12
# Model Exchange (CVode at RTOL) against the Co-Simulation reference.
ME_ANGLE_TOL = 1e-5
LIBRARY = "binaries/x86_64-linux/TRMS.so"


@pytest.fixture(scope="module")
def fmu3():
    return built(FMU3_PATH, "cargo fmu")


@pytest.fixture(scope="module")
def md3(fmu3):
    return read_model_description(str(fmu3))


@pytest.fixture(scope="module")
def md2(fmu_path):
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="module")
def runnable(fmu3, tmp_path_factory):
    """The simulations need the binary's fmi3 functions: a binary without
    them fails here with the names, not somewhere inside fmpy."""
    so = tmp_path_factory.mktemp("fmi3-binary") / "TRMS.so"
    with zipfile.ZipFile(fmu3) as z:
        so.write_bytes(z.read(LIBRARY))
    lib = ctypes.CDLL(str(so))
    missing = [f for f in ("fmi3InstantiateCoSimulation", "fmi3InstantiateModelExchange",
                           "fmi3DoStep", "fmi3GetContinuousStateDerivatives")
               if not hasattr(lib, f)]
    if missing:
        pytest.fail(f"the binary exports no {', '.join(missing)}", pytrace=False)
    return fmu3


def test_validate_fmu_finds_no_problem(fmu3):
    assert validate_fmu(str(fmu3)) == []


def test_archive_layout(fmu3, md3):
    names = set(zipfile.ZipFile(fmu3).namelist())
    mid = md3.coSimulation.modelIdentifier
    assert mid == md3.modelExchange.modelIdentifier == "TRMS", "one binary, both interfaces"
    assert f"binaries/x86_64-linux/{mid}.so" in names
    assert not any(n.startswith("binaries/linux64/") for n in names), "an FMI 2.0 directory"
    assert {"modelDescription.xml", "documentation/index.html", "resources/config.toml",
            "documentation/licenses/LICENSE-MIT.txt",
            "documentation/licenses/LICENSE-APACHE.txt"} <= names
    assert "linux64" in supported_platforms(str(fmu3))
    # The same library and configuration as the FMI 2.0 FMU.
    with zipfile.ZipFile(fmu3) as z3, zipfile.ZipFile(FMU_PATH) as z2:
        assert z3.read(LIBRARY) == z2.read("binaries/linux64/TRMS.so")
        assert z3.read("resources/config.toml") == z2.read("resources/config.toml")


def test_header_and_capabilities(md2, md3):
    assert md3.fmiVersion == "3.0"
    assert md3.instantiationToken == md2.guid, "one binary checks one token"
    assert md3.modelName == md2.modelName
    # fmpy 0.3.32 reads FMI 3.0's canGetAndSetFMUState and
    # canSerializeFMUState into its FMI 2.0 spellings, and drops
    # providesDirectionalDerivatives (its class knows only the 2.0 name):
    # tests/fmi3_model_description.rs checks that attribute in the XML.
    for interface in (md3.modelExchange, md3.coSimulation):
        assert interface.canGetAndSetFMUstate and interface.canSerializeFMUstate
        assert interface.providesAdjointDerivatives
    assert not md3.modelExchange.needsCompletedIntegratorStep
    assert md3.coSimulation.canHandleVariableCommunicationStepSize
    assert not md3.coSimulation.hasEventMode
    assert md3.numberOfContinuousStates == 8
    assert md3.numberOfEventIndicators == 0
    e2, e3 = md2.defaultExperiment, md3.defaultExperiment
    assert (e3.startTime, e3.stopTime, e3.tolerance, e3.stepSize) == \
        (e2.startTime, e2.stopTime, e2.tolerance, e2.stepSize)


def test_variables_are_the_fmi2_variables_with_fmi3_types(md2, md3):
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    independent = [v for v in md3.modelVariables if v.causality == "independent"]
    assert [v.name for v in independent] == ["time"]
    assert independent[0].type == "Float64" and independent[0].start is None
    assert set(v3) - set(v2) == {"time"}
    assert set(v2) <= set(v3)
    for name, a in v2.items():
        b = v3[name]
        assert b.valueReference == a.valueReference, name
        assert b.type == FMI3_TYPE[a.type], name
        expected = "structuralParameter" if name == "model" else a.causality
        assert b.causality == expected, name
        for attribute in ("variability", "initial", "unit", "displayUnit", "min", "max",
                          "nominal", "start"):
            assert getattr(b, attribute) == getattr(a, attribute), (name, attribute)
        if a.derivative is not None:
            assert b.derivative.name == a.derivative.name, name
        else:
            assert b.derivative is None, name
    assert v3["model"].start == "reduced"


def test_model_structure_is_the_fmi2_structure(md2, md3):
    def listed(unknowns):
        return [(u.variable.name,
                 None if u.dependencies is None else sorted(d.name for d in u.dependencies))
                for u in unknowns]
    assert listed(md3.outputs) == listed(md2.outputs)
    assert listed(md3.derivatives) == listed(md2.derivatives)
    assert listed(md3.initialUnknowns) == listed(md2.initialUnknowns)
    # The state order of fmi3GetContinuousStates is the derivatives' order.
    assert [u.variable.derivative.name for u in md3.derivatives] == \
        ["pitch", "yaw", "p_theta", "p_psi", "h_m", "h_t", "i_m", "i_t"]


def co_simulation(path, duration, Um=None, Ut=None, start_values=None, **kwargs):
    """fmpy's Co-Simulation at 10 ms steps, the inputs (functions of time)
    sampled on that grid and held over each step."""
    table = input_table(duration, 0.01, Um, Ut) if (Um or Ut) else None
    return simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=duration,
                        output_interval=0.01, input=table, start_values=start_values or {},
                        output=["pitch", "yaw"], **kwargs)


def model_exchange(path, duration, Um=None, Ut=None, start_values=None):
    """fmpy's Model Exchange with CVode at RTOL, the same held inputs with
    each jump announced as an input event (helpers.held_table)."""
    kwargs = {}
    table = None
    if Um or Ut:
        table = held_table(duration, 0.01, Um, Ut)
        kwargs["record_events"] = False
    return simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=duration,
                        output_interval=0.01, relative_tolerance=RTOL, input=table,
                        start_values=start_values or {}, output=["pitch", "yaw"], **kwargs)


def assert_angles_agree(a, b, bound):
    """Pitch and yaw agree within `bound` rad on the same time grid (the
    largest difference is printed: `pytest tests/python/test_fmi3.py -s`)."""
    assert a["time"].shape == b["time"].shape
    assert np.abs(a["time"] - b["time"]).max() < 1e-9
    for name in ("pitch", "yaw"):
        difference = np.abs(a[name] - b[name]).max()
        print(f" {name}: max difference {difference:.3g} rad (bound {bound:g})", end="")
        assert difference <= bound, name


def signals(Um, Ut):
    return (sine(*Um) if Um else None), (sine(*Ut) if Ut else None)


@pytest.mark.parametrize("cid, um, ut", STEPS, ids=[s[0] for s in STEPS])
def test_co_simulation_step_equals_fmi2(runnable, cid, um, ut):
    start = {"Um": um, "Ut": ut}
    fmi3 = co_simulation(runnable, 30.0, start_values=start, relative_tolerance=RTOL)
    fmi2 = co_simulation(FMU_PATH, 30.0, start_values=start, relative_tolerance=RTOL)
    assert_angles_agree(fmi3, fmi2, CS_ANGLE_TOL)
    assert np.ptp(fmi3["pitch"]) > 0.01 or np.ptp(fmi3["yaw"]) > 0.01, "the step moved the beam"


@pytest.mark.parametrize("cid, Um, Ut, duration", LONG_SINES, ids=[c[0] for c in LONG_SINES])
def test_co_simulation_sine_equals_fmi2(runnable, cid, Um, Ut, duration):
    um, ut = signals(Um, Ut)
    fmi3 = co_simulation(runnable, duration, Um=um, Ut=ut)
    fmi2 = co_simulation(FMU_PATH, duration, Um=um, Ut=ut)
    assert_angles_agree(fmi3, fmi2, CS_ANGLE_TOL)
    assert np.ptp(fmi3["pitch"]) > 1e-3


@pytest.mark.parametrize("cid, um, ut", STEPS, ids=[s[0] for s in STEPS])
def test_model_exchange_step_matches_fmi2_co_simulation(runnable, cid, um, ut):
    start = {"Um": um, "Ut": ut}
    me = model_exchange(runnable, 30.0, start_values=start)
    cs = co_simulation(FMU_PATH, 30.0, start_values=start, relative_tolerance=RTOL)
    assert_angles_agree(me, cs, ME_ANGLE_TOL)


@pytest.mark.parametrize("cid, Um, Ut, duration", SINES, ids=[s[0] for s in SINES])
def test_model_exchange_sine_matches_fmi2_co_simulation(runnable, cid, Um, Ut, duration):
    um, ut = signals(Um, Ut)
    me = model_exchange(runnable, duration, Um=um, Ut=ut)
    cs = co_simulation(FMU_PATH, duration, Um=um, Ut=ut, relative_tolerance=RTOL)
    assert_angles_agree(me, cs, ME_ANGLE_TOL)
    assert np.ptp(me["pitch"]) > 0.01
