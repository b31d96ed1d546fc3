<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Load" guid="{ee789d5e-263d-e1f2-8071-0a7cd99f473c}" description="Rotating inertia with a speed-dependent resisting torque (Coulomb, viscous, quadratic), torques in and speed out, for drivetrain co-simulations" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="Load" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="Load" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="N.m.s2/rad2">
      <BaseUnit kg="1" m="2" rad="-2"/>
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
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.0001"/>
  <ModelVariables>
    <ScalarVariable name="inertia" valueReference="1" description="moment of inertia" causality="parameter" variability="fixed">
      <Real unit="kg.m2" start="0.02" min="0.000000000001" max="1000000000000000000000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="coulombTorque" valueReference="2" description="constant resisting torque (Coulomb friction), smoothed over +-coulombSpeed" causality="parameter" variability="tunable">
      <Real unit="N.m" start="0" min="0" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="coulombSpeed" valueReference="3" description="speed over which the Coulomb torque builds up: coulombTorque*tanh(speed/coulombSpeed)" causality="parameter" variability="tunable">
      <Real unit="rad/s" start="1" min="0.000000001" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="viscousCoefficient" valueReference="4" description="resisting torque per unit speed" causality="parameter" variability="tunable">
      <Real unit="N.m.s/rad" start="0" min="0" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="quadraticCoefficient" valueReference="5" description="resisting torque per speed squared (fan, propeller): quadraticCoefficient*speed*|speed|" causality="parameter" variability="tunable">
      <Real unit="N.m.s2/rad2" start="0.0002844444444444444" min="0" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="stepSize" valueReference="6" description="RK4 sub-step (Co-Simulation; refused where RK4 would be unstable)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.00001" min="0.000000000001" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="driveTorque" valueReference="7" description="torque driving the inertia (e.g. from a shaft)" causality="input" variability="continuous">
      <Real unit="N.m" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="takeOffTorque" valueReference="8" description="torque taken off through a second flange (e.g. a shaft driven by this inertia); 0 for an end load" causality="input" variability="continuous">
      <Real unit="N.m" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="angle" valueReference="9" description="angle; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="speed" valueReference="10" description="speed; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad/s" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="resistingTorque" valueReference="11" description="R(speed)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="kineticEnergy" valueReference="12" description="inertia*speed^2/2" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="dissipatedEnergy" valueReference="13" description="energy dissipated by the resisting torque since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="inputWork" valueReference="14" description="work of driveTorque - takeOffTorque since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="der(angle)" valueReference="15" description="speed" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="9"/>
    </ScalarVariable>
    <ScalarVariable name="der(speed)" valueReference="16" description="(driveTorque - takeOffTorque - R(speed))/inertia" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="10"/>
    </ScalarVariable>
    <ScalarVariable name="der(dissipatedEnergy)" valueReference="17" description="R(speed)*speed" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="13"/>
    </ScalarVariable>
    <ScalarVariable name="der(inputWork)" valueReference="18" description="(driveTorque - takeOffTorque)*speed" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="14"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies="10" dependenciesKind="dependent"/>
      <Unknown index="12" dependencies="10" dependenciesKind="dependent"/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="15" dependencies="10" dependenciesKind="dependent"/>
      <Unknown index="16" dependencies="7 8 10" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="17" dependencies="10" dependenciesKind="dependent"/>
      <Unknown index="18" dependencies="7 8 10" dependenciesKind="dependent dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
