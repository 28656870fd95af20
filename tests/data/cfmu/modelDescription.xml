<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Lag" guid="{5b0d0c3e-2f7a-4f1c-9d2e-3a1b7c9e0f11}"
  description="First-order lag written in C (test FMU)" generationTool="hand-written" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="lag" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="K"><BaseUnit K="1"/></Unit>
    <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="1" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0" unit="K"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="fail_time" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="nan_time" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="T_degC" valueReference="5" causality="input" variability="continuous"><Real start="0" unit="degC"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="6" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="v[1]" valueReference="7" causality="output" variability="continuous" initial="calculated"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="v[2]" valueReference="8" causality="output" variability="continuous" initial="calculated"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="y0" valueReference="9" causality="parameter" variability="fixed" initial="exact"><Real start="0" unit="K"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="10"/>
      <Unknown index="8" dependencies="10"/>
      <Unknown index="9" dependencies="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
