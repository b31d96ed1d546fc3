<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Clutch" instantiationToken="{d4c5e49f-dfe0-d1db-0982-17b5560707ac}" description="Friction clutch between two inertias with stick-slip, torques in and speeds out, for drivetrain co-simulations" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="Clutch" canGetAndSetFMUState="true" canSerializeFMUState="true" needsCompletedIntegratorStep="true" providesDirectionalDerivatives="false"/>
  <CoSimulation modelIdentifier="Clutch" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="true" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="true"/>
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
  <TypeDefinitions>
    <Float64Type name="MomentOfInertia" quantity="MomentOfInertia" unit="kg.m2"/>
    <Float64Type name="Length" quantity="Length" unit="m"/>
    <Float64Type name="Force" quantity="Force" unit="N"/>
    <Float64Type name="Torque" quantity="Torque" unit="N.m"/>
    <Float64Type name="Energy" quantity="Energy" unit="J"/>
    <Float64Type name="Power" quantity="Power" unit="W"/>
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
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous"/>
    <Float64 name="J1" valueReference="1" description="inertia on the driving side" causality="parameter" variability="fixed" declaredType="MomentOfInertia" min="0.000000001" max="1000000" start="0.05"/>
    <Float64 name="J2" valueReference="2" description="inertia on the driven side" causality="parameter" variability="fixed" declaredType="MomentOfInertia" min="0.000000001" max="1000000" start="0.1"/>
    <Float64 name="radius" valueReference="3" description="effective friction radius" causality="parameter" variability="tunable" declaredType="Length" min="0" max="10" start="0.1"/>
    <Float64 name="muKinetic" valueReference="4" description="kinetic friction coefficient" causality="parameter" variability="tunable" min="0" max="10" start="0.3"/>
    <Float64 name="muStatic" valueReference="5" description="static friction coefficient (at least muKinetic)" causality="parameter" variability="tunable" min="0" max="10" start="0.35"/>
    <Float64 name="stepSize" valueReference="6" description="RK4 sub-step (Co-Simulation)" causality="parameter" variability="fixed" declaredType="Time" min="0.000000001" max="1" start="0.0001"/>
    <Float64 name="T1" valueReference="7" description="driving torque on inertia 1" causality="input" variability="continuous" declaredType="Torque" min="-1000000000" max="1000000000" start="0"/>
    <Float64 name="T2" valueReference="8" description="load torque resisting inertia 2" causality="input" variability="continuous" declaredType="Torque" min="-1000000000" max="1000000000" start="0"/>
    <Float64 name="normalForce" valueReference="9" description="clutch normal force" causality="input" variability="continuous" declaredType="Force" min="0" max="1000000000" start="0"/>
    <Float64 name="w1" valueReference="10" description="speed of inertia 1; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="AngularVelocity" min="-1000000000" max="1000000000" start="0"/>
    <Float64 name="w2" valueReference="11" description="speed of inertia 2; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="AngularVelocity" min="-1000000000" max="1000000000" start="0"/>
    <Float64 name="frictionTorque" valueReference="12" description="torque the clutch transmits from 1 to 2" causality="output" variability="continuous" initial="calculated" declaredType="Torque"/>
    <Int32 name="locked" valueReference="13" description="1 while stuck, else 0; the break-away follows the inputs" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="dissipatedEnergy" valueReference="14" description="energy dissipated by slip since the start" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="der(w1)" valueReference="15" description="dw1/dt in the mode fixed since the last event" causality="local" variability="continuous" initial="calculated" declaredType="AngularAcceleration" derivative="10"/>
    <Float64 name="der(w2)" valueReference="16" description="dw2/dt in the mode fixed since the last event" causality="local" variability="continuous" initial="calculated" declaredType="AngularAcceleration" derivative="11"/>
    <Float64 name="der(dissipatedEnergy)" valueReference="17" description="|Tf|*|w1 - w2| while slipping" causality="local" variability="continuous" initial="calculated" declaredType="Power" derivative="14"/>
    <Float64 name="slipSpeed" valueReference="18" description="w1 - w2: the event indicator of the lock" causality="local" variability="continuous" initial="calculated" declaredType="AngularVelocity"/>
    <Float64 name="marginForward" valueReference="19" description="muStatic*normalForce*radius - torque to stay stuck: break-away forward below 0" causality="local" variability="continuous" initial="calculated" declaredType="Torque"/>
    <Float64 name="marginBackward" valueReference="20" description="muStatic*normalForce*radius + torque to stay stuck: break-away backward below 0" causality="local" variability="continuous" initial="calculated" declaredType="Torque"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="10" dependencies=""/>
    <Output valueReference="11" dependencies=""/>
    <Output valueReference="12" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
    <Output valueReference="13" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
    <Output valueReference="14" dependencies=""/>
    <ContinuousStateDerivative valueReference="15" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
    <ContinuousStateDerivative valueReference="16" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
    <ContinuousStateDerivative valueReference="17" dependencies="7 8 9 10 11" dependenciesKind="dependent dependent dependent dependent dependent"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="15"/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="17"/>
    <EventIndicator valueReference="18"/>
    <EventIndicator valueReference="19"/>
    <EventIndicator valueReference="20"/>
  </ModelStructure>
</fmiModelDescription>
