<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TRMS_RK4" guid="{6d1c5f3e-9b7a-4e21-a0f4-rk4peer00001}" description="Benchmark peer: docs/model.md in C, fixed-step RK4 with 0.25 ms substeps" generationTool="hand-written (benches/peer)" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="TRMS_RK4" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0"/>
  <ModelVariables>
    <ScalarVariable name="Um" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="Ut" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="pitch" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="yaw" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3"/>
      <Unknown index="4"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
