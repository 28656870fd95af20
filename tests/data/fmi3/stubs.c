/* The FMI 3 functions AllTypes3 (alltypes.c) does not implement: fmpy looks every fmi3*
 * symbol up when it loads a binary, and none of these is called in co-simulation without
 * event mode. Each returns fmi3Error (3) or NULL. Deliberately compiled without
 * fmi3Functions.h: the arguments are ignored. */
#define STUB(name) int name(void) { return 3; }
#define STUB_NULL(name) void *name(void) { return 0; }
STUB_NULL(fmi3InstantiateModelExchange)
STUB_NULL(fmi3InstantiateScheduledExecution)
STUB(fmi3EnterEventMode) STUB(fmi3GetClock) STUB(fmi3SetClock)
STUB(fmi3GetNumberOfVariableDependencies) STUB(fmi3GetVariableDependencies)
STUB(fmi3GetDirectionalDerivative) STUB(fmi3GetAdjointDerivative)
STUB(fmi3EnterConfigurationMode) STUB(fmi3ExitConfigurationMode)
STUB(fmi3GetIntervalDecimal) STUB(fmi3GetIntervalFraction) STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction)
STUB(fmi3SetIntervalDecimal) STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal) STUB(fmi3SetShiftFraction)
STUB(fmi3EvaluateDiscreteStates) STUB(fmi3UpdateDiscreteStates) STUB(fmi3EnterContinuousTimeMode)
STUB(fmi3CompletedIntegratorStep) STUB(fmi3SetTime) STUB(fmi3SetContinuousStates)
STUB(fmi3GetContinuousStateDerivatives) STUB(fmi3GetEventIndicators) STUB(fmi3GetContinuousStates)
STUB(fmi3GetNominalsOfContinuousStates) STUB(fmi3GetNumberOfEventIndicators) STUB(fmi3GetNumberOfContinuousStates)
STUB(fmi3EnterStepMode) STUB(fmi3GetOutputDerivatives) STUB(fmi3ActivateModelPartition)
