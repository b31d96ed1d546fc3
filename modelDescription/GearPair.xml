<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="GearPair" guid="{35e161a9-43da-430b-e41b-fda454a50a7a}" description="Spur-gear pair with backlash, time-varying mesh stiffness and transmission error (Wang, Shan &amp; Chen, Front. Phys. 10:838008, 2022, eq. 17), dimensionless, integrated with fixed-step RK4 sub-steps" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="2">
  <ModelExchange modelIdentifier="GearPair" needsExecutionTool="false" completedIntegratorStepNotNeeded="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="GearPair" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <LogCategories>
    <Category name="logEvents" description="Model Exchange events and Co-Simulation early returns: contact changes, renormalisations"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusDiscard" description="discarded calls"/>
    <Category name="logStatusError" description="errors (always logged)"/>
    <Category name="logStatusFatal" description="fatal errors (always logged)"/>
    <Category name="logCalls" description="the name of every FMI function called"/>
    <Category name="logAll" description="all of the above"/>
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
    <ScalarVariable name="stepsPerPeriod" valueReference="8" description="RK4 sub-steps per mesh period 2*pi/omega (Co-Simulation; refused where RK4 would be unstable)" causality="parameter" variability="fixed">
      <Integer start="200" min="1" max="100000"/>
    </ScalarVariable>
    <ScalarVariable name="lyapunovStart" valueReference="9" description="time from which the Lyapunov estimate accumulates (Co-Simulation: restarts at the next sub-step grid point when changed; Model Exchange: a time event, so a change after the estimate has started has no effect)" causality="parameter" variability="tunable">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="locateContacts" valueReference="10" description="split RK4 sub-steps at x = +-b, keeping 4th order; false = plain RK4 as in the paper (Co-Simulation)" causality="parameter" variability="fixed">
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
    <ScalarVariable name="a" valueReference="14" description="d2x/dt2 (with the true clearance function)" causality="output" variability="continuous" initial="calculated">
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
    <ScalarVariable name="der(x)" valueReference="18" description="dx/dt (Model Exchange state derivative)" causality="local" variability="continuous" initial="calculated">
      <Real derivative="12"/>
    </ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="19" description="dv/dt on the branch of f fixed since the last event (Model Exchange state derivative)" causality="local" variability="continuous" initial="calculated">
      <Real derivative="13"/>
    </ScalarVariable>
    <ScalarVariable name="tangentX" valueReference="20" description="x component of the tangent vector of the variational equation, renormalised by powers of two (a Model Exchange state)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="tangentV" valueReference="21" description="v component of the tangent vector of the variational equation, renormalised by powers of two (a Model Exchange state)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="der(tangentX)" valueReference="22" description="d(tangentX)/dt" causality="local" variability="continuous" initial="calculated">
      <Real derivative="20"/>
    </ScalarVariable>
    <ScalarVariable name="der(tangentV)" valueReference="23" description="d(tangentV)/dt" causality="local" variability="continuous" initial="calculated">
      <Real derivative="21"/>
    </ScalarVariable>
    <ScalarVariable name="stmXX" valueReference="24" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dx(end)/dx(start) (computed when first read; identity before a step and in Model Exchange)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="stmXV" valueReference="25" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dx(end)/dv(start)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="stmVX" valueReference="26" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dv(end)/dx(start)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="stmVV" valueReference="27" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dv(end)/dv(start)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="stmExponent" valueReference="28" description="the state-transition matrix of the last step is 2^stmExponent times (stmXX stmXV; stmVX stmVV): kept finite over long steps" causality="local" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="gapDrive" valueReference="29" description="x - b: the event indicator of drive-side contact (positive in contact)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="gapBack" valueReference="30" description="x + b: the event indicator of back-side contact (negative in contact)" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies="11 12 13" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="15" dependencies="12 13" dependenciesKind="dependent dependent"/>
      <Unknown index="16" dependencies="12" dependenciesKind="dependent"/>
      <Unknown index="17" dependencies="20 21" dependenciesKind="dependent dependent"/>
    </Outputs>
    <Derivatives>
      <Unknown index="18" dependencies="13" dependenciesKind="dependent"/>
      <Unknown index="19" dependencies="11 12 13" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="22" dependencies="21" dependenciesKind="dependent"/>
      <Unknown index="23" dependencies="20 21" dependenciesKind="dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
