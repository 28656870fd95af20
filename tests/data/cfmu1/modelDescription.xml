<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Lag1" modelIdentifier="lag1" guid="{8c2f6a1e-4b3d-4e7a-9f10-2d6c5b4a3e21}"
  description="First-order lag written in C, FMI 1.0 co-simulation (test FMU)" generationTool="hand-written"
  variableNamingConvention="structured" numberOfContinuousStates="0" numberOfEventIndicators="0">
  <UnitDefinitions>
    <BaseUnit unit="K"/>
    <BaseUnit unit="1/s"/>
    <BaseUnit unit="s"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" variability="parameter" causality="internal"><Real start="1" unit="1/s" fixed="true"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input"><Real start="0" unit="K"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="y0" valueReference="3" variability="parameter" causality="internal"><Real start="0" unit="K" fixed="true"/></ScalarVariable>
    <ScalarVariable name="fail_time" valueReference="4" variability="parameter" causality="internal"><Real start="1e300" unit="s" fixed="true"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="5" variability="parameter" causality="internal"><Real start="1e300" unit="s" fixed="true"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="0" variability="discrete" causality="output"><Integer/></ScalarVariable>
    <ScalarVariable name="above" valueReference="0" variability="discrete" causality="output"><Boolean/></ScalarVariable>
    <ScalarVariable name="gain" valueReference="1" variability="parameter" causality="internal"><Integer start="2" fixed="true"/></ScalarVariable>
    <ScalarVariable name="v[1]" valueReference="6" causality="output"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="v[2]" valueReference="7" causality="output"><Real unit="K"/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" variability="parameter" causality="internal"><String start="lag"/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true" canHandleEvents="true" canRejectSteps="false"
        canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
        canSignalEvents="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
