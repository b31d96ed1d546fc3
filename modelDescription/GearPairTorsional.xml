<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="GearPairTorsional" guid="{0ab9173e-7166-15f1-9a78-4d75dde40b96}" description="Spur-gear pair as two torsional inertias with backlash, time-varying mesh stiffness following the pinion angle and static transmission error (Wang, Shan &amp; Chen 2022, eq. 1), SI units, torque in / speed out" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="2">
  <ModelExchange modelIdentifier="GearPairTorsional" needsExecutionTool="false" completedIntegratorStepNotNeeded="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="GearPairTorsional" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
    <ScalarVariable name="I1" valueReference="1" description="pinion moment of inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" start="0.002" min="0.000000000001" max="1000000000000000000000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="I2" valueReference="2" description="wheel moment of inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" start="0.008" min="0.000000000001" max="1000000000000000000000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="rb1" valueReference="3" description="pinion base radius" causality="parameter" variability="fixed">
      <Real unit="m" start="0.03" min="0.000001" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="rb2" valueReference="4" description="wheel base radius (gear ratio rb2/rb1)" causality="parameter" variability="fixed">
      <Real unit="m" start="0.06" min="0.000001" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="z1" valueReference="5" description="pinion teeth: the mesh phase is z1*theta1" causality="parameter" variability="fixed">
      <Integer start="20" min="1" max="10000"/>
    </ScalarVariable>
    <ScalarVariable name="km" valueReference="6" description="mean mesh stiffness" causality="parameter" variability="tunable">
      <Real unit="N/m" start="200000000" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="eps" valueReference="7" description="stiffness fluctuation: k = km*(1 + eps*cos(z1*theta1))" causality="parameter" variability="tunable">
      <Real start="0.1" min="0" max="0.999"/>
    </ScalarVariable>
    <ScalarVariable name="ch" valueReference="8" description="mesh damping coefficient (damping ratio xi = ch/(2*sqrt(km*m_e)), m_e of the paper's eq. 12)" causality="parameter" variability="tunable">
      <Real unit="N.s/m" start="1490.7" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="backlash" valueReference="9" description="total backlash 2b along the line of action" causality="parameter" variability="tunable">
      <Real unit="m" start="0.00001" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="ea" valueReference="10" description="static transmission error amplitude: e = ea*sin(z1*theta1 + phiE)" causality="parameter" variability="tunable">
      <Real unit="m" start="0.000003"/>
    </ScalarVariable>
    <ScalarVariable name="phiE" valueReference="11" description="static transmission error phase" causality="parameter" variability="fixed">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="stepSize" valueReference="12" description="RK4 sub-step (Co-Simulation); resolve the mesh natural period 2*pi*sqrt(m_e/km) with ~100 or more (unstable values are refused)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.000002" min="0.000000000001" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="locateContacts" valueReference="13" description="split RK4 sub-steps where the deflection crosses +-backlash/2 (4th order kept; Co-Simulation)" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="T1" valueReference="14" description="driving torque on the pinion" causality="input" variability="continuous">
      <Real unit="N.m" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="T2" valueReference="15" description="load torque on the wheel (resisting)" causality="input" variability="continuous">
      <Real unit="N.m" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="theta1" valueReference="16" description="pinion angle; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="omega1" valueReference="17" description="pinion speed; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad/s" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="theta2" valueReference="18" description="wheel angle; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="omega2" valueReference="19" description="wheel speed; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad/s" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="meshForce" valueReference="20" description="dynamic mesh force k*f(delta) + ch*delta'" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="dte" valueReference="21" description="dynamic transmission error rb1*theta1 - rb2*theta2 (paper eq. 8)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="meshDeflection" valueReference="22" description="delta = dte - e (paper eq. 9), the coordinate of eq. 17 times its displacement scale" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="contact" valueReference="23" description="+1 drive-side contact, 0 separated, -1 back-side contact" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="dissipatedEnergy" valueReference="24" description="energy dissipated by mesh damping since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="inputWork" valueReference="25" description="work of T1 minus work against T2 since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="kineticEnergy" valueReference="26" description="(I1*omega1^2 + I2*omega2^2)/2" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="elasticEnergy" valueReference="27" description="k*f(delta)^2/2" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="dteRate" valueReference="28" description="d(dte)/dt = rb1*omega1 - rb2*omega2 (a Model Exchange state)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="der(theta1)" valueReference="29" description="d(theta1)/dt" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="16"/>
    </ScalarVariable>
    <ScalarVariable name="der(omega1)" valueReference="30" description="d(omega1)/dt on the branch fixed since the last event" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="17"/>
    </ScalarVariable>
    <ScalarVariable name="der(dte)" valueReference="31" description="d(dte)/dt" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="21"/>
    </ScalarVariable>
    <ScalarVariable name="der(dteRate)" valueReference="32" description="d(dteRate)/dt on the branch fixed since the last event" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="28"/>
    </ScalarVariable>
    <ScalarVariable name="der(dissipatedEnergy)" valueReference="33" description="ch*delta'^2" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="24"/>
    </ScalarVariable>
    <ScalarVariable name="der(inputWork)" valueReference="34" description="T1*omega1 - T2*omega2" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="25"/>
    </ScalarVariable>
    <ScalarVariable name="gapDrive" valueReference="35" description="meshDeflection - backlash/2: the event indicator of drive-side contact (positive in contact)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="gapBack" valueReference="36" description="meshDeflection + backlash/2: the event indicator of back-side contact (negative in contact)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies="16 21" dependenciesKind="dependent dependent"/>
      <Unknown index="19" dependencies="17 28" dependenciesKind="dependent dependent"/>
      <Unknown index="20" dependencies="16 17 21 28" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies="16 21" dependenciesKind="dependent dependent"/>
      <Unknown index="23" dependencies="16 21" dependenciesKind="dependent dependent"/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies="17 28" dependenciesKind="dependent dependent"/>
      <Unknown index="27" dependencies="16 21" dependenciesKind="dependent dependent"/>
    </Outputs>
    <Derivatives>
      <Unknown index="29" dependencies="17" dependenciesKind="dependent"/>
      <Unknown index="30" dependencies="14 15 16 17 21 28" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="31" dependencies="28" dependenciesKind="dependent"/>
      <Unknown index="32" dependencies="14 15 16 17 21 28" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="33" dependencies="16 17 21 28" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="34" dependencies="14 15 17 28" dependenciesKind="dependent dependent dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
