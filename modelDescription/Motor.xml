<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Motor" guid="{5ca40b51-2f33-b8c8-c7b8-53f49ad9124a}" description="Drive motor with a linear torque-speed curve and a start-up ramp (speed in, torque out), for drivetrain co-simulations with GearPairTorsional" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="Motor" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="Motor" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
    <ScalarVariable name="stallTorque" valueReference="1" description="torque at zero speed after the ramp" causality="parameter" variability="tunable">
      <Real unit="N.m" start="80" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="noLoadSpeed" valueReference="2" description="speed at which the torque falls to zero" causality="parameter" variability="tunable">
      <Real unit="rad/s" start="1000" min="0.000000001" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="rampTime" valueReference="3" description="duration of the linear start-up ramp of the torque (0: no ramp)" causality="parameter" variability="tunable">
      <Real unit="s" start="0.01" min="0" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="speed" valueReference="4" description="shaft speed" causality="input" variability="continuous">
      <Real unit="rad/s" start="0" min="-1000000000000" max="1000000000000"/>
    </ScalarVariable>
    <ScalarVariable name="torque" valueReference="5" description="driving torque" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="4" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
