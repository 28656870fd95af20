<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Ball3" instantiationToken="{2f0e4c1a-7b3d-4a5e-8c9f-1d2e3f4a5b61}"
  description="Bouncing ball (FMI 3.0 ME test FMU)" generationTool="hand-written" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="ball3" canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01" tolerance="1e-6"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="0" causality="output" variability="continuous" initial="exact" start="1"/>
    <Float64 name="v" valueReference="1" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="0"/>
    <Float64 name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated" derivative="1"/>
    <Float64 name="g" valueReference="4" causality="parameter" variability="fixed" initial="exact" start="9.81"/>
    <Float64 name="e" valueReference="5" causality="parameter" variability="fixed" initial="exact" start="0.8"/>
    <Float64 name="h0" valueReference="6" causality="parameter" variability="fixed" initial="exact" start="1"/>
    <Float64 name="bounces" valueReference="7" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="t_bounce" valueReference="8" causality="output" variability="discrete" initial="calculated"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="3"/>
    <EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
