<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FirstOrder" guid="7e180224-8bcf-8617-82c5-d170c72ddd95" description="First-order lag used to test the FMI 2.0 export glue" version="1.0" generationTool="fmi2-export 0.1.0 (Rust)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="FirstOrder" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="km/h" factor="3.6"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Lifecycle transitions and model events"/>
    <Category name="logCalls" description="Every FMI function call with its arguments: one line per call, so only when named (or logAll)"/>
    <Category name="logStatusWarning" description="Messages of calls returning fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages of calls returning fmi2Discard"/>
    <Category name="logStatusError" description="Messages of calls returning fmi2Error (always logged)"/>
    <Category name="logStatusFatal" description="Messages of calls returning fmi2Fatal (always logged)"/>
    <Category name="logAll" description="Enables all categories"/>
    <Category name="logModel" description="Messages of the FirstOrder model"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="5.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" description="simulation time" causality="independent" variability="continuous">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="k" valueReference="1" description="static gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="-100.0" max="100.0" start="2.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="tau" valueReference="2" description="time constant" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.001" max="1000.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="y0" valueReference="3" description="initial output" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="u" valueReference="4" description="input" causality="input" variability="continuous">
      <Real unit="m/s" displayUnit="km/h" start="1.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="y" valueReference="5" description="lagged, amplified input" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" displayUnit="km/h"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="k_db" valueReference="6" description="gain in dB" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="y_dot" valueReference="7" description="output derivative at the end of the step" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="steps" valueReference="0" description="communication steps taken" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="fault" valueReference="1" description="fault injected into the next step (test hook)" causality="input" variability="discrete">
      <Integer min="0" max="5" start="0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="version" valueReference="2" description="model version" causality="output" variability="constant" initial="exact">
      <Integer start="1"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="saturated" valueReference="0" description="|y| above the limit" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="clamp" valueReference="1" description="clamp y to the limit" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="label" valueReference="0" description="free text" causality="parameter" variability="fixed" initial="exact">
      <String start="first order"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="summary" valueReference="1" description="label and step count" causality="output" variability="discrete" initial="calculated">
      <String/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6"/>
      <Unknown index="9"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="15"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="9"/>
      <Unknown index="12"/>
      <Unknown index="15"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
