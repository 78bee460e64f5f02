/* FMI 3 functions of the tfcosim FMU launcher (included by fmu_launcher.c when
 * compiled with -DTFCOSIM_FMI3): every fmi3* function forwarded unchanged. */
/* ---------------------------------------------------------------- FMI 3 functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

static void log_load_error(fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
    char msg[ERR_LEN + 64];
    snprintf(msg, sizeof msg, "tfcosim FMU launcher: %s", load_error);
    if (log) log(env, fmi3Fatal, "logStatusFatal", msg);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
    if (!ensure_loaded()) {
        log_load_error(env, log);
        return NULL;
    }
    return real.fmi3InstantiateModelExchange(instanceName, token, resources, visible, loggingOn, env, log);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update)
{
    if (!ensure_loaded()) {
        log_load_error(env, log);
        return NULL;
    }
    return real.fmi3InstantiateCoSimulation(instanceName, token, resources, visible, loggingOn, eventModeUsed,
                                            earlyReturnAllowed, requiredIntermediateVariables,
                                            nRequiredIntermediateVariables, env, log, update);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String token,
                                               fmi3String resources, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock)
{
    if (!ensure_loaded()) {
        log_load_error(env, log);
        return NULL;
    }
    return real.fmi3InstantiateScheduledExecution(instanceName, token, resources, visible, loggingOn, env, log,
                                                  clockUpdate, lock, unlock);
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (ensure_loaded()) real.fmi3FreeInstance(instance);
}

#define FORWARD(name, params, args) \
    fmi3Status name params { return ensure_loaded() ? real.name args : fmi3Fatal; }

FORWARD(fmi3SetDebugLogging, (fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]),
        (instance, loggingOn, nCategories, categories))
FORWARD(fmi3EnterInitializationMode, (fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime),
        (instance, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
FORWARD(fmi3ExitInitializationMode, (fmi3Instance instance),
        (instance))
FORWARD(fmi3EnterEventMode, (fmi3Instance instance),
        (instance))
FORWARD(fmi3Terminate, (fmi3Instance instance),
        (instance))
FORWARD(fmi3Reset, (fmi3Instance instance),
        (instance))
FORWARD(fmi3GetFloat32, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float32 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetFloat64, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetInt8, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int8 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetUInt8, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt8 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetInt16, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int16 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetUInt16, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt16 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetInt32, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int32 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetUInt32, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt32 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetInt64, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetUInt64, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetBoolean, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Boolean values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetString, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3String values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3GetBinary, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues),
        (instance, valueReferences, nValueReferences, valueSizes, values, nValues))
FORWARD(fmi3GetClock, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]),
        (instance, valueReferences, nValueReferences, values))
FORWARD(fmi3SetFloat32, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float32 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetFloat64, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetInt8, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int8 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetUInt8, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt8 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetInt16, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int16 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetUInt16, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt16 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetInt32, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetUInt32, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt32 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetInt64, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetUInt64, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetBoolean, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Boolean values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetString, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3String values[], size_t nValues),
        (instance, valueReferences, nValueReferences, values, nValues))
FORWARD(fmi3SetBinary, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues),
        (instance, valueReferences, nValueReferences, valueSizes, values, nValues))
FORWARD(fmi3SetClock, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]),
        (instance, valueReferences, nValueReferences, values))
FORWARD(fmi3GetNumberOfVariableDependencies, (fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies),
        (instance, valueReference, nDependencies))
FORWARD(fmi3GetVariableDependencies, (fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies),
        (instance, dependent, elementIndicesOfDependent, independents, elementIndicesOfIndependents, dependencyKinds, nDependencies))
FORWARD(fmi3GetFMUState, (fmi3Instance instance, fmi3FMUState* FMUState),
        (instance, FMUState))
FORWARD(fmi3SetFMUState, (fmi3Instance instance, fmi3FMUState FMUState),
        (instance, FMUState))
FORWARD(fmi3FreeFMUState, (fmi3Instance instance, fmi3FMUState* FMUState),
        (instance, FMUState))
FORWARD(fmi3SerializedFMUStateSize, (fmi3Instance instance, fmi3FMUState FMUState, size_t* size),
        (instance, FMUState, size))
FORWARD(fmi3SerializeFMUState, (fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size),
        (instance, FMUState, serializedState, size))
FORWARD(fmi3DeserializeFMUState, (fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState* FMUState),
        (instance, serializedState, size, FMUState))
FORWARD(fmi3GetDirectionalDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity),
        (instance, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity))
FORWARD(fmi3GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity),
        (instance, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity))
FORWARD(fmi3EnterConfigurationMode, (fmi3Instance instance),
        (instance))
FORWARD(fmi3ExitConfigurationMode, (fmi3Instance instance),
        (instance))
FORWARD(fmi3GetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]),
        (instance, valueReferences, nValueReferences, intervals, qualifiers))
FORWARD(fmi3GetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]),
        (instance, valueReferences, nValueReferences, counters, resolutions, qualifiers))
FORWARD(fmi3GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 shifts[]),
        (instance, valueReferences, nValueReferences, shifts))
FORWARD(fmi3GetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]),
        (instance, valueReferences, nValueReferences, counters, resolutions))
FORWARD(fmi3SetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 intervals[]),
        (instance, valueReferences, nValueReferences, intervals))
FORWARD(fmi3SetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]),
        (instance, valueReferences, nValueReferences, counters, resolutions))
FORWARD(fmi3SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 shifts[]),
        (instance, valueReferences, nValueReferences, shifts))
FORWARD(fmi3SetShiftFraction, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]),
        (instance, valueReferences, nValueReferences, counters, resolutions))
FORWARD(fmi3EvaluateDiscreteStates, (fmi3Instance instance),
        (instance))
FORWARD(fmi3UpdateDiscreteStates, (fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate, fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime),
        (instance, discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged, nextEventTimeDefined, nextEventTime))
FORWARD(fmi3EnterContinuousTimeMode, (fmi3Instance instance),
        (instance))
FORWARD(fmi3CompletedIntegratorStep, (fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation),
        (instance, noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation))
FORWARD(fmi3SetTime, (fmi3Instance instance, fmi3Float64 time),
        (instance, time))
FORWARD(fmi3SetContinuousStates, (fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates),
        (instance, continuousStates, nContinuousStates))
FORWARD(fmi3GetContinuousStateDerivatives, (fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates),
        (instance, derivatives, nContinuousStates))
FORWARD(fmi3GetEventIndicators, (fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators),
        (instance, eventIndicators, nEventIndicators))
FORWARD(fmi3GetContinuousStates, (fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates),
        (instance, continuousStates, nContinuousStates))
FORWARD(fmi3GetNominalsOfContinuousStates, (fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates),
        (instance, nominals, nContinuousStates))
FORWARD(fmi3GetNumberOfEventIndicators, (fmi3Instance instance, size_t* nEventIndicators),
        (instance, nEventIndicators))
FORWARD(fmi3GetNumberOfContinuousStates, (fmi3Instance instance, size_t* nContinuousStates),
        (instance, nContinuousStates))
FORWARD(fmi3EnterStepMode, (fmi3Instance instance),
        (instance))
FORWARD(fmi3GetOutputDerivatives, (fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues),
        (instance, valueReferences, nValueReferences, orders, values, nValues))
FORWARD(fmi3DoStep, (fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime),
        (instance, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime))
FORWARD(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime),
        (instance, clockReference, activationTime))

