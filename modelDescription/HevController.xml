<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="HevController" guid="e71ae371-6317-841c-beb4-213e45745955" description="Supervisory controller of a parallel hybrid vehicle: baseline, energy management, stability control and their concurrent design (DP-derived rules)" version="0.1.0" license="Apache-2.0" generationTool="fmi2-export 0.1.0 (Rust)" generationDateAndTime="2026-12-18T00:00:00Z" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="HevController" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
      <DisplayUnit name="%" factor="100.0"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="km/h" factor="3.6"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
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
    <Category name="logController" description="Table loading and strategy messages of the controller"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="soc_diff_cr" valueReference="0" description="EM-only threshold on |SOC - SOC_desired| (thesis Table 4.2&apos;s role; tuned, rule_set 1 for the thesis&apos;s)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.03927"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="soc_diff_cr1" valueReference="1" description="concurrent threshold while the regulated slip is above slip_cr" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.04304"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="soc_diff_cr2" valueReference="2" description="concurrent threshold while the regulated slip is at or below slip_cr" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.04698"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="slip_cr" valueReference="3" description="critical regulated slip |RRSR - 0.5| (thesis eq. 2.16): above it the VSC reduces traction torque" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.009617"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="em_period_s" valueReference="4" description="period of the energy-management task (slower than the stability controller)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.001" max="3600.0" start="1.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="vsc_kp" valueReference="5" description="stability controller: TSF shift per unit regulated-slip error" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="10000.0" start="34.15"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="vsc_ki" valueReference="6" description="stability controller: TSF shift per unit regulated-slip error and second" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1/s" min="0.0" max="100000.0" start="2753.0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="vsc_max_shift" valueReference="7" description="largest TSF shift away from the DP&apos;s split" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="torque_reduction_gain" valueReference="8" description="traction torque reduction per unit regulated slip above slip_cr" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="10000.0" start="9.025"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="torque_reduction_max" valueReference="9" description="largest traction torque reduction (share of the demand)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="static_tsf" valueReference="10" description="front share when no stability control acts (static axle load share)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.5925925925925926"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="soc_target" valueReference="11" description="SOC the baseline sustains" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.55"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="soc_min" valueReference="12" description="SOC floor: below it the engine runs (every strategy but the SDP)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="regen_soc_max" valueReference="13" description="SOC above which regeneration stops" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.69"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="engine_off_power_w" valueReference="14" description="wheel power below which the engine may stop" causality="parameter" variability="tunable" initial="exact">
      <Real unit="W" min="0.0" max="1000000.0" start="6000.0"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="engine_on_power_w" valueReference="15" description="wheel power above which the engine starts" causality="parameter" variability="tunable" initial="exact">
      <Real unit="W" min="0.0" max="1000000.0" start="10000.0"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="ev_speed_max_m_per_s" valueReference="16" description="speed above which the engine always runs" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m/s" min="0.0" max="100.0" start="15.0"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="engine_min_on_s" valueReference="24" description="shortest time the engine runs once started, unless the car stops or brakes hard" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="600.0" start="2.0"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="coast_torque_nm" valueReference="25" description="braking demand below which a running engine stays on (coasting)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" min="0.0" max="100000.0" start="150.0"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="sdp_hysteresis" valueReference="26" description="stochastic-DP policy: the engine starts where the policy&apos;s interpolated engine-on share reaches 0.5 + this and stops at 0.5 - this" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="0.45" start="0.1"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="assist_power_w" valueReference="17" description="wheel power above which the motor assists" causality="parameter" variability="tunable" initial="exact">
      <Real unit="W" min="0.0" max="1000000.0" start="40000.0"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="assist_tsr" valueReference="18" description="TSR while the motor assists" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.7"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="charge_gain" valueReference="19" description="load-point shift: TSR = 1 + gain (soc_target - SOC)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="100.0" start="4.0"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="tsr_shift_min" valueReference="20" description="smallest TSR of the load-point shift" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.7"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="tsr_shift_max" valueReference="21" description="largest TSR of the load-point shift" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="charging_mode_tsr" valueReference="22" description="TSR in the energy manager&apos;s charging mode" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1.0" max="2.0" start="1.5"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="discharge_ev_power_w" valueReference="23" description="wheel power the motor alone covers in the discharging mode" causality="parameter" variability="tunable" initial="exact">
      <Real unit="W" min="0.0" max="1000000.0" start="25000.0"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="em_hysteresis" valueReference="27" description="EM&apos;s DP rules: the engine starts where the interpolated engine-on share of the DP&apos;s steps reaches 0.5 + this and stops at 0.5 - this" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="0.45" start="0.2323"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="rule_active_em_charging" valueReference="300" description="time the energy manager was in its charging mode (thesis Table 4.1)" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="rule_active_em_discharging" valueReference="301" description="time the energy manager was in its discharging mode (thesis Table 4.1)" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="rule_active_mechanical_braking" valueReference="302" description="time spent braking with regeneration disabled by the discharging mode" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="rule_active_cr1_high_slip" valueReference="303" description="concurrent: time the regulated slip was above slip_cr, so the energy manager compared with soc_diff_cr1" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="rule_active_torque_reduction" valueReference="304" description="time the stability controller reduced the traction torque" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="rule_active_cross_ev" valueReference="305" description="concurrent cross rule: time a torque reduction switched an engine-only drive to the motor" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="rule_active_cross_regen" valueReference="306" description="concurrent cross rule: time high slip while braking enabled regeneration" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="strategy" valueReference="0" description="0 baseline, 1 EM only, 2 VSC only, 3 concurrent, 4 stochastic-DP policy, 5 concurrent with the stochastic-DP energy manager" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="5" start="0"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="rule_set" valueReference="3" description="thresholds: 0 the tuned parameters, 1 the thesis&apos;s (Table 4.2: 0.15, 0.15, 0.13, 0.03)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1" start="0"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="tables_file" valueReference="0" description="DP-derived table file: absolute, or relative to the FMU&apos;s resources folder" causality="parameter" variability="fixed" initial="exact">
      <String start="tables.json"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="tables_provenance" valueReference="1" description="where the loaded tables came from (cycle, problem, tool)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <String/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="sdp_policy_file" valueReference="2" description="stochastic-DP policy file (strategy 4): absolute, or relative to the FMU&apos;s resources folder" causality="parameter" variability="fixed" initial="exact">
      <String start="sdp_policy.json"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="sdp_policy_provenance" valueReference="3" description="where the loaded stochastic-DP policy came from (training cycles, tool)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <String/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="torque_demand" valueReference="100" description="driver&apos;s wheel torque demand (negative: braking)" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="soc" valueReference="101" description="battery state of charge" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="1.0" start="0.55"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="vehicle_speed" valueReference="102" description="vehicle speed" causality="input" variability="continuous">
      <Real unit="m/s" displayUnit="km/h" min="0.0" max="100.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="wheel_speed_front" valueReference="103" description="front axle speed" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm" min="-50.0" max="1000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="wheel_speed_rear" valueReference="104" description="rear axle speed" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm" min="-50.0" max="1000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="slip_front" valueReference="105" description="front axle longitudinal slip" causality="input" variability="continuous">
      <Real unit="1" displayUnit="%" min="-1.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="slip_rear" valueReference="106" description="rear axle longitudinal slip" causality="input" variability="continuous">
      <Real unit="1" displayUnit="%" min="-1.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="rrsr" valueReference="107" description="rear rotational speed ratio (thesis eq. 2.15); the regulated slip is |RRSR - 0.5|" causality="input" variability="continuous">
      <Real unit="1" min="-10000.0" max="10000.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="tsr" valueReference="200" description="torque split ratio: engine torque / total torque at the wheels (thesis 3.29)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="tsf" valueReference="201" description="torque split factor: front axle torque / total axle torque (thesis 3.38)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="regen_enable" valueReference="0" description="regenerative braking allowed" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="torque_reduction" valueReference="202" description="share of the traction demand removed by the stability controller" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="soc_desired" valueReference="203" description="desired SOC from the DP tables" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="slip_desired" valueReference="204" description="desired regulated slip |RRSR - 0.5| from the DP tables" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" displayUnit="%"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="tsf_desired" valueReference="205" description="the DP&apos;s front share from the tables, which the stability controller corrects" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="mode" valueReference="1" description="0 standstill, 1 motor only, 2 torque assist, 3 engine only, 4 charging, 5 regenerative braking, 6 mechanical braking" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="em_mode" valueReference="2" description="energy manager&apos;s mode (thesis Table 4.1): 0 normal, 1 charging, 2 discharging" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="39"/>
      <Unknown index="41"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
