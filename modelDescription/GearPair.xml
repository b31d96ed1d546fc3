<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="GearPair" guid="{25c34c3b-9934-57dd-e0bf-62bde32608ca}" description="Spur-gear pair with backlash, time-varying mesh stiffness and transmission error (Wang, Shan &amp; Chen, Front. Phys. 10:838008, 2022, eq. 17), dimensionless, integrated with fixed-step RK4 sub-steps" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="GearPair" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <LogCategories>
    <Category name="logStatusError" description="errors and fatal errors (always logged)"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logCalls" description="the name of every FMI function called"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="628.3185307179587" stepSize="6.283185307179586"/>
  <ModelVariables>
    <ScalarVariable name="xi" valueReference="1" description="mesh damping ratio xi" causality="parameter" variability="tunable">
      <Real start="0.05" min="0" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="eps" valueReference="2" description="stiffness fluctuation eps = k_a/k_m (the stiffness 1 + eps*cos(omega*t) stays positive)" causality="parameter" variability="tunable">
      <Real start="0.1" min="0" max="0.999"/>
    </ScalarVariable>
    <ScalarVariable name="b" valueReference="3" description="half backlash b (dimensionless; total clearance 2b)" causality="parameter" variability="tunable">
      <Real start="0.5" min="0" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="Fm" valueReference="4" description="mean load Fm" causality="parameter" variability="tunable">
      <Real start="0.1" min="-1000000" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="Fh" valueReference="5" description="transmission-error excitation amplitude Fh" causality="parameter" variability="tunable">
      <Real start="0.3" min="-1000000" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="omega" valueReference="6" description="mesh frequency ratio omega" causality="parameter" variability="fixed">
      <Real start="1" min="0.000001" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="phi" valueReference="7" description="transmission-error phase phi (rad)" causality="parameter" variability="fixed">
      <Real start="0" min="-1000000" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="stepsPerPeriod" valueReference="8" description="RK4 sub-steps per mesh period 2*pi/omega" causality="parameter" variability="fixed">
      <Integer start="200" min="1" max="100000"/>
    </ScalarVariable>
    <ScalarVariable name="lyapunovStart" valueReference="9" description="time from which the Lyapunov estimate accumulates (restarts at the next sub-step grid point when changed)" causality="parameter" variability="tunable">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="locateContacts" valueReference="10" description="split RK4 sub-steps at x = +-b, keeping 4th order; false = plain RK4 as in the paper" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="Fext" valueReference="11" description="extra force added to the load (for coupling), held constant over a communication step" causality="input" variability="continuous">
      <Real start="0" min="-1000000" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="12" description="relative mesh displacement; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real start="0" min="-1000000" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="13" description="dx/dt; its start value is the initial condition" causality="output" variability="continuous" initial="exact">
      <Real start="0" min="-1000000" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="a" valueReference="14" description="d2x/dt2" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="meshForce" valueReference="15" description="dynamic mesh force (1 + eps*cos(omega*t))*f(x) + 2*xi*v" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="contact" valueReference="16" description="+1 drive-side contact (x &gt; b), 0 separated, -1 back-side contact (x &lt; -b)" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="lyapunov" valueReference="17" description="running largest Lyapunov exponent per unit time since lyapunovStart (0 before)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies="11" dependenciesKind="constant"/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
