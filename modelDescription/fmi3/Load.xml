<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Load" instantiationToken="{5b495203-7a7b-a1c8-fedf-676737f9fadf}" description="Rotating inertia with a speed-dependent resisting torque (Coulomb, viscous, quadratic), torques in and speed out, for drivetrain co-simulations" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="Load" canGetAndSetFMUState="true" canSerializeFMUState="true" needsCompletedIntegratorStep="false" providesDirectionalDerivatives="false"/>
  <CoSimulation modelIdentifier="Load" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>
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
  <TypeDefinitions>
    <Float64Type name="MomentOfInertia" quantity="MomentOfInertia" unit="kg.m2"/>
    <Float64Type name="Torque" quantity="Torque" unit="N.m"/>
    <Float64Type name="RotationalDampingConstant" quantity="RotationalDampingConstant" unit="N.m.s/rad"/>
    <Float64Type name="QuadraticRotationalDamping" quantity="QuadraticRotationalDamping" unit="N.m.s2/rad2"/>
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
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.0001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous"/>
    <Float64 name="inertia" valueReference="1" description="moment of inertia" causality="parameter" variability="fixed" declaredType="MomentOfInertia" min="0.000000000001" max="1000000000000000000000000000000" start="0.02"/>
    <Float64 name="coulombTorque" valueReference="2" description="constant resisting torque (Coulomb friction), smoothed over +-coulombSpeed" causality="parameter" variability="tunable" declaredType="Torque" min="0" max="1000000000000" start="0"/>
    <Float64 name="coulombSpeed" valueReference="3" description="speed over which the Coulomb torque builds up: coulombTorque*tanh(speed/coulombSpeed)" causality="parameter" variability="tunable" declaredType="AngularVelocity" min="0.000000001" max="1000000000000" start="1"/>
    <Float64 name="viscousCoefficient" valueReference="4" description="resisting torque per unit speed" causality="parameter" variability="tunable" declaredType="RotationalDampingConstant" min="0" max="1000000000000" start="0"/>
    <Float64 name="quadraticCoefficient" valueReference="5" description="resisting torque per speed squared (fan, propeller): quadraticCoefficient*speed*|speed|" causality="parameter" variability="tunable" declaredType="QuadraticRotationalDamping" min="0" max="1000000000000" start="0.0002844444444444444"/>
    <Float64 name="stepSize" valueReference="6" description="RK4 sub-step (Co-Simulation; refused where RK4 would be unstable)" causality="parameter" variability="fixed" declaredType="Time" min="0.000000000001" max="1" start="0.00001"/>
    <Float64 name="driveTorque" valueReference="7" description="torque driving the inertia (e.g. from a shaft)" causality="input" variability="continuous" declaredType="Torque" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="takeOffTorque" valueReference="8" description="torque taken off through a second flange (e.g. a shaft driven by this inertia); 0 for an end load" causality="input" variability="continuous" declaredType="Torque" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="angle" valueReference="9" description="angle; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="Angle" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="speed" valueReference="10" description="speed; its start value is the initial condition" causality="output" variability="continuous" initial="exact" declaredType="AngularVelocity" min="-1000000000000" max="1000000000000" start="0"/>
    <Float64 name="resistingTorque" valueReference="11" description="R(speed)" causality="output" variability="continuous" initial="calculated" declaredType="Torque"/>
    <Float64 name="kineticEnergy" valueReference="12" description="inertia*speed^2/2" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="dissipatedEnergy" valueReference="13" description="energy dissipated by the resisting torque since the start" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="inputWork" valueReference="14" description="work of driveTorque - takeOffTorque since the start" causality="output" variability="continuous" initial="calculated" declaredType="Energy"/>
    <Float64 name="der(angle)" valueReference="15" description="speed" causality="local" variability="continuous" initial="calculated" declaredType="AngularVelocity" derivative="9"/>
    <Float64 name="der(speed)" valueReference="16" description="(driveTorque - takeOffTorque - R(speed))/inertia" causality="local" variability="continuous" initial="calculated" declaredType="AngularAcceleration" derivative="10"/>
    <Float64 name="der(dissipatedEnergy)" valueReference="17" description="R(speed)*speed" causality="local" variability="continuous" initial="calculated" declaredType="Power" derivative="13"/>
    <Float64 name="der(inputWork)" valueReference="18" description="(driveTorque - takeOffTorque)*speed" causality="local" variability="continuous" initial="calculated" declaredType="Power" derivative="14"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
    <Output valueReference="11" dependencies="10" dependenciesKind="dependent"/>
    <Output valueReference="12" dependencies="10" dependenciesKind="dependent"/>
    <Output valueReference="13" dependencies=""/>
    <Output valueReference="14" dependencies=""/>
    <ContinuousStateDerivative valueReference="15" dependencies="10" dependenciesKind="dependent"/>
    <ContinuousStateDerivative valueReference="16" dependencies="7 8 10" dependenciesKind="dependent dependent dependent"/>
    <ContinuousStateDerivative valueReference="17" dependencies="10" dependenciesKind="dependent"/>
    <ContinuousStateDerivative valueReference="18" dependencies="7 8 10" dependenciesKind="dependent dependent dependent"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="15"/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="17"/>
    <InitialUnknown valueReference="18"/>
  </ModelStructure>
</fmiModelDescription>
