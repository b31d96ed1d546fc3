<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="GearPairTorsional" instantiationToken="{1e56eb50-5d15-c96c-ac65-932025dd395e}" description="Spur-gear pair as two torsional inertias with backlash, time-varying mesh stiffness following the pinion angle and static transmission error (Wang, Shan &amp; Chen 2022, eq. 1), SI units, torque in / speed out" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="GearPairTorsional" canGetAndSetFMUState="true" canSerializeFMUState="true" needsCompletedIntegratorStep="true" providesDirectionalDerivatives="false"/>
  <CoSimulation modelIdentifier="GearPairTorsional" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="true" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="true"/>
  <UnitDefinitions>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="MomentOfInertia" quantity="MomentOfInertia" unit="kg.m2"/>
    <Float64Type name="Length" quantity="Length" unit="m"/>
    <Float64Type name="Velocity" quantity="Velocity" unit="m/s"/>
    <Float64Type name="Acceleration" quantity="Acceleration" unit="m/s2"/>
    <Float64Type name="TranslationalStiffness" quantity="TranslationalStiffness" unit="N/m"/>
    <Float64Type name="TranslationalDampingConstant" quantity="TranslationalDampingConstant" unit="N.s/m"/>
    <Float64Type name="Force" quantity="Force" unit="N"/>
    <Float64Type name="Torque" quantity="Torque" unit="N.m"/>
    <Float64Type name="Energy" quantity="Energy" unit="J"/>
    <Float64Type name="Power" quantity="Power" unit="W"/>
    <Float64Type name="Angle" quantity="Angle" unit="rad"/>
    <Float64Type name="AngularVelocity" quantity="AngularVelocity" unit="rad/s"/>
    <Float64Type name="AngularAcceleration" quantity="AngularAcceleration" unit="rad/s2"/>
    <Float64Type name="Time" quantity="Time" unit="s"/>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Model Exchange events and Co-Simulation early returns: contact changes, renormalisations"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusDiscard" description="discarded calls"/>
    <Category name="logStatusError" description="errors (always logged)"/>
    <Category name="logStatusFatal" description="fatal errors (always logged)"/>
    <Category name="logCalls" description="the name of every FMI function called"/>
    <Category name="logAll" description="all of the above"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="0.0001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous"/>
    <Float64 name="I1" valueReference="1" description="pinion moment of inertia" causality="parameter" variability="fixed" declaredType="MomentOfInertia" min="0.000000000001" max="1000000000000000000000000000000" start="0.002"/>
    <Float64 name="I2" valueReference="2" description="wheel moment of inertia" causality="parameter" variability="fixed" declaredType="MomentOfInertia" min="0.000000000001" max="1000000000000000000000000000000" start="0.008"/>
    <Float64 name="rb1" valueReference="3" description="pinion base radius" causality="parameter" variability="fixed" declaredType="Length" min="0.000001" max="100" start="0.03"/>
    <Float64 name="rb2" valueReference="4" description="wheel base radius (gear ratio rb2/rb1)" causality="parameter" variability="fixed" declaredType="Length" min="0.000001" max="100" start="0.06"/>
    <Int32 name="z1" valueReference="5" description="pinion teeth: the mesh phase is z1*theta1" causality="parameter" variability="fixed" min="1" max="10000" start="20"/>
    <Float64 name="km" valueReference="6" description="mean mesh stiffness" causality="parameter" variability="tunable" declaredType="TranslationalStiffness" min="0" start="200000000"/>
    <Float64 name="eps" valueReference="7" description="stiffness fluctuation: k = km*(1 + eps*cos(z1*theta1))" causality="parameter" variability="tunable" min="0" max="0.999" start="0.1"/>
    <Float64 name="ch" valueReference="8" description="mesh damping coefficient (damping ratio xi = ch/(2*sqrt(km*m_e)), m_e of the paper's eq. 12)" causality="parameter" variability="tunable" declaredType="TranslationalDampingConstant" min="0" start="1490.7"/>
    <Float64 name="backlash" valueReference="9" description="total backlash 2b along the line of action" causality="parameter" variability="tunable" declaredType="Length" min="0" start="0.00001"/>
    <Float64 name="ea" valueReference="10" description="static transmission error amplitude: e = ea*sin(z1*theta1 + phiE)" causality="parameter" variability="tunable" declaredType="Length" start="0.000003"/>
    <Float64 name="phiE" valueReference="11" description="static transmission error phase" causality="parameter" variability="fixed" declaredType="Angle" start="0"/>
    <Float64 name="stepSize" valueReference="12" description="RK4 sub-step (Co-Simulation); resolve the mesh natural period 2*pi*sqrt(m_e/km) with ~100 or more (unstable values are refused)" causality="parameter" variability="fixed" declaredType="Time" min="0.000000000001" max="1" start="0.000002"/>
    <Boolean name="locateContacts" valueReference="13" description="split RK4 sub-steps where the deflection crosses +-backlash/2 (4th order kept; Co-Simulation)" causality="parameter" variability="fixed" start="true"/>
    <Float64 name="T1" valueReference="14" description="driving torque on the pinion" causality="input" variability="continuous" declaredType="Torque" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="T2" valueReference="15" description="load torque on the wheel (resisting)" causality="input" variability="continuous" declaredType="Torque" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="theta1" valueReference="16" description="pinion angle; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="Angle" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="omega1" valueReference="17" description="pinion speed; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="AngularVelocity" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="theta2" valueReference="18" description="wheel angle; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="Angle" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="omega2" valueReference="19" description="wheel speed; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="AngularVelocity" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="meshForce" valueReference="20" description="dynamic mesh force k*f(delta) + ch*delta'" causality="output" variability="continuous" initial="calculated" declaredType="Force"/>
    <Float64 name="dte" valueReference="21" description="dynamic transmission error rb1*theta1 - rb2*theta2 (paper eq. 8)" causality="output" variability="continuous" initial="calculated" declaredType="Length"/>
    <Float64 name="meshDeflection" valueReference="22" description="delta = dte - e (paper eq. 9), the coordinate of eq. 17 times its displacement scale" causality="output" variability="continuous" initial="calculated" declaredType="Length"/>
    <Int32 name="contact" valueReference="23" description="+1 drive-side contact, 0 separated, -1 back-side contact" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="dissipatedEnergy" valueReference="24" description="energy dissipated by mesh damping since the start" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="inputWork" valueReference="25" description="work of T1 minus work against T2 since the start" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="kineticEnergy" valueReference="26" description="(I1*omega1^2 + I2*omega2^2)/2" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="elasticEnergy" valueReference="27" description="k*f(delta)^2/2" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="dteRate" valueReference="28" description="d(dte)/dt = rb1*omega1 - rb2*omega2 (a Model Exchange state)" causality="local" variability="continuous" initial="calculated" declaredType="Velocity"/>
    <Float64 name="der(theta1)" valueReference="29" description="d(theta1)/dt" causality="local" variability="continuous" initial="calculated" declaredType="AngularVelocity" derivative="16"/>
    <Float64 name="der(omega1)" valueReference="30" description="d(omega1)/dt on the branch fixed since the last event" causality="local" variability="continuous" initial="calculated" declaredType="AngularAcceleration" derivative="17"/>
    <Float64 name="der(dte)" valueReference="31" description="d(dte)/dt" causality="local" variability="continuous" initial="calculated" declaredType="Velocity" derivative="21"/>
    <Float64 name="der(dteRate)" valueReference="32" description="d(dteRate)/dt on the branch fixed since the last event" causality="local" variability="continuous" initial="calculated" declaredType="Acceleration" derivative="28"/>
    <Float64 name="der(dissipatedEnergy)" valueReference="33" description="ch*delta'^2" causality="local" variability="continuous" initial="calculated" declaredType="Power" derivative="24"/>
    <Float64 name="der(inputWork)" valueReference="34" description="T1*omega1 - T2*omega2" causality="local" variability="continuous" initial="calculated" declaredType="Power" derivative="25"/>
    <Float64 name="gapDrive" valueReference="35" description="meshDeflection - backlash/2: the event indicator of drive-side contact (positive in contact)" causality="local" variability="continuous" initial="calculated" declaredType="Length"/>
    <Float64 name="gapBack" valueReference="36" description="meshDeflection + backlash/2: the event indicator of back-side contact (negative in contact)" causality="local" variability="continuous" initial="calculated" declaredType="Length"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="16" dependencies=""/>
    <Output valueReference="17" dependencies=""/>
    <Output valueReference="18" dependencies="16 21" dependenciesKind="dependent dependent"/>
    <Output valueReference="19" dependencies="17 28" dependenciesKind="dependent dependent"/>
    <Output valueReference="20" dependencies="16 17 21 28" dependenciesKind="dependent dependent dependent dependent"/>
    <Output valueReference="21" dependencies=""/>
    <Output valueReference="22" dependencies="16 21" dependenciesKind="dependent dependent"/>
    <Output valueReference="23" dependencies="16 21" dependenciesKind="dependent dependent"/>
    <Output valueReference="24" dependencies=""/>
    <Output valueReference="25" dependencies=""/>
    <Output valueReference="26" dependencies="17 28" dependenciesKind="dependent dependent"/>
    <Output valueReference="27" dependencies="16 21" dependenciesKind="dependent dependent"/>
    <ContinuousStateDerivative valueReference="29" dependencies="17" dependenciesKind="dependent"/>
    <ContinuousStateDerivative valueReference="30" dependencies="14 15 16 17 21 28" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
    <ContinuousStateDerivative valueReference="31" dependencies="28" dependenciesKind="dependent"/>
    <ContinuousStateDerivative valueReference="32" dependencies="14 15 16 17 21 28" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
    <ContinuousStateDerivative valueReference="33" dependencies="16 17 21 28" dependenciesKind="dependent dependent dependent dependent"/>
    <ContinuousStateDerivative valueReference="34" dependencies="14 15 17 28" dependenciesKind="dependent dependent dependent dependent"/>
    <InitialUnknown valueReference="20"/>
    <InitialUnknown valueReference="21"/>
    <InitialUnknown valueReference="22"/>
    <InitialUnknown valueReference="23"/>
    <InitialUnknown valueReference="24"/>
    <InitialUnknown valueReference="25"/>
    <InitialUnknown valueReference="26"/>
    <InitialUnknown valueReference="27"/>
    <InitialUnknown valueReference="28"/>
    <InitialUnknown valueReference="29"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="33"/>
    <InitialUnknown valueReference="34"/>
    <EventIndicator valueReference="35"/>
    <EventIndicator valueReference="36"/>
  </ModelStructure>
</fmiModelDescription>
