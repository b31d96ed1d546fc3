<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Motor" instantiationToken="{d6729892-b4f2-5150-2052-87d881f72c73}" description="Drive motor with a linear torque-speed curve and a start-up ramp (speed in, torque out), for drivetrain co-simulations with GearPairTorsional" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="Motor" canGetAndSetFMUState="true" canSerializeFMUState="true" needsCompletedIntegratorStep="false" providesDirectionalDerivatives="false"/>
  <CoSimulation modelIdentifier="Motor" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>
  <UnitDefinitions>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Torque" quantity="Torque" unit="N.m"/>
    <Float64Type name="AngularVelocity" quantity="AngularVelocity" unit="rad/s"/>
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
    <Float64 name="stallTorque" valueReference="1" description="torque at zero speed after the ramp" causality="parameter" variability="tunable" declaredType="Torque" min="-1000000000000" max="1000000000000" start="80"/>
    <Float64 name="noLoadSpeed" valueReference="2" description="speed at which the torque falls to zero" causality="parameter" variability="tunable" declaredType="AngularVelocity" min="0.000000001" max="1000000000000" start="1000"/>
    <Float64 name="rampTime" valueReference="3" description="duration of the linear start-up ramp of the torque (0: no ramp)" causality="parameter" variability="tunable" declaredType="Time" min="0" max="1000000000000" start="0.01"/>
    <Float64 name="speed" valueReference="4" description="shaft speed" causality="input" variability="continuous" declaredType="AngularVelocity" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="torque" valueReference="5" description="driving torque" causality="output" variability="continuous" initial="calculated" declaredType="Torque"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="5" dependencies="4" dependenciesKind="dependent"/>
    <InitialUnknown valueReference="5"/>
  </ModelStructure>
</fmiModelDescription>
