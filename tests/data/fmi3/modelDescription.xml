<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="AllTypes3" instantiationToken="{a11e3c0d-7f3a-4b7e-9d2c-0c0ffee00003}"
  description="Every FMI 3 variable type with direct feedthrough, arrays, a state and a termination request (cosim tests)"
  generationTool="hooptruss-cosim tests (tests/data/fmi3/alltypes.c)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="AllTypes3" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m.s"><BaseUnit m="1" s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Color">
      <Item name="red" value="1"/>
      <Item name="green" value="2"/>
      <Item name="blue" value="3"/>
    </EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="k" valueReference="1" causality="parameter" variability="fixed" start="2" min="0" max="10" description="gain"/>
    <UInt64 name="n" valueReference="2" causality="structuralParameter" variability="fixed" start="3" description="size of u and y"/>
    <Float64 name="stop_after" valueReference="3" causality="parameter" variability="fixed" start="1e9" unit="s" description="request termination from this time on"/>
    <Float32 name="f32_in" valueReference="4" causality="input" start="0"/>
    <Float64 name="f64_in" valueReference="5" causality="input" start="0" unit="m"/>
    <Int8 name="i8_in" valueReference="6" causality="input" start="0"/>
    <UInt8 name="u8_in" valueReference="7" causality="input" start="0"/>
    <Int16 name="i16_in" valueReference="8" causality="input" start="0"/>
    <UInt16 name="u16_in" valueReference="9" causality="input" start="0"/>
    <Int32 name="i32_in" valueReference="10" causality="input" start="0" min="-100" max="100"/>
    <UInt32 name="u32_in" valueReference="11" causality="input" start="0"/>
    <Int64 name="i64_in" valueReference="12" causality="input" start="0"/>
    <UInt64 name="u64_in" valueReference="13" causality="input" start="0"/>
    <Boolean name="b_in" valueReference="14" causality="input" start="false"/>
    <Enumeration name="e_in" valueReference="15" declaredType="Color" causality="input" start="1"/>
    <String name="s_in" valueReference="16" causality="input"><Start value="abc"/></String>
    <Binary name="bin_in" valueReference="17" causality="input"><Start value="0102"/></Binary>
    <Float64 name="u" valueReference="18" causality="input" start="1 2 3" unit="m" description="array input"><Dimension valueReference="2"/></Float64>
    <Float64 name="A" valueReference="19" causality="parameter" variability="fixed" start="1 2 3 4 5 6" description="matrix"><Dimension start="2"/><Dimension start="3"/></Float64>
    <Float32 name="f32_out" valueReference="20" causality="output"/>
    <Float64 name="f64_out" valueReference="21" causality="output" unit="m"/>
    <Int8 name="i8_out" valueReference="22" causality="output"/>
    <UInt8 name="u8_out" valueReference="23" causality="output"/>
    <Int16 name="i16_out" valueReference="24" causality="output"/>
    <UInt16 name="u16_out" valueReference="25" causality="output"/>
    <Int32 name="i32_out" valueReference="26" causality="output"/>
    <UInt32 name="u32_out" valueReference="27" causality="output"/>
    <Int64 name="i64_out" valueReference="28" causality="output"/>
    <UInt64 name="u64_out" valueReference="29" causality="output"/>
    <Boolean name="b_out" valueReference="30" causality="output"/>
    <Enumeration name="e_out" valueReference="31" declaredType="Color" causality="output"/>
    <String name="s_out" valueReference="32" causality="output"/>
    <Binary name="bin_out" valueReference="33" causality="output"/>
    <Float64 name="y" valueReference="34" causality="output" unit="m" description="k u"><Dimension valueReference="2"/></Float64>
    <Float64 name="x" valueReference="35" causality="output" unit="m.s" description="integral of f64_in"/>
    <Int32 name="counter" valueReference="36" causality="output" description="steps taken"/>
    <Float64 name="Asum" valueReference="37" causality="output" description="sum of A"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="20" dependencies="4"/>
    <Output valueReference="21" dependencies="5"/>
    <Output valueReference="22" dependencies="6"/>
    <Output valueReference="23" dependencies="7"/>
    <Output valueReference="24" dependencies="8"/>
    <Output valueReference="25" dependencies="9"/>
    <Output valueReference="26" dependencies="10"/>
    <Output valueReference="27" dependencies="11"/>
    <Output valueReference="28" dependencies="12"/>
    <Output valueReference="29" dependencies="13"/>
    <Output valueReference="30" dependencies="14"/>
    <Output valueReference="31" dependencies="15"/>
    <Output valueReference="32" dependencies="16"/>
    <Output valueReference="33" dependencies="17"/>
    <Output valueReference="34" dependencies="18"/>
    <Output valueReference="35" dependencies=""/>
    <Output valueReference="36" dependencies=""/>
    <Output valueReference="37" dependencies=""/>
    <InitialUnknown valueReference="20" dependencies="4"/>
    <InitialUnknown valueReference="21" dependencies="5"/>
    <InitialUnknown valueReference="22" dependencies="6"/>
    <InitialUnknown valueReference="23" dependencies="7"/>
    <InitialUnknown valueReference="24" dependencies="8"/>
    <InitialUnknown valueReference="25" dependencies="9"/>
    <InitialUnknown valueReference="26" dependencies="10"/>
    <InitialUnknown valueReference="27" dependencies="11"/>
    <InitialUnknown valueReference="28" dependencies="12"/>
    <InitialUnknown valueReference="29" dependencies="13"/>
    <InitialUnknown valueReference="30" dependencies="14"/>
    <InitialUnknown valueReference="31" dependencies="15"/>
    <InitialUnknown valueReference="32" dependencies="16"/>
    <InitialUnknown valueReference="33" dependencies="17"/>
    <InitialUnknown valueReference="34" dependencies="18"/>
    <InitialUnknown valueReference="35" dependencies=""/>
    <InitialUnknown valueReference="36" dependencies=""/>
    <InitialUnknown valueReference="37" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
