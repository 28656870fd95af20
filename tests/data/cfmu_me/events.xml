<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Events" guid="{4b2a6e3c-9d5f-4c7a-8e1b-3f4a5b6c7d83}" numberOfEventIndicators="1"
  description="Time, step and chattering events, event iteration (ME test FMU)" generationTool="hand-written" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="events" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="r1" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="r2" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="-2"/></ScalarVariable>
    <ScalarVariable name="t_switch" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="0.3333333333333333"/></ScalarVariable>
    <ScalarVariable name="iterations" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="6" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="terminate_at_switch" valueReference="7" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="step_time" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="stepped" valueReference="9" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="chatter" valueReference="10" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="nan_time" valueReference="11" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="12" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="7"/>
      <Unknown index="10"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2"/>
    </Derivatives>
  </ModelStructure>
</fmiModelDescription>
