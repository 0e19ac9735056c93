//! `FirstOrder`: a first-order lag `tau * dy/dt = k * u - y`, solved exactly over each
//! communication step, used to exercise the glue. Its Integer input `fault` injects failures
//! into the next step: 1 panic, 2 `fmi2Error`, 3 `fmi2Discard`, 4 terminate after the step,
//! 5 a warning.

use fmi2_export::{
    Context, DefaultExperiment, FmuError, FmuModel, InstantiateContext, LogCategory, ModelInfo,
    StepOutcome, Variability, Variable, check_real_value,
};
use serde::{Deserialize, Serialize};

/// Fault codes of the `fault` input.
pub mod fault {
    pub const NONE: i32 = 0;
    pub const PANIC: i32 = 1;
    pub const ERROR: i32 = 2;
    pub const DISCARD: i32 = 3;
    pub const TERMINATE: i32 = 4;
    pub const WARNING: i32 = 5;
}

/// Output magnitude above which `saturated` is true (and `y` is clamped when `clamp` is set).
pub const LIMIT: f64 = 10.0;

fmi2_export::fmu_variables! {
    /// The variables.
    pub static VARIABLES;
    /// Value references, per base type.
    pub mod vr;
    /// Get/set of the variables.
    mod access for FirstOrder(m, value);
    variables {
        real time = 0 .independent().unit("s").describe("simulation time");
        real k = 1
            .parameter(Variability::Fixed).start_real(2.0).unit("1").range(-100.0, 100.0)
            .describe("static gain"),
            get m.k, set m.k = value;
        real tau = 2
            .parameter(Variability::Tunable).start_real(0.5).unit("s").range(1e-3, 1e3)
            .describe("time constant"),
            get m.tau, set m.tau = value;
        real y0 = 3
            .parameter(Variability::Fixed).start_real(0.0).unit("m/s")
            .describe("initial output"),
            get m.y0, set m.y0 = value;
        real u = 4
            .input().start_real(1.0).unit("m/s").display_unit("km/h").describe("input"),
            get m.u, set m.u = value;
        real y = 5
            .output().unit("m/s").display_unit("km/h").describe("lagged, amplified input"),
            get m.y;
        real k_db = 6
            .calculated_parameter(Variability::Fixed).unit("1").describe("gain in dB"),
            get 20.0 * m.k.abs().log10();
        real y_dot = 7
            .unit("m/s2").describe("output derivative at the end of the step"),
            get m.y_dot;
        integer steps = 0 .output().describe("communication steps taken"), get m.steps;
        integer fault = 1
            .input().start_integer(0).integer_range(0, 5)
            .describe("fault injected into the next step (test hook)"),
            get m.fault, set m.fault = value;
        integer version = 2
            .output().variability(Variability::Constant).start_integer(1)
            .describe("model version"),
            get 1;
        boolean saturated = 0 .output().describe("|y| above the limit"), get m.y.abs() > LIMIT;
        boolean clamp = 1
            .parameter(Variability::Fixed).start_bool(false).describe("clamp y to the limit"),
            get m.clamp, set m.clamp = value;
        string label = 0
            .parameter(Variability::Fixed).start_string("first order").describe("free text"),
            get m.label.clone(), set m.label = value.to_owned();
        string summary = 1
            .output().describe("label and step count"),
            get format!("{}: {} steps", m.label, m.steps);
    }
}

pub static LOG_CATEGORIES: &[LogCategory] = &[LogCategory {
    name: "logModel",
    description: "Messages of the FirstOrder model",
}];

pub static INFO: ModelInfo = ModelInfo {
    version: Some("1.0"),
    log_categories: LOG_CATEGORIES,
    default_experiment: Some(DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(5.0),
        tolerance: None,
        step_size: Some(0.01),
    }),
    ..ModelInfo::new(
        "FirstOrder",
        "FirstOrder",
        "First-order lag used to test the FMI 2.0 export glue",
        VARIABLES,
    )
};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FirstOrder {
    k: f64,
    tau: f64,
    y0: f64,
    u: f64,
    y: f64,
    y_dot: f64,
    steps: i32,
    fault: i32,
    clamp: bool,
    label: String,
}

impl FirstOrder {
    fn variable(vr: u32, base: fmi2_export::BaseType) -> &'static Variable {
        INFO.variable(base, vr)
            .expect("the glue only passes declared value references")
    }
}

impl FmuModel for FirstOrder {
    fn model_info() -> &'static ModelInfo {
        &INFO
    }

    fn instantiate(ctx: &InstantiateContext<'_>) -> Result<Self, FmuError> {
        ctx.log(
            "logModel",
            &format!("resources at {:?}", ctx.resource_dir()),
        );
        Ok(FirstOrder {
            k: 2.0,
            tau: 0.5,
            y0: 0.0,
            u: 1.0,
            y: 0.0,
            y_dot: 0.0,
            steps: 0,
            fault: fault::NONE,
            clamp: false,
            label: "first order".to_owned(),
        })
    }

    fn exit_initialization_mode(&mut self, ctx: &Context<'_>) -> Result<(), FmuError> {
        self.y = self.y0;
        self.y_dot = (self.k * self.u - self.y) / self.tau;
        ctx.log("logModel", &format!("initialized with y = {}", self.y));
        Ok(())
    }

    fn do_step(&mut self, ctx: &Context<'_>, t: f64, h: f64) -> Result<StepOutcome, FmuError> {
        match self.fault {
            fault::PANIC => panic!("injected panic at t = {t}"),
            fault::ERROR => return Err(FmuError::error(format!("injected error at t = {t}"))),
            fault::DISCARD => {
                return Err(FmuError::discard(format!("injected discard at t = {t}")));
            }
            _ => {}
        }
        let target = self.k * self.u;
        self.y = target + (self.y - target) * (-h / self.tau).exp();
        if self.clamp {
            self.y = self.y.clamp(-LIMIT, LIMIT);
        }
        self.y_dot = (target - self.y) / self.tau;
        self.steps += 1;
        match self.fault {
            fault::TERMINATE => Ok(StepOutcome::terminate_at(
                t + h,
                "injected end of simulation",
            )),
            fault::WARNING => {
                ctx.warning("injected warning");
                Ok(StepOutcome::Complete)
            }
            _ => Ok(StepOutcome::Complete),
        }
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
        // The glue has checked the value; checking it again here exercises the public check.
        let value = check_real_value(Self::variable(vr, fmi2_export::BaseType::Real), value)?;
        access::set_real(self, vr, value)
            .ok_or_else(|| FmuError::unknown_value_reference("Real", vr))?
    }

    fmi2_export::fmu_access_methods!(access: get_real, get_integer, set_integer, get_boolean);
    fmi2_export::fmu_access_methods!(access: set_boolean, get_string, set_string);
}
