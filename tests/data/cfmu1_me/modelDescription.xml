<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Ball1" modelIdentifier="ball1" guid="{3f0a9c2e-7d41-4b6a-8e5f-1c2d3b4a5e61}"
  description="Bouncing ball written in C, FMI 1.0 model exchange (test FMU)" generationTool="hand-written"
  variableNamingConvention="flat" numberOfContinuousStates="2" numberOfEventIndicators="1">
  <DefaultExperiment startTime="0" stopTime="3" tolerance="1e-8"/>
  <ModelVariables>
    <ScalarVariable name="h" valueReference="0" causality="output"><Real start="1" fixed="true"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="1" causality="output"><Real start="0" fixed="true"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="2" variability="parameter" causality="internal"><Real start="9.81" fixed="true"/></ScalarVariable>
    <ScalarVariable name="e" valueReference="3" variability="parameter" causality="internal"><Real start="0.7" fixed="true"/></ScalarVariable>
    <ScalarVariable name="t_kick" valueReference="4" variability="parameter" causality="internal"><Real start="1e300" fixed="true"/></ScalarVariable>
    <ScalarVariable name="kick" valueReference="5" variability="parameter" causality="internal"><Real start="0" fixed="true"/></ScalarVariable>
    <ScalarVariable name="bounces" valueReference="0" variability="discrete" causality="output"><Integer/></ScalarVariable>
    <ScalarVariable name="stop_after" valueReference="1" variability="parameter" causality="internal"><Integer start="1000000" fixed="true"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>
