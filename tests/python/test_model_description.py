"""The model description as importers read it (fmpy.read_model_description
and fmpy.validation), checked against docs/model.md and the FMI 2.0 standard."""

import zipfile

import pytest
from fmpy.validation import validate_fmu

from trms_model import EFFECTS, PARAMETERS

# Base-unit exponents (kg, m, s, A, rad) of each quantity, from docs/model.md's
# units (section 2) and FMI's BaseUnit convention (rad counted separately).
V = (1, 2, -3, -1, 0)
DIMENSIONS = {
    "m": (0, 1, 0, 0, 0),
    "kg": (1, 0, 0, 0, 0),
    "kg.m2": (1, 2, 0, 0, 0),
    "N.s2/rad2": (1, 1, 0, 0, -2),        # thrust coefficients
    "N.m.s2/rad2": (1, 2, 0, 0, -2),      # drag coefficients
    "N.m.s/rad": (1, 2, -1, 0, -1),       # viscous friction, beam damping
    "Ohm": (1, 2, -3, -2, 0),
    "H": (1, 2, -2, -2, 0),
    "N.m/A": (1, 2, -2, -1, 0),           # = V s (per rad: see Kam below)
    "N.m": (1, 2, -2, 0, 0),
    "rad/s": (0, 0, -1, 0, 1),
    "m/s2": (0, 1, -2, 0, 0),
    "1": (0, 0, 0, 0, 0),
    "1/V": tuple(-e for e in V),
    "1/V2": tuple(-2 * e for e in V),
    "1/V3": tuple(-3 * e for e in V),
}
PARAMETER_DIMENSION = {}
for n in ("lm", "lt", "lcb", "lb"):
    PARAMETER_DIMENSION[n] = DIMENSIONS["m"]
for n in ("mm", "mmr", "mt", "mtr", "mcb", "mb"):
    PARAMETER_DIMENSION[n] = DIMENSIONS["kg"]
for n in PARAMETERS:
    if n.startswith("J"):
        PARAMETER_DIMENSION[n] = DIMENSIONS["kg.m2"]
PARAMETER_DIMENSION.update({
    "Cmtp": DIMENSIONS["N.s2/rad2"], "Cmtn": DIMENSIONS["N.s2/rad2"],
    "Cttp": DIMENSIONS["N.s2/rad2"], "Cttn": DIMENSIONS["N.s2/rad2"],
    "Cdm": DIMENSIONS["N.m.s2/rad2"], "Cdt": DIMENSIONS["N.m.s2/rad2"],
    "Cmv": DIMENSIONS["N.m.s/rad"], "Ctv": DIMENSIONS["N.m.s/rad"],
    "Ram": DIMENSIONS["Ohm"], "Rat": DIMENSIONS["Ohm"],
    "Lam": DIMENSIONS["H"], "Lat": DIMENSIONS["H"],
    "Kam": DIMENSIONS["N.m/A"], "Kat": DIMENSIONS["N.m/A"],
    "r_theta": DIMENSIONS["N.m.s/rad"], "r_psi": DIMENSIONS["N.m.s/rad"],
    # cable: K(psi) in N m/rad, so K_k in N m/rad^(k+1)
    "K0": (1, 2, -2, 0, -1), "K1": (1, 2, -2, 0, -2),
    "K2": (1, 2, -2, 0, -3), "K3": (1, 2, -2, 0, -4),
    # interface: V = a1 U + a2 U^2 + ...: a_k in V^(1-k)
    "a1": DIMENSIONS["1"], "a2": DIMENSIONS["1/V"], "a3": DIMENSIONS["1/V2"], "a4": DIMENSIONS["1/V3"],
    "b1": DIMENSIONS["1"], "b2": DIMENSIONS["1/V"], "b3": DIMENSIONS["1/V2"], "b4": DIMENSIONS["1/V3"],
    "Fc_yaw": DIMENSIONS["N.m"], "Fc_pitch": DIMENSIONS["N.m"],
    "w_c": DIMENSIONS["rad/s"], "g": DIMENSIONS["m/s2"],
})

# The FMU's interface: name -> (causality, dimension).
INPUTS = {"Um": V, "Ut": V}
OUTPUTS = {
    "pitch": (0, 0, 0, 0, 1), "yaw": (0, 0, 0, 0, 1),
    "pitch_rate": DIMENSIONS["rad/s"], "yaw_rate": DIMENSIONS["rad/s"],
    "omega_main": DIMENSIONS["rad/s"], "omega_tail": DIMENSIONS["rad/s"],
    "i_main": (0, 0, 0, 1, 0), "i_tail": (0, 0, 0, 1, 0),
    "thrust_main": (1, 1, -2, 0, 0), "thrust_tail": (1, 1, -2, 0, 0),
    "stored_energy": (1, 2, -2, 0, 0), "electrical_power": (1, 2, -3, 0, 0),
    # the full model's (0 in the reduced model)
    "roll": (0, 0, 0, 0, 1), "pivot_deflection_x": (0, 1, 0, 0, 0),
    "pivot_deflection_y": (0, 1, 0, 0, 0), "pivot_deflection_z": (0, 1, 0, 0, 0),
}


def variables(md):
    return {v.name: v for v in md.modelVariables}


def dimension(md, unit_name):
    units = {u.name: u for u in md.unitDefinitions}
    assert unit_name in units, f"unit {unit_name!r} is used but not defined"
    b = units[unit_name].baseUnit
    if b is None:
        return (0, 0, 0, 0, 0)
    assert b.K == 0 and b.mol == 0 and b.cd == 0
    assert b.factor == 1.0 and b.offset == 0.0, f"{unit_name}: not an SI unit"
    return (b.kg, b.m, b.s, b.A, b.rad)


