<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Shaft" guid="{24ce1ea3-a3b2-8dff-4b92-624b68c8c980}" description="Torsional shaft: a spring-damper between two flanges (speeds in, torque out), for drivetrain co-simulations with GearPairTorsional, Motor and Load" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="Shaft" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="Shaft" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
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
    <ScalarVariable name="stiffness" valueReference="1" description="torsional stiffness" causality="parameter" variability="tunable">
      <Real unit="N.m/rad" start="2000" min="0" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="damping" valueReference="2" description="torsional damping" causality="parameter" variability="tunable">
      <Real unit="N.m.s/rad" start="1" min="0" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="speedA" valueReference="3" description="speed of flange A (the driving side)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="speedB" valueReference="4" description="speed of flange B (the driven side)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="twist" valueReference="5" description="angle of flange A minus angle of flange B; its start value is the initial twist" causality="output" variability="continuous" initial="exact">
      <Real unit="rad" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="torque" valueReference="6" description="stiffness*twist + damping*(speedA - speedB): drives flange B, resists flange A" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="elasticEnergy" valueReference="7" description="stiffness*twist^2/2" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="dissipatedEnergy" valueReference="8" description="energy dissipated by the damping since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="der(twist)" valueReference="9" description="speedA - speedB" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="5"/>
    </ScalarVariable>
    <ScalarVariable name="der(dissipatedEnergy)" valueReference="10" description="damping*(speedA - speedB)^2" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="8"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies="3 4 5" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="7" dependencies="5" dependenciesKind="dependent"/>
      <Unknown index="8" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="9" dependencies="3 4" dependenciesKind="dependent dependent"/>
      <Unknown index="10" dependencies="3 4" dependenciesKind="dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
