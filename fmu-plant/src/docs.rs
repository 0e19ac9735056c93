//! Documentation generated from the variable table: the FMU's `documentation/index.html` and
//! the variable table of `docs/fmu-interface.md`. Neither is written by hand, so neither can
//! drift from the model description.

use fmi2_build::documentation_html;

use crate::variables::INFO;

/// What the FMU is and the equations it integrates, in brief, with thesis references; appended
/// to the glue's generated page.
pub const PROSE_HTML: &str = r#"<h2>What it is</h2>
<p>HevPlant is the dynamic plant of a parallel hybrid electric vehicle (thesis section 2.3):
an SI engine (2.2 l, 84 kW) and a permanent-magnet motor (53 kW, 248 N&#183;m) on one shaft, a
manual 5-speed gearbox, and an integrated transfer case that sends the front share TSF of the
axle torque to the front final drive and the rest to the rear. A PI driver follows the drive cycle
(parameter <code>cycle</code>) and produces the wheel torque demand; the controller's outputs
(<code>tsr</code>, <code>tsf</code>, <code>regen_enable</code>, <code>torque_reduction</code>) are
the FMU's inputs and are held constant over each communication step. With every input at its
start value the vehicle drives engine only with the static front load share and regenerates when
braking, so <code>fmpy simulate HevPlant.fmu</code> runs the FTP-75 as a conventional car with
regeneration.</p>

<h2>Equations in brief</h2>
<ul>
<li><b>Chassis</b> (thesis 2.1-2.11): a bicycle model with weight transfer,
m dv/dt = F<sub>x,f</sub> + F<sub>x,r</sub> - &#189; &#961; C<sub>d</sub>A v<sup>2</sup> - f<sub>r</sub> m g,
axle loads F<sub>z,f</sub> = m (g l<sub>2</sub> - a h) / l, F<sub>z,r</sub> = m (g l<sub>1</sub> + a h) / l.</li>
<li><b>Wheels and tyres</b> (quarter car per axle, thesis 4.1): J<sub>a</sub> d&#969;/dt = T<sub>axle</sub> - T<sub>brake</sub> - F<sub>x</sub> r,
with F<sub>x</sub> = &#956; F<sub>z</sub> f(s) (a Magic Formula curve) and slip s = (&#969; r - v) / v
(denominator floored at low speed). RRSR = 0.5 + (&#969;<sub>r</sub> - &#969;<sub>f</sub>) / ((&#969;<sub>f</sub> + &#969;<sub>r</sub>) / 2) (thesis 2.15).</li>
<li><b>Transfer case</b> (thesis 2.12-2.20): front axle torque TSF&#183;T, rear (1 - TSF)&#183;T; the clutch
follows the TSF command with a first-order response (<code>transfer_case_response_time</code>);
the realised share is the output <code>split_front</code>.</li>
<li><b>Torque split</b> (thesis 3.29): in traction the engine delivers TSR times the shaft torque
demand, the motor the rest (TSR &gt; 1 charges the battery). When braking the motor regenerates up
to its own, the battery's and each axle's adhesion limit; friction brakes supply the rest.</li>
<li><b>Engine</b> (thesis 2.21, 2.3.2.2): fuel rate from a BSFC-derived map over speed and torque,
a constant idle rate, and a coolant temperature state that raises the fuel rate when cold.</li>
<li><b>Motor</b> (thesis 2.25-2.28, 2.3.2.4): loss map, peak and continuous torque curves, and a
heat index that limits the torque to the continuous curve when it reaches 1.</li>
<li><b>Battery</b> (thesis 2.22-2.24, 2.3.2.3): R<sub>int</sub> model, V<sub>oc</sub> from SOC with
SOC = (V<sub>oc</sub> - 250 V) / (400 V - 250 V), temperature-dependent resistance and power limits, and
a pack temperature state.</li>
<li><b>Gearbox</b> (thesis 2.29-2.30, 2.3.2.5): constant loss torque, freewheel loss in neutral,
speed-based shift schedule; gear shifts and split changes are plastic impacts that conserve angular
momentum.</li>
</ul>
<p>The three mechanical degrees of freedom (vehicle speed and the two axle speeds) are integrated
with a linearly implicit Euler step of at most 1 ms: a communication step h is split into the fewest
equal internal steps of at most 1 ms, so any h &gt; 0 is accepted. Every energy flow is booked, so
<code>energy_balance_error</code> (fuel plus battery energy released versus road work, losses and
kinetic energy change) stays at rounding level.</p>

<h2>Using it</h2>
<ul>
<li><b>Drive cycle</b>: <code>cycle</code> is a built-in name, read from
<code>resources/cycles/&lt;name&gt;.csv</code> (ftp75, udds, hwfet, us06, wltc3b, nedc, and the
low-friction scenarios ftp75_winter, us06_snow, udds_ice, wltc3b_snow, launch_ice, with a
<code>mu</code> column), or the path
of a CSV file with columns <code>time_s,speed_mps</code> and an optional <code>mu</code>, absolute or
relative to the resources folder.</li>
<li><b>Time</b>: the cycle's t = 0 is the experiment's start time (a non-zero startTime moves the
cycle, and is logged). The plant counts its time in 1 ms ticks, so a master that sums its
communication points (t += h) drives exactly the run of one that multiplies them (t = i h). The
output <code>cycle_complete</code> turns true when the time reaches the cycle's end
(<code>cycle_duration</code> after the start, within 1e-9 relative). Past the end the plant holds
the cycle's last sample (reference speed and, where the cycle has one, mu: for the built-in cycles
the car stands still) and steps on with fmi2OK, so a master that steps past the end keeps its run;
the running figures go on accumulating (idle fuel included). The step that reaches the end logs it
once (category logPlant).</li>
<li><b>Vehicle</b>: <code>vehicle_file</code> empty means the built-in default vehicle, whose
parameter file is shipped as <code>resources/vehicle/default.toml</code> as a template. The
override parameters replace single values of the file when they are not 0; the result is validated
as a whole, and a value the model cannot use fails <code>fmi2ExitInitializationMode</code> with
a message that names the parameter and the file field. <code>vehicle_mass</code> reports the test
mass actually simulated.</li>
<li><b>Initialization</b>: parameters are read at <code>fmi2ExitInitializationMode</code>; a
missing or broken cycle or vehicle file makes it return fmi2Error with a log line naming the file
and the line or field. Outputs are valid from initialization mode on (the vehicle at rest).</li>
<li><b>Inputs</b> are held over each communication step; the transfer case starts at the
<code>tsf</code> given at initialization. NaN, infinite and out-of-range values are rejected with
fmi2Error and a log line; the previous value stays.</li>
<li><b>FMU state</b>: get/set and serialize/deserialize are supported; a restored state
continues exactly like the uninterrupted run.</li>
<li><b>Running figures</b>: <code>mean_slip</code>, <code>speed_rms_error</code>,
<code>energy_balance_error</code>, <code>fuel_consumption</code> (raw l/100 km),
<code>regen_energy</code> and <code>battery_energy_change</code> accumulate from the start; read them
at the end of the run. <code>fuel_consumption</code> is 0 until the first 100 m are driven.</li>
</ul>
<p>The thesis is "Concurrent design of energy management and vehicle stability control algorithms
for a parallel hybrid vehicle using dynamic programming" (2012).</p>"#;

/// The controller's model description, for the wiring table (generated from its variable table
/// and committed, like this FMU's).
const CONTROLLER_MODEL_DESCRIPTION: &str = include_str!("../../modelDescription/HevController.xml");

/// The prose of the page: [`PROSE_HTML`], how to couple the plant with HevController, and the
/// platforms it carries binaries for.
pub fn prose_html() -> Result<String, String> {
    let wiring = fmi2_build::coupling_table_html(&INFO, CONTROLLER_MODEL_DESCRIPTION)?;
    Ok(format!(
        "{PROSE_HTML}\n<h2>Coupling with HevController</h2>\n<p>The project's supervisory \
         controller, <code>HevController.fmu</code>, closes the loop: each output below feeds the \
         input of the same name. Step both FMUs with a fixed communication step of \
         {step} s (the default experiment's), the controller before the plant at each \
         communication point, or both from the previous point's values as SSP masters do. The \
         project ships the coupled system as <code>HevSystem.ssp</code> (SSP 1.0, parameters bound \
         on each component).</p>\n{wiring}\n<p>Project: <a href=\"{repo}\">{repo}</a> (the model, \
         its parameters and the controller are documented there).</p>\n{platforms}",
        platforms = fmi2_build::platforms_html(INFO.model_identifier),
        step = INFO
            .default_experiment
            .and_then(|d| d.step_size)
            .unwrap_or(0.01),
        repo = env!("CARGO_PKG_REPOSITORY"),
    ))
}

/// `documentation/index.html` of the FMU.
pub fn documentation_page() -> Result<String, String> {
    Ok(documentation_html(&INFO, &prose_html()?))
}

/// The variable table of `docs/fmu-interface.md`, between its marker lines.
pub fn markdown_variable_table() -> String {
    fmi2_build::markdown_variable_table(&INFO)
}

/// `document` with the marked variable table replaced by the current one.
pub fn splice_markdown_table(document: &str) -> Result<String, String> {
    fmi2_build::splice_markdown_table(&INFO, document)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_and_table_list_every_variable() {
        let page = documentation_page().expect("the controller's model description reads");
        let md = markdown_variable_table();
        for v in INFO.variables {
            assert!(
                page.contains(&format!("<code>{}</code>", v.name)),
                "{}",
                v.name
            );
            assert!(md.contains(&format!("| `{}` |", v.name)), "{}", v.name);
        }
        assert!(page.contains("thesis 2.15") && page.contains(&INFO.guid()));
        // self-contained: the wiring to the controller, no pointers to files outside the FMU
        for signal in ["tsr", "torque_demand", "slip_rear"] {
            assert!(
                page.contains(&format!("HevController.{signal}")),
                "{signal}"
            );
        }
        assert!(!page.contains("docs/"), "no project file is named");
    }

    #[test]
    fn splicing_replaces_only_the_marked_block() {
        let (b, e) = (
            fmi2_build::markdown_begin_marker(&INFO),
            fmi2_build::markdown_end_marker(&INFO),
        );
        let doc = format!("# Title\n\nbefore\n{b}\nold\n{e}\nafter\n");
        let new = splice_markdown_table(&doc).unwrap();
        assert!(new.starts_with("# Title\n\nbefore\n") && new.ends_with("\nafter\n"));
        assert!(!new.contains("\nold\n") && new.contains("| `tsr` |"));
        assert_eq!(splice_markdown_table(&new).unwrap(), new);
        assert!(splice_markdown_table("no markers").is_err());
    }
}
