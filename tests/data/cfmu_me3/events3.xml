<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Events3" instantiationToken="{4b2a6e3c-9d5f-4c7a-8e1b-3f4a5b6c7d83}"
  description="Time, step and chattering events, event iteration (FMI 3.0 ME test FMU)" generationTool="hand-written" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="events3" canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="0" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated" derivative="0"/>
    <Float64 name="r1" valueReference="2" causality="parameter" variability="fixed" initial="exact" start="1"/>
    <Float64 name="r2" valueReference="3" causality="parameter" variability="fixed" initial="exact" start="-2"/>
    <Float64 name="t_switch" valueReference="4" causality="parameter" variability="fixed" initial="exact" start="0.3333333333333333"/>
    <Float64 name="iterations" valueReference="5" causality="parameter" variability="fixed" initial="exact" start="1"/>
    <Float64 name="k" valueReference="6" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="terminate_at_switch" valueReference="7" causality="parameter" variability="fixed" initial="exact" start="0"/>
    <Float64 name="step_time" valueReference="8" causality="parameter" variability="fixed" initial="exact" start="1e300"/>
    <Float64 name="stepped" valueReference="9" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="chatter" valueReference="10" causality="parameter" variability="fixed" initial="exact" start="0"/>
    <Float64 name="nan_time" valueReference="11" causality="parameter" variability="fixed" initial="exact" start="1e300"/>
    <Float64 name="x0" valueReference="12" causality="parameter" variability="fixed" initial="exact" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="6"/>
    <Output valueReference="9"/>
    <ContinuousStateDerivative valueReference="1"/>
    <EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
