<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TRMS_PID" guid="{d7798acc-e550-0bfa-9e93-16972d4710c9}" description="PID control of the TRMS pitch and yaw (bond-graph paper section 4, Fig. 29, Table 2): filtered derivative, +-2.5 V clamp with back-calculation anti-windup, pitch feed-forward; sampled at the communication step" version="0.1.0" generationTool="trms 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="TRMS_PID" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="V.s/rad">
      <BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/>
    </Unit>
    <Unit name="V/rad">
      <BaseUnit kg="1" m="2" s="-3" A="-1" rad="-1"/>
    </Unit>
    <Unit name="V/rad.s">
      <BaseUnit kg="1" m="2" s="-4" A="-1" rad="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Life-cycle events: instantiation, initialization, reset, termination, effect switches, FMU-state save and restore"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi2Warning (always logged)"/>
    <Category name="logStatusError" description="Messages of calls that return fmi2Error (always logged)"/>
    <Category name="logAll" description="All categories"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="60.0" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="pitch_ref" valueReference="0" description="Reference (set point) of the pitch angle" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="yaw_ref" valueReference="1" description="Reference (set point) of the yaw angle" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="pitch" valueReference="2" description="Measured pitch angle (connect to TRMS.pitch)" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="yaw" valueReference="3" description="Measured yaw angle (connect to TRMS.yaw)" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="Um" valueReference="4" description="Command of the pitch loop, clamped to [-u_max, u_max], computed at each fmi2DoStep from the inputs at its start and held until the next (connect to TRMS.Um)" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="Ut" valueReference="5" description="Command of the yaw loop, clamped to [-u_max, u_max], computed at each fmi2DoStep from the inputs at its start and held until the next (connect to TRMS.Ut)" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.Kp" valueReference="6" description="Proportional gain (bond-graph paper Table 2) of the pitch loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/rad" min="0.0" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.Ki" valueReference="7" description="Integral gain (bond-graph paper Table 2) of the pitch loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/rad.s" min="0.0" start="8.0"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.Kd" valueReference="8" description="Derivative gain (bond-graph paper Table 2) of the pitch loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V.s/rad" min="0.0" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.Tf" valueReference="9" description="Time constant of the derivative&apos;s first-order filter (the bond-graph paper&apos;s C, Fig. 29), &gt; 0 of the pitch loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.Tt" valueReference="10" description="Anti-windup tracking time of the back-calculation, &gt; 0 (default sqrt(Kd/Ki)) of the pitch loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" start="1.118033988749895"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.u0" valueReference="11" description="Feed-forward added to the command before the clamp (the operating point&apos;s command) of the pitch loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.Kp" valueReference="12" description="Proportional gain (bond-graph paper Table 2) of the yaw loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/rad" min="0.0" start="4.0"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.Ki" valueReference="13" description="Integral gain (bond-graph paper Table 2) of the yaw loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/rad.s" min="0.0" start="3.0"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.Kd" valueReference="14" description="Derivative gain (bond-graph paper Table 2) of the yaw loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V.s/rad" min="0.0" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.Tf" valueReference="15" description="Time constant of the derivative&apos;s first-order filter (the bond-graph paper&apos;s C, Fig. 29), &gt; 0 of the yaw loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.Tt" valueReference="16" description="Anti-windup tracking time of the back-calculation, &gt; 0 (default sqrt(Kd/Ki)) of the yaw loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" start="1.2909944487358056"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.u0" valueReference="17" description="Feed-forward added to the command before the clamp (the operating point&apos;s command) of the yaw loop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u_max" valueReference="18" description="Command limit of both loops (the amplifiers&apos; range), &gt; 0" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" min="0.0" start="2.5"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.integral" valueReference="19" description="The integral term of the pitch loop (at the last sample)" causality="local" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="pitch.derivative" valueReference="20" description="The derivative term of the pitch loop (at the last sample)" causality="local" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.integral" valueReference="21" description="The integral term of the yaw loop (at the last sample)" causality="local" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="yaw.derivative" valueReference="22" description="The derivative term of the yaw loop (at the last sample)" causality="local" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
