<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Clutch" guid="{4fddb6d3-025c-a37c-5a83-65fb9c8990c2}" description="Friction clutch between two inertias with stick-slip, torques in and speeds out, for drivetrain co-simulations" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="3">
  <ModelExchange modelIdentifier="Clutch" needsExecutionTool="false" completedIntegratorStepNotNeeded="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="Clutch" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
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
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="J1" valueReference="1" description="inertia on the driving side" causality="parameter" variability="fixed">
      <Real unit="kg.m2" start="0.05" min="0.000000001" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="J2" valueReference="2" description="inertia on the driven side" causality="parameter" variability="fixed">
      <Real unit="kg.m2" start="0.1" min="0.000000001" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="radius" valueReference="3" description="effective friction radius" causality="parameter" variability="tunable">
      <Real unit="m" start="0.1" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="muKinetic" valueReference="4" description="kinetic friction coefficient" causality="parameter" variability="tunable">
      <Real start="0.3" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="muStatic" valueReference="5" description="static friction coefficient (at least muKinetic)" causality="parameter" variability="tunable">
      <Real start="0.35" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="stepSize" valueReference="6" description="RK4 sub-step (Co-Simulation)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.0001" min="0.000000001" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="T1" valueReference="7" description="driving torque on inertia 1" causality="input" variability="continuous">
      <Real unit="N.m" start="0" min="-1000000000" max="1000000000"/>
    </ScalarVariable>
    <ScalarVariable name="T2" valueReference="8" description="load torque resisting inertia 2" causality="input" variability="continuous">
      <Real unit="N.m" start="0" min="-1000000000" max="1000000000"/>
    </ScalarVariable>
    <ScalarVariable name="normalForce" valueReference="9" description="clutch normal force" causality="input" variability="continuous">
      <Real unit="N" start="0" min="0" max="1000000000"/>
    </ScalarVariable>
    <ScalarVariable name="w1" valueReference="10" description="speed of inertia 1; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad/s" start="0" min="-1000000000" max="1000000000"/>
    </ScalarVariable>
    <ScalarVariable name="w2" valueReference="11" description="speed of inertia 2; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real unit="rad/s" start="0" min="-1000000000" max="1000000000"/>
    </ScalarVariable>
    <ScalarVariable name="frictionTorque" valueReference="12" description="torque the clutch transmits from 1 to 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="locked" valueReference="13" description="1 while stuck, else 0; the break-away follows the inputs" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="dissipatedEnergy" valueReference="14" description="energy dissipated by slip since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="der(w1)" valueReference="15" description="dw1/dt in the mode fixed since the last event" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="10"/>
    </ScalarVariable>
    <ScalarVariable name="der(w2)" valueReference="16" description="dw2/dt in the mode fixed since the last event" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="11"/>
    </ScalarVariable>
    <ScalarVariable name="der(dissipatedEnergy)" valueReference="17" description="|Tf|*|w1 - w2| while slipping" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="14"/>
    </ScalarVariable>
    <ScalarVariable name="slipSpeed" valueReference="18" description="w1 - w2: the event indicator of the lock" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="marginForward" valueReference="19" description="muStatic*normalForce*radius - torque to stay stuck: break-away forward below 0" causality="local" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="marginBackward" valueReference="20" description="muStatic*normalForce*radius + torque to stay stuck: break-away backward below 0" causality="local" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="13" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="14" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="15" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="16" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="17" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
