/* The FMI 3 functions the model-exchange test FMUs (me3.c) do not implement: fmpy looks every
 * fmi3* symbol up when it loads a binary, and none of these is called in model exchange with
 * Float64 variables only. Each returns fmi3Error (3) or NULL. Deliberately compiled without
 * fmi3Functions.h: the arguments are ignored. */
#define STUB(name) int name(void) { return 3; }
#define STUB_NULL(name) void *name(void) { return 0; }
STUB_NULL(fmi3InstantiateCoSimulation)
STUB_NULL(fmi3InstantiateScheduledExecution)
STUB(fmi3GetFloat32) STUB(fmi3SetFloat32) STUB(fmi3GetInt8) STUB(fmi3SetInt8) STUB(fmi3GetUInt8) STUB(fmi3SetUInt8)
STUB(fmi3GetInt16) STUB(fmi3SetInt16) STUB(fmi3GetUInt16) STUB(fmi3SetUInt16) STUB(fmi3GetInt32) STUB(fmi3SetInt32)
STUB(fmi3GetUInt32) STUB(fmi3SetUInt32) STUB(fmi3GetInt64) STUB(fmi3SetInt64) STUB(fmi3GetUInt64) STUB(fmi3SetUInt64)
STUB(fmi3GetBoolean) STUB(fmi3SetBoolean) STUB(fmi3GetString) STUB(fmi3SetString) STUB(fmi3GetBinary) STUB(fmi3SetBinary)
STUB(fmi3GetClock) STUB(fmi3SetClock)
STUB(fmi3GetNumberOfVariableDependencies) STUB(fmi3GetVariableDependencies)
STUB(fmi3GetDirectionalDerivative) STUB(fmi3GetAdjointDerivative)
STUB(fmi3EnterConfigurationMode) STUB(fmi3ExitConfigurationMode)
STUB(fmi3GetIntervalDecimal) STUB(fmi3GetIntervalFraction) STUB(fmi3GetShiftDecimal) STUB(fmi3GetShiftFraction)
STUB(fmi3SetIntervalDecimal) STUB(fmi3SetIntervalFraction) STUB(fmi3SetShiftDecimal) STUB(fmi3SetShiftFraction)
STUB(fmi3EvaluateDiscreteStates) STUB(fmi3EnterStepMode) STUB(fmi3GetOutputDerivatives) STUB(fmi3DoStep)
STUB(fmi3ActivateModelPartition)
