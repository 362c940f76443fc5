<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="TRMS" instantiationToken="{dd2479aa-c2e0-af7c-48e5-6b68afe17acb}" description="Twin-rotor MIMO system (Feedback Instruments 33-220): bond-graph plant model with DC motors, rotors, beam, flat cable; stiff integrator inside" version="0.1.0" generationTool="trms 0.1.0" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="TRMS" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="true" providesAdjointDerivatives="true" providesPerElementDependencies="false" needsCompletedIntegratorStep="false" providesEvaluateDiscreteStates="false"/>
  <CoSimulation modelIdentifier="TRMS" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="true" providesAdjointDerivatives="true" providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesEvaluateDiscreteStates="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="1/V">
      <BaseUnit kg="-1" m="-2" s="3" A="1"/>
    </Unit>
    <Unit name="1/V2">
      <BaseUnit kg="-2" m="-4" s="6" A="2"/>
    </Unit>
    <Unit name="1/V3">
      <BaseUnit kg="-3" m="-6" s="9" A="3"/>
    </Unit>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="A/s">
      <BaseUnit s="-1" A="1"/>
    </Unit>
    <Unit name="H">
      <BaseUnit kg="1" m="2" s="-2" A="-2"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="N.m.s2/rad2">
      <BaseUnit kg="1" m="2" rad="-2"/>
    </Unit>
    <Unit name="N.m/A">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
    </Unit>
    <Unit name="N.m/rad2">
      <BaseUnit kg="1" m="2" s="-2" rad="-2"/>
    </Unit>
    <Unit name="N.m/rad3">
      <BaseUnit kg="1" m="2" s="-2" rad="-3"/>
    </Unit>
    <Unit name="N.m/rad4">
      <BaseUnit kg="1" m="2" s="-2" rad="-4"/>
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="N.s2/rad2">
      <BaseUnit kg="1" m="1" rad="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Life-cycle events: instantiation, initialization, reset, termination, effect switches, FMU-state save and restore"/>
    <Category name="logStatusWarning" description="Messages of calls that return fmi3Warning (always logged)"/>
    <Category name="logStatusError" description="Messages of calls that return fmi3Error (always logged)"/>
    <Category name="logAll" description="All categories"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="60.0" tolerance="1e-6" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" description="Simulation time" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="Um" valueReference="0" description="Command to the main motor&apos;s amplifier, V; outside [-2.5, 2.5] V it is clamped (fmi3Warning), as the amplifier saturates" causality="input" variability="continuous" unit="V" start="0.0"/>
    <Float64 name="Ut" valueReference="1" description="Command to the tail motor&apos;s amplifier, V; outside [-2.5, 2.5] V it is clamped (fmi3Warning), as the amplifier saturates" causality="input" variability="continuous" unit="V" start="0.0"/>
    <Float64 name="pitch" valueReference="2" description="Pitch theta: elevation of the main-rotor end of the beam above the horizontal (&gt; 0: main rotor up); a continuous state" causality="output" variability="continuous" initial="calculated" unit="rad" displayUnit="deg" nominal="1.0"/>
    <Float64 name="yaw" valueReference="3" description="Yaw psi: rotation of the beam about the vertical, counter-clockwise seen from above; a continuous state" causality="output" variability="continuous" initial="calculated" unit="rad" displayUnit="deg" nominal="1.0"/>
    <Float64 name="pitch_rate" valueReference="4" description="Pitch rate theta&apos;" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="yaw_rate" valueReference="5" description="Yaw rate psi&apos;" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="omega_main" valueReference="6" description="Main motor speed relative to the beam (the tachometer&apos;s)" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="omega_tail" valueReference="7" description="Tail motor speed relative to the beam (the tachometer&apos;s)" causality="output" variability="continuous" initial="calculated" unit="rad/s"/>
    <Float64 name="i_main" valueReference="8" description="Main armature current (depends directly on Um when armature_inductance is off)" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="i_tail" valueReference="9" description="Tail armature current (depends directly on Ut when armature_inductance is off)" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="thrust_main" valueReference="10" description="Main rotor thrust, along +z_b" causality="output" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="thrust_tail" valueReference="11" description="Tail rotor thrust (&gt; 0: positive yaw moment)" causality="output" variability="continuous" initial="calculated" unit="N"/>
    <Float64 name="stored_energy" valueReference="12" description="Stored energy H: kinetic, gravitational, cable and magnetic" causality="output" variability="continuous" initial="calculated" unit="J"/>
    <Float64 name="electrical_power" valueReference="13" description="Electrical power delivered by the amplifiers, Vm i_m + Vt i_t" causality="output" variability="continuous" initial="calculated" unit="W"/>
    <Float64 name="lm" valueReference="14" description="Distance from the pivot to the main rotor" causality="parameter" variability="fixed" initial="exact" unit="m" min="0.0" start="0.246"/>
    <Float64 name="lt" valueReference="15" description="Distance from the pivot to the tail rotor" causality="parameter" variability="fixed" initial="exact" unit="m" min="0.0" start="0.282"/>
    <Float64 name="lcb" valueReference="16" description="Distance from the pivot to the counterweight" causality="parameter" variability="fixed" initial="exact" unit="m" min="0.0" start="0.2182"/>
    <Float64 name="lb" valueReference="17" description="Offset of the support beam&apos;s centre of mass from the pivot, towards the tail" causality="parameter" variability="fixed" initial="exact" unit="m" start="0.018"/>
    <Float64 name="mm" valueReference="18" description="Mass of the main shield and motor" causality="parameter" variability="fixed" initial="exact" unit="kg" min="0.0" start="0.4199"/>
    <Float64 name="mmr" valueReference="19" description="Mass of the main rotor" causality="parameter" variability="fixed" initial="exact" unit="kg" min="0.0" start="0.0385"/>
    <Float64 name="mt" valueReference="20" description="Mass of the tail shield and motor" causality="parameter" variability="fixed" initial="exact" unit="kg" min="0.0" start="0.3358"/>
    <Float64 name="mtr" valueReference="21" description="Mass of the tail rotor" causality="parameter" variability="fixed" initial="exact" unit="kg" min="0.0" start="0.01426"/>
    <Float64 name="mcb" valueReference="22" description="Mass of the counterweight" causality="parameter" variability="fixed" initial="exact" unit="kg" min="0.0" start="0.0686"/>
    <Float64 name="mb" valueReference="23" description="Mass of the counterweight beam" causality="parameter" variability="fixed" initial="exact" unit="kg" min="0.0" start="0.01782"/>
    <Float64 name="Jbx" valueReference="24" description="Support beam inertia about x_b (own centre of mass)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="1.42e-6"/>
    <Float64 name="Jby" valueReference="25" description="Support beam inertia about y_b (own centre of mass; also sets its mass)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.0007066"/>
    <Float64 name="Jbz" valueReference="26" description="Support beam inertia about z_b (own centre of mass)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.0007066"/>
    <Float64 name="Jcx" valueReference="27" description="Counterweight inertia about x_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.000322"/>
    <Float64 name="Jcy" valueReference="28" description="Counterweight inertia about y_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.000322"/>
    <Float64 name="Jcz" valueReference="29" description="Counterweight inertia about z_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="3.51e-6"/>
    <Float64 name="Jmx" valueReference="30" description="Main shield and motor inertia about x_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.002679"/>
    <Float64 name="Jmy" valueReference="31" description="Main shield and motor inertia about y_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.002679"/>
    <Float64 name="Jmz" valueReference="32" description="Main shield and motor inertia about z_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.005226"/>
    <Float64 name="Jtx" valueReference="33" description="Tail shield and motor inertia about x_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.0006457"/>
    <Float64 name="Jty" valueReference="34" description="Tail shield and motor inertia about y_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.0001209"/>
    <Float64 name="Jtz" valueReference="35" description="Tail shield and motor inertia about z_b" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.0006457"/>
    <Float64 name="Jmrx" valueReference="36" description="Main rotor inertia about x_b (transverse)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="2.02e-6"/>
    <Float64 name="Jmry" valueReference="37" description="Main rotor inertia about y_b (transverse)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.000252"/>
    <Float64 name="Jmrz" valueReference="38" description="Main rotor spin inertia about z_b (the rotor port&apos;s J_m)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="0.000254"/>
    <Float64 name="Jtrx" valueReference="39" description="Tail rotor inertia about x_b (transverse)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="3.9e-7"/>
    <Float64 name="Jtry" valueReference="40" description="Tail rotor spin inertia about y_b (the rotor port&apos;s J_t)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="3.39e-5"/>
    <Float64 name="Jtrz" valueReference="41" description="Tail rotor inertia about z_b (transverse)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0.0" start="3.37e-5"/>
    <Float64 name="Cmtp" valueReference="42" description="Main rotor thrust coefficient, forward rotation" causality="parameter" variability="fixed" initial="exact" unit="N.s2/rad2" min="0.0" start="1.2e-5"/>
    <Float64 name="Cmtn" valueReference="43" description="Main rotor thrust coefficient, reverse rotation" causality="parameter" variability="fixed" initial="exact" unit="N.s2/rad2" min="0.0" start="6.8e-6"/>
    <Float64 name="Cttp" valueReference="44" description="Tail rotor thrust coefficient, forward rotation" causality="parameter" variability="fixed" initial="exact" unit="N.s2/rad2" min="0.0" start="4e-6"/>
    <Float64 name="Cttn" valueReference="45" description="Tail rotor thrust coefficient, reverse rotation" causality="parameter" variability="fixed" initial="exact" unit="N.s2/rad2" min="0.0" start="2.48e-6"/>
    <Float64 name="Cdm" valueReference="46" description="Main rotor aerodynamic drag coefficient" causality="parameter" variability="fixed" initial="exact" unit="N.m.s2/rad2" min="0.0" start="2.4e-7"/>
    <Float64 name="Cdt" valueReference="47" description="Tail rotor aerodynamic drag coefficient" causality="parameter" variability="fixed" initial="exact" unit="N.m.s2/rad2" min="0.0" start="1.08e-8"/>
    <Float64 name="Cmv" valueReference="48" description="Main rotor bearing viscous friction" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" min="0.0" start="3.8e-5"/>
    <Float64 name="Ctv" valueReference="49" description="Tail rotor bearing viscous friction" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" min="0.0" start="2e-5"/>
    <Float64 name="Ram" valueReference="50" description="Main motor armature resistance" causality="parameter" variability="fixed" initial="exact" unit="Ohm" min="0.0" start="8.0"/>
    <Float64 name="Rat" valueReference="51" description="Tail motor armature resistance" causality="parameter" variability="fixed" initial="exact" unit="Ohm" min="0.0" start="8.0"/>
    <Float64 name="Lam" valueReference="52" description="Main motor armature inductance" causality="parameter" variability="fixed" initial="exact" unit="H" min="0.0" start="0.00086"/>
    <Float64 name="Lat" valueReference="53" description="Tail motor armature inductance" causality="parameter" variability="fixed" initial="exact" unit="H" min="0.0" start="0.00086"/>
    <Float64 name="Kam" valueReference="54" description="Main motor torque (and back-EMF) constant" causality="parameter" variability="fixed" initial="exact" unit="N.m/A" min="0.0" start="0.0202"/>
    <Float64 name="Kat" valueReference="55" description="Tail motor torque (and back-EMF) constant" causality="parameter" variability="fixed" initial="exact" unit="N.m/A" min="0.0" start="0.0202"/>
    <Float64 name="r_theta" valueReference="56" description="Viscous damping of the beam in pitch" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" min="0.0" start="0.0048"/>
    <Float64 name="r_psi" valueReference="57" description="Viscous damping of the beam in yaw" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" min="0.0" start="0.022"/>
    <Float64 name="K3" valueReference="58" description="Flat-cable stiffness coefficient of |psi|^3 (bond-graph paper eq. 10)" causality="parameter" variability="fixed" initial="exact" unit="N.m/rad4" start="0.0046"/>
    <Float64 name="K2" valueReference="59" description="Flat-cable stiffness coefficient of |psi|^2 (bond-graph paper eq. 10)" causality="parameter" variability="fixed" initial="exact" unit="N.m/rad3" start="-0.0016"/>
    <Float64 name="K1" valueReference="60" description="Flat-cable stiffness coefficient of |psi| (bond-graph paper eq. 10)" causality="parameter" variability="fixed" initial="exact" unit="N.m/rad2" start="-0.021"/>
    <Float64 name="K0" valueReference="61" description="Flat-cable stiffness at psi = 0 (bond-graph paper eq. 10)" causality="parameter" variability="fixed" initial="exact" unit="N.m/rad" start="0.032"/>
    <Float64 name="a1" valueReference="62" description="Main interface gain, coefficient of U" causality="parameter" variability="fixed" initial="exact" unit="1" start="6.5"/>
    <Float64 name="a2" valueReference="63" description="Main interface gain, coefficient of U^2" causality="parameter" variability="fixed" initial="exact" unit="1/V" start="0.3928"/>
    <Float64 name="a3" valueReference="64" description="Main interface gain, coefficient of U^3" causality="parameter" variability="fixed" initial="exact" unit="1/V2" start="-0.072"/>
    <Float64 name="a4" valueReference="65" description="Main interface gain, coefficient of U^4" causality="parameter" variability="fixed" initial="exact" unit="1/V3" start="0.0"/>
    <Float64 name="b1" valueReference="66" description="Tail interface gain, coefficient of U" causality="parameter" variability="fixed" initial="exact" unit="1" start="5.3"/>
    <Float64 name="b2" valueReference="67" description="Tail interface gain, coefficient of U^2" causality="parameter" variability="fixed" initial="exact" unit="1/V" start="0.0344"/>
    <Float64 name="b3" valueReference="68" description="Tail interface gain, coefficient of U^3" causality="parameter" variability="fixed" initial="exact" unit="1/V2" start="-0.0483"/>
    <Float64 name="b4" valueReference="69" description="Tail interface gain, coefficient of U^4" causality="parameter" variability="fixed" initial="exact" unit="1/V3" start="0.0"/>
    <Float64 name="Fc_yaw" valueReference="70" description="Coulomb (dry) friction torque at the yaw bearing" causality="parameter" variability="fixed" initial="exact" unit="N.m" min="0.0" start="0.004"/>
    <Float64 name="Fc_pitch" valueReference="71" description="Coulomb (dry) friction torque at the pitch bearing" causality="parameter" variability="fixed" initial="exact" unit="N.m" min="0.0" start="0.002"/>
    <Float64 name="w_c" valueReference="72" description="Rate scale of the smoothed Coulomb friction tanh(rate/w_c)" causality="parameter" variability="fixed" initial="exact" unit="rad/s" min="0.0" start="0.01"/>
    <Float64 name="g" valueReference="73" description="Gravitational acceleration" causality="parameter" variability="fixed" initial="exact" unit="m/s2" min="0.0" start="9.81"/>
    <Boolean name="reaction_torque.enabled" valueReference="74" description="Switch of the effect &apos;DC-motor reaction torque and rotor gyroscopics (rotor-beam 0-junctions)&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="cable_stiffness.enabled" valueReference="75" description="Switch of the effect &apos;flat-cable restoring torque on yaw&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="pitch_damping.enabled" valueReference="76" description="Switch of the effect &apos;viscous damping of the beam in pitch&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="yaw_damping.enabled" valueReference="77" description="Switch of the effect &apos;viscous damping of the beam in yaw&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="rotor_drag.enabled" valueReference="78" description="Switch of the effect &apos;aerodynamic drag torque of the rotors&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="thrust_asymmetry.enabled" valueReference="79" description="Switch of the effect &apos;weaker thrust in reverse rotation&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="interface_nonlinearity.enabled" valueReference="80" description="Switch of the effect &apos;nonlinear amplifier gain&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="armature_inductance.enabled" valueReference="81" description="Switch of the effect &apos;motor armature inductance&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="true"/>
    <Boolean name="yaw_coulomb_friction.enabled" valueReference="82" description="Switch of the effect &apos;dry friction at the yaw bearing&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="false"/>
    <Boolean name="pitch_coulomb_friction.enabled" valueReference="83" description="Switch of the effect &apos;dry friction at the pitch bearing&apos; (docs/model.md section 6); tunable" causality="parameter" variability="tunable" initial="exact" start="false"/>
    <Float64 name="tolerance" valueReference="84" description="Relative tolerance of the stiff integrator (a tolerance given to fmi3EnterInitializationMode replaces it)" causality="parameter" variability="fixed" initial="exact" min="1e-12" max="0.01" start="1e-6"/>
    <Boolean name="start_at_rest" valueReference="85" description="Start at the computed rest state (pitch = rest_pitch, yaw = 0, all at rest); false: start at initial_pitch, initial_yaw" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Float64 name="initial_pitch" valueReference="86" description="Initial pitch when start_at_rest is false (beam, rotors and currents at rest)" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" start="0.0"/>
    <Float64 name="initial_yaw" valueReference="87" description="Initial yaw when start_at_rest is false (beam, rotors and currents at rest)" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" start="0.0"/>
    <Float64 name="rest_pitch" valueReference="88" description="Computed rest pitch at zero input, atan2(-G1, G2)" causality="calculatedParameter" variability="fixed" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="p_theta" valueReference="89" description="Pitch momentum p_theta (the beam&apos;s I-field, docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="N.m.s" nominal="0.01"/>
    <Float64 name="p_psi" valueReference="90" description="Yaw momentum p_psi" causality="local" variability="continuous" initial="calculated" unit="N.m.s" nominal="0.01"/>
    <Float64 name="h_m" valueReference="91" description="Main rotor spin momentum h_m = J_m w_m" causality="local" variability="continuous" initial="calculated" unit="N.m.s" nominal="0.04"/>
    <Float64 name="h_t" valueReference="92" description="Tail rotor spin momentum h_t = J_t w_t" causality="local" variability="continuous" initial="calculated" unit="N.m.s" nominal="0.006"/>
    <Float64 name="i_m" valueReference="93" description="Main armature current state (frozen, with derivative 0, when armature_inductance is off: i_main is then quasi-static)" causality="local" variability="continuous" initial="calculated" unit="A" nominal="1.0"/>
    <Float64 name="i_t" valueReference="94" description="Tail armature current state (frozen, with derivative 0, when armature_inductance is off: i_tail is then quasi-static)" causality="local" variability="continuous" initial="calculated" unit="A" nominal="1.0"/>
    <Float64 name="der(pitch)" valueReference="95" description="Time derivative of pitch (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="rad/s" derivative="2"/>
    <Float64 name="der(yaw)" valueReference="96" description="Time derivative of yaw (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="rad/s" derivative="3"/>
    <Float64 name="der(p_theta)" valueReference="97" description="Time derivative of p_theta (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="N.m" derivative="89"/>
    <Float64 name="der(p_psi)" valueReference="98" description="Time derivative of p_psi (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="N.m" derivative="90"/>
    <Float64 name="der(h_m)" valueReference="99" description="Time derivative of h_m (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="N.m" derivative="91"/>
    <Float64 name="der(h_t)" valueReference="100" description="Time derivative of h_t (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="N.m" derivative="92"/>
    <Float64 name="der(i_m)" valueReference="101" description="Time derivative of i_m (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="A/s" derivative="93"/>
    <Float64 name="der(i_t)" valueReference="102" description="Time derivative of i_t (docs/model.md section 4)" causality="local" variability="continuous" initial="calculated" unit="A/s" derivative="94"/>
    <Float64 name="roll" valueReference="103" description="Roll of the beam about its long axis (the roll-lock pad&apos;s deflection, bond-graph paper Fig. 12); model = full only, 0 in the reduced model (its pivot forbids roll exactly)" causality="output" variability="continuous" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="pivot_deflection_x" valueReference="104" description="Deflection of the pivot pad along the inertial x axis (bond-graph paper Fig. 13, Cp of docs/model.md section 7); model = full only, 0 in the reduced model (rigid pivot)" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="pivot_deflection_y" valueReference="105" description="Deflection of the pivot pad along the inertial y axis; model = full only, 0 in the reduced model" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="pivot_deflection_z" valueReference="106" description="Deflection of the pivot pad along the inertial z axis (negative: the column carries the TRMS&apos;s weight); model = full only, 0 in the reduced model" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <String name="model" valueReference="107" description="Which plant runs: &apos;reduced&apos; (the 8-state model of docs/model.md, default) or &apos;full&apos; (the bond-graph paper&apos;s 61-state bond graph with pads; Co-Simulation only, refused in Model Exchange, whose 8 continuous states are fixed by this description). A structural parameter: set it after instantiation, directly or in Configuration Mode (between fmi3EnterConfigurationMode and fmi3ExitConfigurationMode), before fmi3EnterInitializationMode" causality="structuralParameter" variability="fixed" initial="exact">
      <Start value="reduced"/>
    </String>
    <Float64 name="Cp_translational" valueReference="108" description="Stiffness Cp of the translational pads (the pivot&apos;s, and those holding the counterweight and shields to the beam; bond-graph paper, docs/model.md section 7); model = full only" causality="parameter" variability="fixed" initial="exact" unit="N/m" min="0.0" start="100000.0"/>
    <Float64 name="Rp_translational" valueReference="109" description="Damping Rp of the translational pads; model = full only" causality="parameter" variability="fixed" initial="exact" unit="N.s/m" min="0.0" start="1.0"/>
    <Float64 name="Cp_rotational" valueReference="110" description="Stiffness Cp of the rotational pads (the bodies&apos; on the beam, and the roll lock); model = full only" causality="parameter" variability="fixed" initial="exact" unit="N.m/rad" min="0.0" start="10.0"/>
    <Float64 name="Rp_rotational" valueReference="111" description="Damping Rp of the rotational pads; model = full only" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" min="0.0" start="0.01"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="2"/>
    <Output valueReference="3" dependencies="3"/>
    <Output valueReference="4" dependencies="89 92"/>
    <Output valueReference="5" dependencies="2 90 91"/>
    <Output valueReference="6" dependencies="2 90 91"/>
    <Output valueReference="7" dependencies="89 92"/>
    <Output valueReference="8" dependencies="0 2 90 91 93"/>
    <Output valueReference="9" dependencies="1 89 92 94"/>
    <Output valueReference="10" dependencies="91"/>
    <Output valueReference="11" dependencies="92"/>
    <Output valueReference="12" dependencies="2 3 89 90 91 92 93 94"/>
    <Output valueReference="13" dependencies="0 1 2 89 90 91 92 93 94"/>
    <Output valueReference="103" dependencies=""/>
    <Output valueReference="104" dependencies=""/>
    <Output valueReference="105" dependencies=""/>
    <Output valueReference="106" dependencies=""/>
    <ContinuousStateDerivative valueReference="95" dependencies="89 92"/>
    <ContinuousStateDerivative valueReference="96" dependencies="2 90 91"/>
    <ContinuousStateDerivative valueReference="97" dependencies="2 89 90 91 92"/>
    <ContinuousStateDerivative valueReference="98" dependencies="2 3 90 91 92"/>
    <ContinuousStateDerivative valueReference="99" dependencies="0 2 90 91 93"/>
    <ContinuousStateDerivative valueReference="100" dependencies="1 89 92 94"/>
    <ContinuousStateDerivative valueReference="101" dependencies="0 2 90 91 93"/>
    <ContinuousStateDerivative valueReference="102" dependencies="1 89 92 94"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="88"/>
    <InitialUnknown valueReference="89"/>
    <InitialUnknown valueReference="90"/>
    <InitialUnknown valueReference="91"/>
    <InitialUnknown valueReference="92"/>
    <InitialUnknown valueReference="93"/>
    <InitialUnknown valueReference="94"/>
    <InitialUnknown valueReference="95"/>
    <InitialUnknown valueReference="96"/>
    <InitialUnknown valueReference="97"/>
    <InitialUnknown valueReference="98"/>
    <InitialUnknown valueReference="99"/>
    <InitialUnknown valueReference="100"/>
    <InitialUnknown valueReference="101"/>
    <InitialUnknown valueReference="102"/>
    <InitialUnknown valueReference="103"/>
    <InitialUnknown valueReference="104"/>
    <InitialUnknown valueReference="105"/>
    <InitialUnknown valueReference="106"/>
  </ModelStructure>
</fmiModelDescription>
