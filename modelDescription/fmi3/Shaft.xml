<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Shaft" instantiationToken="{732b0b63-14ed-77c7-fe2b-9e8ba69d188b}" description="Torsional shaft: a spring-damper between two flanges (speeds in, torque out), for drivetrain co-simulations with GearPairTorsional, Motor and Load" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="Shaft" canGetAndSetFMUState="true" canSerializeFMUState="true" needsCompletedIntegratorStep="false" providesDirectionalDerivatives="false"/>
  <CoSimulation modelIdentifier="Shaft" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>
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
  <TypeDefinitions>
    <Float64Type name="Torque" quantity="Torque" unit="N.m"/>
    <Float64Type name="RotationalStiffness" quantity="RotationalStiffness" unit="N.m/rad"/>
    <Float64Type name="RotationalDampingConstant" quantity="RotationalDampingConstant" unit="N.m.s/rad"/>
    <Float64Type name="Energy" quantity="Energy" unit="J"/>
    <Float64Type name="Power" quantity="Power" unit="W"/>
    <Float64Type name="Angle" quantity="Angle" unit="rad"/>
    <Float64Type name="AngularVelocity" quantity="AngularVelocity" unit="rad/s"/>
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
    <Float64 name="stiffness" valueReference="1" description="torsional stiffness" causality="parameter" variability="tunable" declaredType="RotationalStiffness" min="0" max="1000000000000" start="2000"/>
    <Float64 name="damping" valueReference="2" description="torsional damping" causality="parameter" variability="tunable" declaredType="RotationalDampingConstant" min="0" max="1000000000000" start="1"/>
    <Float64 name="speedA" valueReference="3" description="speed of flange A (the driving side)" causality="input" variability="continuous" declaredType="AngularVelocity" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="speedB" valueReference="4" description="speed of flange B (the driven side)" causality="input" variability="continuous" declaredType="AngularVelocity" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="twist" valueReference="5" description="angle of flange A minus angle of flange B; its start value is the initial twist" causality="output" variability="continuous" initial="exact" declaredType="Angle" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="torque" valueReference="6" description="stiffness*twist + damping*(speedA - speedB): drives flange B, resists flange A" causality="output" variability="continuous" initial="calculated" declaredType="Torque"/>
    <Float64 name="elasticEnergy" valueReference="7" description="stiffness*twist^2/2" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="dissipatedEnergy" valueReference="8" description="energy dissipated by the damping since the start" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="der(twist)" valueReference="9" description="speedA - speedB" causality="local" variability="continuous" initial="calculated" declaredType="AngularVelocity" derivative="5"/>
    <Float64 name="der(dissipatedEnergy)" valueReference="10" description="damping*(speedA - speedB)^2" causality="local" variability="continuous" initial="calculated" declaredType="Power" derivative="8"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies="3 4 5" dependenciesKind="dependent dependent dependent"/>
    <Output valueReference="7" dependencies="5" dependenciesKind="dependent"/>
    <Output valueReference="8" dependencies=""/>
    <ContinuousStateDerivative valueReference="9" dependencies="3 4" dependenciesKind="dependent dependent"/>
    <ContinuousStateDerivative valueReference="10" dependencies="3 4" dependenciesKind="dependent dependent"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
  </ModelStructure>
</fmiModelDescription>