def test_validate_fmu_finds_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_archive_layout(fmu_path, model_description):
    names = set(zipfile.ZipFile(fmu_path).namelist())
    mid = model_description.coSimulation.modelIdentifier
    assert "modelDescription.xml" in names
    assert f"binaries/linux64/{mid}.so" in names
    assert "documentation/index.html" in names


def test_header_and_capabilities(model_description):
    md = model_description
    assert md.fmiVersion == "2.0"
    assert md.modelName == "TRMS"
    assert md.guid
    cs = md.coSimulation
    assert cs is not None and cs.modelIdentifier == "TRMS"
    me = md.modelExchange
    assert me is not None and me.modelIdentifier == "TRMS", "one binary, both interfaces"
    assert me.providesDirectionalDerivative and cs.providesDirectionalDerivative
    assert len(md.derivatives) == 8
    assert md.numberOfEventIndicators == 0
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate
    assert cs.canInterpolateInputs
    assert not cs.needsExecutionTool
    assert md.defaultExperiment is not None and float(md.defaultExperiment.stepSize) > 0


@pytest.mark.parametrize("name", sorted(INPUTS))
def test_inputs(model_description, name):
    v = variables(model_description)[name]
    assert v.causality == "input"
    assert v.type == "Real"
    assert v.variability == "continuous"
    assert float(v.start) == 0.0, "inputs start at 0 V (rotors at rest)"
    assert dimension(model_description, v.unit) == INPUTS[name]


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_outputs(model_description, name):
    v = variables(model_description)[name]
    assert v.causality == "output"
    assert v.type == "Real"
    assert v.variability == "continuous"
    assert dimension(model_description, v.unit) == OUTPUTS[name]
    if name in ("pitch", "yaw"):
        assert v.displayUnit == "deg"
        units = {u.name: u for u in model_description.unitDefinitions}
        deg = {d.name: d for d in units[v.unit].displayUnits}["deg"]
        assert deg.factor == pytest.approx(180 / 3.141592653589793, rel=1e-12)


def test_outputs_are_exactly_the_model_structure_outputs(model_description):
    md = model_description
    listed = {u.variable.name for u in md.outputs}
    assert listed == set(OUTPUTS)
    declared = {v.name for v in md.modelVariables if v.causality == "output"}
    assert declared == set(OUTPUTS)


@pytest.mark.parametrize("name", sorted(PARAMETERS))
def test_parameter_of_model_md(model_description, name):
    """Every parameter of docs/model.md section 2 (and the Coulomb frictions of
    section 6) is a parameter with docs/model.md's default and SI unit."""
    v = variables(model_description).get(name)
    assert v is not None, f"parameter {name} of docs/model.md is missing"
    assert v.causality == "parameter"
    assert v.type == "Real"
    assert v.initial in (None, "exact")
    assert float(v.start) == pytest.approx(PARAMETERS[name], rel=1e-12, abs=0.0)
    got = dimension(model_description, v.unit) if v.unit else (0, 0, 0, 0, 0)
    want = PARAMETER_DIMENSION[name]
    if name in ("Kam", "Kat"):
        # docs/model.md gives N m/A "= V s/rad": either way of counting rad is right
        assert got in (want, want[:4] + (-1,))
    else:
        assert got == want, f"{name}: unit {v.unit!r}"
    if v.min is not None:
        assert float(v.min) <= PARAMETERS[name]
    if v.max is not None:
        assert float(v.max) >= PARAMETERS[name]


@pytest.mark.parametrize("effect", sorted(EFFECTS))
def test_effect_switch(model_description, effect):
    v = variables(model_description).get(f"{effect}.enabled")
    assert v is not None, f"switch {effect}.enabled of docs/model.md section 6 is missing"
    assert v.causality == "parameter"
    assert v.type == "Boolean"
    assert v.start in ("true", "false", True, False)
    assert (v.start in ("true", True)) == EFFECTS[effect], "docs/model.md section 6 default"


def test_solver_and_initial_state_parameters(model_description):
    vs = variables(model_description)
    tol = vs["tolerance"]
    assert tol.causality == "parameter" and tol.type == "Real" and 0 < float(tol.start) < 1
    rest = vs["start_at_rest"]
    assert rest.causality == "parameter" and rest.type == "Boolean"
    assert rest.start in ("true", True)
    for name in ("initial_pitch", "initial_yaw"):
        v = vs[name]
        assert v.causality == "parameter" and v.type == "Real"
        assert dimension(model_description, v.unit) == (0, 0, 0, 0, 1)
    rp = vs["rest_pitch"]
    assert rp.causality == "calculatedParameter"
    assert rp.initial in (None, "calculated", "approx")
    assert dimension(model_description, rp.unit) == (0, 0, 0, 0, 1)


def test_inputs_are_exactly_um_and_ut(model_description):
    vs = variables(model_description)
    assert {n for n, v in vs.items() if v.causality == "input"} == set(INPUTS)


def test_log_categories(model_description):
    cats = [c.name for c in model_description.logCategories]
    assert cats, "LogCategories are declared"
    assert len(cats) == len(set(cats))
    assert {"logStatusWarning", "logStatusError"} <= set(cats)
    for c in model_description.logCategories:
        assert c.description, f"category {c.name} has a description"


def test_structural_parameter_model(model_description):
    """`model`: a String parameter, fixed, start "reduced" (FMI
    2.0 has no structuralParameter causality; fixed parameters are settable
    exactly before fmi2ExitInitializationMode)."""
    v = variables(model_description)["model"]
    assert v.type == "String" and v.causality == "parameter"
    assert v.variability == "fixed" and v.initial in (None, "exact")
    assert v.start == "reduced"
