//! Prose of HevController's generated `documentation/index.html`.

/// What the FMU is and how it decides, appended to the glue's generated variable list.
pub const PROSE_HTML: &str = r#"<h2>What it is</h2>
<p>HevController is the supervisory controller of a parallel hybrid vehicle (thesis chapters 4
and 5.2.1). Every communication step it reads the plant's torque demand, SOC, vehicle and wheel
speeds and wheel slips, and commands the torque split ratio <code>tsr</code> (engine share of the
wheel torque, 0 motor only, 1 engine only, above 1 the engine also charges), the torque split
factor <code>tsf</code> (front axle share), <code>regen_enable</code> and a traction
<code>torque_reduction</code>. The commands computed at a communication point are held over the
following step.</p>
<h2>Strategies (parameter <code>strategy</code>)</h2>
<ul>
<li><b>0 baseline</b>: a rule-based, charge-sustaining controller: electric drive at low wheel
power (engine start/stop with hysteresis), engine load-point shift towards <code>soc_target</code>,
motor assist at high power, engine off and regeneration when braking, static front share.</li>
<li><b>1 EM only</b>: thesis Table 4.1 on SOC<sub>diff</sub> = SOC - SOC<sub>desired</sub> from the
EM-only DP's table: normal mode within <code>soc_diff_cr</code>, charging mode below it,
discharging mode and mechanical braking above it. In the normal mode the engine runs where the
EM-only DP ran it (its engine-on share over wheel power, speed and SOC, with
<code>em_hysteresis</code>), at the DP's TSR. The energy manager runs every
<code>em_period_s</code>, slower than the stability controller (thesis 5.2.1).</li>
<li><b>2 VSC only</b>: the split starts from the hybrid VSC-only DP's optimal TSF
(<code>tsf_desired</code>), and a PI on the regulated slip |RRSR - 0.5| (thesis eq. 2.16) beyond
the DP's <code>slip_desired</code> corrects it in the direction the DP's split model moves RRSR
(more front torque in traction when the rear spins faster, the reverse when braking); above
<code>slip_cr</code> it reduces the traction torque.</li>
<li><b>3 concurrent</b>: the concurrent DP's rules (desired SOC by torque demand and slip,
desired slip by torque demand and SOC, its split, engine-on share and TSR), the thresholds
<code>soc_diff_cr1</code> (regulated slip above <code>slip_cr</code>) and <code>soc_diff_cr2</code>
(thesis Figs. 4.9, 4.10), and the cross rules of thesis 4.3: a torque reduction while the engine
carries the demand switches to electric drive, and high slip while braking enables regeneration
even in mechanical-braking mode.</li>
<li><b>4 stochastic DP</b>: the time-invariant policy of a stochastic DP on a Markov model of the
driver (thesis 5.2.2), TSR by wheel power demand, SOC and speed; static split.</li>
<li><b>5 concurrent with the stochastic-DP energy manager</b>: strategy 4's TSR, strategy 3's
stability controller and cross rules.</li>
</ul>
<h2>Tables</h2>
<p>The DP-derived tables are read at <code>fmi2Instantiate</code> from
<code>resources/tables.json</code> (written by <code>hevdp tables</code>); a missing or malformed
file makes instantiation fail with a log line naming the file and the problem. The parameter
<code>tables_file</code> may name another file, absolute or relative to the resources folder, read
at <code>fmi2ExitInitializationMode</code>. <code>tables_provenance</code> tells where the loaded
tables came from. The format is a versioned JSON table set, described with the project.</p>
<p>The thresholds and gains were tuned for this plant on training cycles (described with the
project); <code>rule_set = 1</code> replaces the four thresholds by the thesis's Table 4.2.
<code>rule_active_*</code> report how long each rule's condition held.</p>
<p>Thresholds and gains are tunable: they may be changed between communication steps. NaN,
infinite and out-of-range values are rejected with fmi2Error and a log line.</p>"#;

/// The plant's model description, for the wiring table (generated from its variable table and
/// committed, like this FMU's).
const PLANT_MODEL_DESCRIPTION: &str = include_str!("../../modelDescription/HevPlant.xml");

/// The prose of the page: [`PROSE_HTML`], how to couple the controller with HevPlant, and the
/// platforms it carries binaries for.
pub fn prose_html(info: &fmi2_export::ModelInfo) -> Result<String, String> {
    let wiring = fmi2_build::coupling_table_html(info, PLANT_MODEL_DESCRIPTION)?;
    Ok(format!(
        "{PROSE_HTML}\n<h2>Coupling with HevPlant</h2>\n<p>The project's vehicle, \
         <code>HevPlant.fmu</code>, is the plant this controller drives: each output below feeds \
         the input of the same name (<code>soc_desired</code>, <code>slip_desired</code>, \
         <code>tsf_desired</code>, <code>mode</code>, <code>em_mode</code> and the \
         <code>rule_active_*</code> times are for monitoring). Step both FMUs with a \
         fixed communication step of {step} s, the controller before the plant at each \
         communication point, or both from the previous point's values as SSP masters do. The \
         project ships the coupled system as <code>HevSystem.ssp</code> (SSP 1.0, strategy 3 bound \
         on the controller).</p>\n{wiring}\n<p>Project: <a href=\"{repo}\">{repo}</a> (the \
         strategies, the tables and the dynamic programming behind them are documented there).</p>\n\
         {platforms}",
        platforms = fmi2_build::platforms_html(info.model_identifier),
        step = info
            .default_experiment
            .and_then(|d| d.step_size)
            .unwrap_or(0.01),
        repo = env!("CARGO_PKG_REPOSITORY"),
    ))
}
