<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="HevPlant" guid="ff546f76-a2dc-87ed-a407-5cf621a4cf5c" description="Parallel hybrid electric vehicle with a transfer case to both axles, driven along a drive cycle by a PI driver: dynamic plant of the concurrent energy-management and stability control study (thesis 2.3)" version="0.1.0" license="Apache-2.0" generationTool="fmi2-export 0.1.0 (Rust)" generationDateAndTime="2026-12-24T00:00:00Z" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="HevPlant" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
      <DisplayUnit name="%" factor="100.0"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
      <DisplayUnit name="g" factor="1000.0"/>
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="K">
      <BaseUnit K="1"/>
      <DisplayUnit name="degC" factor="1.0" offset="-273.15"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
      <DisplayUnit name="km/h" factor="3.6"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="kg/s">
      <BaseUnit kg="1" s="-1"/>
      <DisplayUnit name="g/s" factor="1000.0"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="km" factor="0.001"/>
    </Unit>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="W">
      <BaseUnit kg="1" m="2" s="-3"/>
      <DisplayUnit name="kW" factor="0.001"/>
    </Unit>
    <Unit name="l/100km">
      <BaseUnit m="2" factor="1e-8"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
      <DisplayUnit name="kWh" factor="2.7777777777777776e-7"/>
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
    <Category name="logPlant" description="HevPlant: the cycle and vehicle files read, parameters applied, end of the drive cycle"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="1874.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="cycle" valueReference="0" description="drive cycle: a built-in name (ftp75, udds, hwfet, us06, wltc3b, nedc, or a low-friction scenario such as udds_ice: resources/cycles/&lt;name&gt;.csv) or a CSV path (time_s,speed_mps[,mu]), absolute or relative to the resources folder" causality="parameter" variability="fixed" initial="exact">
      <String start="ftp75"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="vehicle_file" valueReference="1" description="vehicle parameter file (TOML, format of resources/vehicle/default.toml), absolute or relative to the resources folder; empty: the built-in default vehicle" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="mu" valueReference="1" description="tyre-road friction coefficient where the cycle has no mu column" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.05" max="1.5" start="0.9"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="soc_init" valueReference="2" description="battery state of charge at the start" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.55"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="body_mass" valueReference="3" description="body mass (test mass = body + engine + pack + motor + rest + driver); overrides chassis.body_mass_kg of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0.0" max="20000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="driver_mass" valueReference="4" description="driver and payload mass; overrides chassis.driver_mass_kg of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0.0" max="5000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="drag_area" valueReference="5" description="aerodynamic drag area Cd*A; overrides chassis.drag_area_m2 of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="0.0" max="20.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="rolling_resistance" valueReference="6" description="rolling resistance coefficient; overrides chassis.rolling_resistance_coeff of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="0.1" start="0.0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="final_drive_ratio" valueReference="7" description="final drive ratio, front and rear; overrides final_drive.ratio of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="20.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="transfer_case_response_time" valueReference="8" description="time constant of the transfer-case clutch following a TSF command; overrides transfer_case.response_time_s of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="coolant_temperature_init" valueReference="9" description="engine coolant temperature at the start (cold start below the thermostat temperature); overrides engine.thermal.initial_coolant_temperature_k of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" min="0.0" max="400.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="battery_temperature_init" valueReference="10" description="battery pack temperature at the start; overrides battery.thermal.initial_temperature_k of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" min="0.0" max="340.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="ambient_temperature" valueReference="11" description="ambient temperature seen by the pack and the engine; overrides battery.thermal.ambient_temperature_k of the vehicle file; 0 keeps the file&apos;s value" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" min="0.0" max="330.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="vehicle_mass" valueReference="12" description="test mass of the simulated vehicle (vehicle file plus overrides)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="kg"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="cycle_duration" valueReference="13" description="duration of the drive cycle; past its end the plant holds the cycle&apos;s last sample and steps on (cycle_complete)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="fuel_density" valueReference="17" description="fuel density of the simulated vehicle (engine.fuel_density_kg_per_l of the vehicle file), with which fuel_consumption and the masters turn the fuel mass into litres" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="kg/m3"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="tsr" valueReference="14" description="torque split ratio: engine torque / total torque at the wheels in traction; 0 motor only, (0,1) assist, 1 engine only, &gt;1 the engine also charges (thesis 3.29)" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="2.0" start="1.0"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="tsf" valueReference="15" description="torque split factor: front axle torque / total axle torque, 0 rear only, 1 front only (thesis 3.38); start: the static front load share l2/l of the default vehicle" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="1.0" start="0.5925925925925926"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="regen_enable" valueReference="0" description="regenerative braking allowed (false: friction brakes and engine drag only)" causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="torque_reduction" valueReference="16" description="share of the driver&apos;s traction demand removed by the stability controller" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="vehicle_speed" valueReference="20" description="longitudinal vehicle speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" displayUnit="km/h"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="reference_speed" valueReference="21" description="drive-cycle speed the driver follows" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" displayUnit="km/h"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="acceleration" valueReference="22" description="longitudinal vehicle acceleration" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="torque_demand" valueReference="23" description="driver&apos;s total wheel torque demand (negative: braking), before any reduction" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="torque_applied" valueReference="24" description="wheel torque demand after the traction torque reduction" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="soc" valueReference="25" description="battery state of charge, (Voc - 250 V) / (400 V - 250 V) (thesis 2.23)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="wheel_speed_front" valueReference="26" description="front axle (wheel) speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="wheel_speed_rear" valueReference="27" description="rear axle (wheel) speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="slip_front" valueReference="28" description="front wheel slip (w r - v) / v, denominator floored at low speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" displayUnit="%"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="slip_rear" valueReference="29" description="rear wheel slip (w r - v) / v, denominator floored at low speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" displayUnit="%"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="rrsr" valueReference="30" description="rear rotational speed ratio 0.5 + (w_r - w_f) / ((w_f + w_r) / 2); 0.5 when both axles turn alike (thesis 2.15)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="split_front" valueReference="31" description="realised transfer-case front share (follows tsf with the clutch response time)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="fuel_rate" valueReference="32" description="engine fuel mass flow, cold-start penalty included" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s" displayUnit="g/s"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="fuel_mass" valueReference="33" description="fuel burnt since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg" displayUnit="g"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="distance" valueReference="34" description="distance driven since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="km"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="engine_torque" valueReference="35" description="engine torque delivered to the shaft (negative: drag when motored)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="engine_speed" valueReference="36" description="engine speed (0 when off, idle speed when declutched)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="motor_torque" valueReference="37" description="motor shaft torque (negative: generating)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="motor_speed" valueReference="38" description="motor (shaft) speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="battery_current" valueReference="39" description="battery current (positive: discharging)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="battery_voltage" valueReference="40" description="battery terminal voltage" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="battery_power" valueReference="41" description="battery terminal power: motor, auxiliaries and engine cranking (positive: discharging)" causality="output" variability="continuous" initial="calculated">
      <Real unit="W" displayUnit="kW"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="battery_temperature" valueReference="42" description="battery pack temperature" causality="output" variability="continuous" initial="calculated">
      <Real unit="K" displayUnit="degC"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="coolant_temperature" valueReference="43" description="engine coolant temperature" causality="output" variability="continuous" initial="calculated">
      <Real unit="K" displayUnit="degC"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="brake_torque_front" valueReference="44" description="friction brake torque on the front axle" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="brake_torque_rear" valueReference="45" description="friction brake torque on the rear axle" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="heat_index" valueReference="46" description="motor heat index in [0, 1]; 1 limits the motor to its continuous torque (thesis 2.27)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="mean_slip" valueReference="47" description="mean of (|slip_front| + |slip_rear|) / 2 so far, over the time above 1 m/s" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" displayUnit="%"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="speed_rms_error" valueReference="48" description="RMS of reference_speed - vehicle_speed so far" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" displayUnit="km/h"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="energy_balance_error" valueReference="49" description="energy supplied (fuel + battery release) minus road work, losses and kinetic energy change, relative to the energy supplied, so far" causality="output" variability="continuous" initial="calculated">
      <Real unit="1" displayUnit="%"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="fuel_consumption" valueReference="50" description="raw fuel consumption so far (not corrected for the SOC change); 0 until the first 100 m are driven" causality="output" variability="continuous" initial="calculated">
      <Real unit="l/100km"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="regen_energy" valueReference="51" description="electrical energy recovered by regenerative braking so far" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="battery_energy_change" valueReference="52" description="stored battery energy now minus at the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="braking_energy" valueReference="53" description="energy the tyres took out of the car&apos;s motion while braking so far (bounds regen_energy)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="slip_power_loss" valueReference="54" description="energy lost to tyre slip so far: the integral of the sum over both axles of F_x (w r - v) = F_x v s, traction and braking" causality="output" variability="continuous" initial="calculated">
      <Real unit="J" displayUnit="kWh"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="gear" valueReference="0" description="engaged gear, 0 = neutral" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="10"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="mode" valueReference="1" description="operating mode: 0 standstill, 1 motor only, 2 torque assist, 3 engine only, 4 charging, 5 regenerative braking, 6 mechanical braking (thesis Tables 3.1, 3.2; mechanical: friction brakes only)" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="6"/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="engine_starts" valueReference="2" description="engine starts so far" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="engine_on" valueReference="1" description="engine running (idling or coupled)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="cycle_complete" valueReference="2" description="the simulated time has reached the end of the drive cycle (cycle_duration after the start); from then on the plant holds the cycle&apos;s last sample" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
