<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="GearPairEnsemble" instantiationToken="{27a87511-8ca2-18b2-5e33-cfca0585850e}" description="Many GearPair trajectories (parameter points and initial conditions) integrated together in one FMU: every GearPair variable an array over the lanes, the sub-step grid (omega, stepsPerPeriod) shared" author="the GearPair FMU project" version="0.1.0" generationTool="gearpair package-fmu 0.1.0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="GearPairEnsemble" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false"/>
  <LogCategories>
    <Category name="logEvents" description="Model Exchange events and Co-Simulation early returns: contact changes, renormalisations"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusDiscard" description="discarded calls"/>
    <Category name="logStatusError" description="errors (always logged)"/>
    <Category name="logStatusFatal" description="fatal errors (always logged)"/>
    <Category name="logCalls" description="the name of every FMI function called"/>
    <Category name="logAll" description="all of the above"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="628.3185307179587" stepSize="628.3185307179587"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous"/>
    <UInt64 name="lanes" valueReference="31" description="the number of lanes: parameter points integrated together, each an independent GearPair" causality="structuralParameter" variability="fixed" min="1" max="100000" start="64"/>
    <UInt64 name="poincareCapacity" valueReference="32" description="the most records (mesh-period ends, or samples with samplesPerPeriod &gt; 1) one step keeps per lane (the poincare* arrays)" causality="structuralParameter" variability="fixed" min="1" max="1000000" start="1000"/>
    <UInt64 name="samplesPerPeriod" valueReference="39" description="records per mesh period in the poincare* arrays: 1, the period ends (the Poincare section); m &gt; 1 (a divisor of stepsPerPeriod), every T/m, the last of them the period's end: a time history in one step" causality="structuralParameter" variability="fixed" min="1" max="100000" start="1"/>
    <Float64 name="xi" valueReference="1" description="mesh damping ratio xi" causality="parameter" variability="tunable" min="0" max="1000000" start="0.05">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="eps" valueReference="2" description="stiffness fluctuation eps = k_a/k_m (the stiffness 1 + eps*cos(omega*t) stays positive)" causality="parameter" variability="tunable" min="0" max="0.999" start="0.1">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="b" valueReference="3" description="half backlash b (dimensionless; total clearance 2b)" causality="parameter" variability="tunable" min="0" max="1000000" start="0.5">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="Fm" valueReference="4" description="mean load Fm" causality="parameter" variability="tunable" min="-1000000" max="1000000" start="0.1">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="Fh" valueReference="5" description="transmission-error excitation amplitude Fh" causality="parameter" variability="tunable" min="-1000000" max="1000000" start="0.3">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="omega" valueReference="6" description="mesh frequency ratio omega" causality="parameter" variability="fixed" min="0.000001" max="1000000" start="1"/>
    <Float64 name="phi" valueReference="7" description="transmission-error phase phi (rad)" causality="parameter" variability="fixed" min="-1000000" max="1000000" start="0">
      <Dimension valueReference="31"/>
    </Float64>
    <Int32 name="stepsPerPeriod" valueReference="8" description="RK4 sub-steps per mesh period 2*pi/omega (Co-Simulation; refused where RK4 would be unstable)" causality="parameter" variability="fixed" min="1" max="100000" start="200"/>
    <Float64 name="lyapunovStart" valueReference="9" description="time from which the Lyapunov estimate accumulates (Co-Simulation: restarts at the next sub-step grid point when changed; Model Exchange: a time event, so a change after the estimate has started has no effect)" causality="parameter" variability="tunable" start="0">
      <Dimension valueReference="31"/>
    </Float64>
    <Boolean name="locateContacts" valueReference="10" description="split RK4 sub-steps at x = +-b, keeping 4th order; false = plain RK4 as in the paper (Co-Simulation)" causality="parameter" variability="fixed" start="true">
      <Dimension valueReference="31"/>
    </Boolean>
    <Float64 name="Fext" valueReference="11" description="extra force added to the load (for coupling), held constant over a communication step" causality="input" variability="continuous" min="-1000000" max="1000000" start="0">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="x" valueReference="12" description="relative mesh displacement; its start value is the initial condition" causality="output" variability="continuous" initial="exact" min="-1000000" max="1000000" start="0">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="v" valueReference="13" description="dx/dt; its start value is the initial condition" causality="output" variability="continuous" initial="exact" min="-1000000" max="1000000" start="0">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="a" valueReference="14" description="d2x/dt2 (with the true clearance function)" causality="output" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="meshForce" valueReference="15" description="dynamic mesh force (1 + eps*cos(omega*t))*f(x) + 2*xi*v" causality="output" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Int32 name="contact" valueReference="16" description="+1 drive-side contact (x &gt; b), 0 separated, -1 back-side contact (x &lt; -b)" causality="output" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
    </Int32>
    <Float64 name="lyapunov" valueReference="17" description="running largest Lyapunov exponent per unit time since lyapunovStart (0 before)" causality="output" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="der(x)" valueReference="18" description="dx/dt (Model Exchange state derivative)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="der(v)" valueReference="19" description="dv/dt on the branch of f fixed since the last event (Model Exchange state derivative)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="tangentX" valueReference="20" description="x component of the tangent vector of the variational equation, renormalised by powers of two (a Model Exchange state)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="tangentV" valueReference="21" description="v component of the tangent vector of the variational equation, renormalised by powers of two (a Model Exchange state)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="der(tangentX)" valueReference="22" description="d(tangentX)/dt" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="der(tangentV)" valueReference="23" description="d(tangentV)/dt" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="stmXX" valueReference="24" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dx(end)/dx(start) (computed when first read; identity before a step and in Model Exchange)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="stmXV" valueReference="25" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dx(end)/dv(start)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="stmVX" valueReference="26" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dv(end)/dx(start)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="stmVV" valueReference="27" description="state-transition matrix of the last Co-Simulation step, times 2^-stmExponent: dv(end)/dv(start)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Int32 name="stmExponent" valueReference="28" description="the state-transition matrix of the last step is 2^stmExponent times (stmXX stmXV; stmVX stmVV): kept finite over long steps" causality="local" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
    </Int32>
    <Float64 name="gapDrive" valueReference="29" description="x - b: the event indicator of drive-side contact (positive in contact)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Float64 name="gapBack" valueReference="30" description="x + b: the event indicator of back-side contact (negative in contact)" causality="local" variability="continuous" initial="calculated">
      <Dimension valueReference="31"/>
    </Float64>
    <Boolean name="active" valueReference="33" description="false: the lane is not integrated (its state waits); true again: it goes on from there" causality="input" variability="discrete" start="true">
      <Dimension valueReference="31"/>
    </Boolean>
    <Int32 name="poincareCount" valueReference="34" description="how many records each lane's last step made (mesh-period ends t0 + k*T, or every T/samplesPerPeriod), at most poincareCapacity (then the arrays hold the last ones)" causality="output" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
    </Int32>
    <Float64 name="poincareTime" valueReference="35" description="the times of the records of each lane's last step, oldest first (0 past poincareCount)" causality="output" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
      <Dimension valueReference="32"/>
    </Float64>
    <Float64 name="poincareX" valueReference="36" description="x at those times: the Poincare section" causality="output" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
      <Dimension valueReference="32"/>
    </Float64>
    <Float64 name="poincareV" valueReference="37" description="v at those times" causality="output" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
      <Dimension valueReference="32"/>
    </Float64>
    <Float64 name="poincareLyapunovSum" valueReference="38" description="ln|delta(t)| - ln|delta(t0)| at those times (t0 the start of the lane's Lyapunov estimate; 0 before)" causality="output" variability="discrete" initial="calculated">
      <Dimension valueReference="31"/>
      <Dimension valueReference="32"/>
    </Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="12" dependencies=""/>
    <Output valueReference="13" dependencies=""/>
    <Output valueReference="14" dependencies=""/>
    <Output valueReference="15" dependencies=""/>
    <Output valueReference="16" dependencies=""/>
    <Output valueReference="17" dependencies=""/>
    <Output valueReference="34" dependencies=""/>
    <Output valueReference="35" dependencies=""/>
    <Output valueReference="36" dependencies=""/>
    <Output valueReference="37" dependencies=""/>
    <Output valueReference="38" dependencies=""/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="15"/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="17"/>
    <InitialUnknown valueReference="34"/>
    <InitialUnknown valueReference="35"/>
    <InitialUnknown valueReference="36"/>
    <InitialUnknown valueReference="37"/>
    <InitialUnknown valueReference="38"/>
  </ModelStructure>
</fmiModelDescription>
