<?xml version="1.0" encoding="UTF-8"?>
<!-- A hand-written description in the style of another exporter, for the
     test FMU gain.c: vendor annotations, annotations inside variables. -->
<fmiModelDescription fmiVersion="2.0" modelName="Gain" guid="GUID_PLACEHOLDER"
    generationTool="hand-written test fixture" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="gain" canHandleVariableCommunicationStepSize="true"/>
  <!-- y takes its unit from a declared type only (FMI 2.0 §2.2.3). -->
  <TypeDefinitions>
    <SimpleType name="Torque"><Real quantity="Torque" unit="N.m"/></SimpleType>
    <SimpleType name="Scale"><Enumeration><Item name="single" value="1"/><Item name="double" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <LogCategories><Category name="logStatusError"/></LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <VendorAnnotations><Tool name="Other"><Whatever a="1"/></Tool></VendorAnnotations>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0" unit="N.m"/>
      <Annotations><Tool name="Other"><Hint/></Tool></Annotations>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated">
      <Real declaredType="Torque"/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed" initial="exact">
      <Real start="2"/>
    </ScalarVariable>
    <ScalarVariable name="fail_time" valueReference="3" causality="parameter" variability="fixed">
      <Real start="1" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="4" causality="parameter" variability="fixed">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="label" valueReference="5" causality="parameter" variability="fixed">
      <String start="gain"/>
    </ScalarVariable>
    <ScalarVariable name="label_out" valueReference="6" causality="output" variability="discrete" initial="calculated">
      <String/>
    </ScalarVariable>
    <ScalarVariable name="text_in" valueReference="7" causality="input" variability="discrete">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="echo" valueReference="8" causality="output" variability="discrete" initial="calculated">
      <String/>
    </ScalarVariable>
    <ScalarVariable name="steps" valueReference="9" causality="local" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="scale" valueReference="10" causality="parameter" variability="fixed">
      <Enumeration declaredType="Scale" start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="9" dependencies="8"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="9" dependencies="8"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
