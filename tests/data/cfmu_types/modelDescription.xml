<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Types" guid="{8c1f6c1e-4a0e-4c55-9b1e-2d7f3a9c6e13}"
  description="Every FMI 2.0 type, direct feedthrough, a time event and a termination request (test FMU, C)"
  generationTool="hand-written" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="types" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Colour"><Enumeration><Item name="red" value="1"/><Item name="green" value="2"/><Item name="blue" value="3"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="2" min="0" max="10"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="event_at" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Real start="0.55" unit="s"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="x" valueReference="5" causality="output" variability="continuous" initial="approx"><Real start="1" unit="m"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Integer start="3" min="0" max="5"/></ScalarVariable>
    <ScalarVariable name="i_in" valueReference="1" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="2" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="colour" valueReference="3" causality="output" variability="discrete" initial="calculated"><Enumeration declaredType="Colour"/></ScalarVariable>
    <ScalarVariable name="b_in" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="after_event" valueReference="1" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start="step"/></ScalarVariable>
    <ScalarVariable name="s_in" valueReference="1" causality="input" variability="discrete"><String start=""/></ScalarVariable>
    <ScalarVariable name="s_out" valueReference="2" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="1 4"/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="15" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="12"/>
      <Unknown index="15"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
