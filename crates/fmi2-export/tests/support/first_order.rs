//! `FirstOrder`: a first-order lag `tau * dy/dt = k * u - y`, solved exactly over each
//! communication step, used to exercise the glue. Its Integer input `fault` injects failures
//! into the next step: 1 panic, 2 `fmi2Error`, 3 `fmi2Discard`, 4 terminate after the step,
//! 5 a warning.

use fmi2_export::{
    Context, DefaultExperiment, FmuError, FmuModel, InstantiateContext, LogCategory, ModelInfo,
    StepOutcome, Variability, Variable, check_real_value,
};
use serde::{Deserialize, Serialize};

/// Real value references.
pub mod vr {
    pub const TIME: u32 = 0;
    pub const K: u32 = 1;
    pub const TAU: u32 = 2;
    pub const Y0: u32 = 3;
    pub const U: u32 = 4;
    pub const Y: u32 = 5;
    pub const K_DB: u32 = 6;
    pub const Y_DOT: u32 = 7;
    // Integer
    pub const STEPS: u32 = 0;
    pub const FAULT: u32 = 1;
    pub const VERSION: u32 = 2;
    // Boolean
    pub const SATURATED: u32 = 0;
    pub const CLAMP: u32 = 1;
    // String
    pub const LABEL: u32 = 0;
    pub const SUMMARY: u32 = 1;
}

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

pub static VARIABLES: &[Variable] = &[
    Variable::real("time", vr::TIME)
        .independent()
        .unit("s")
        .describe("simulation time"),
    Variable::real("k", vr::K)
        .parameter(Variability::Fixed)
        .start_real(2.0)
        .unit("1")
        .range(-100.0, 100.0)
        .describe("static gain"),
    Variable::real("tau", vr::TAU)
        .parameter(Variability::Tunable)
        .start_real(0.5)
        .unit("s")
        .range(1e-3, 1e3)
        .describe("time constant"),
    Variable::real("y0", vr::Y0)
        .parameter(Variability::Fixed)
        .start_real(0.0)
        .unit("m/s")
        .describe("initial output"),
    Variable::real("u", vr::U)
        .input()
        .start_real(1.0)
        .unit("m/s")
        .display_unit("km/h")
        .describe("input"),
    Variable::real("y", vr::Y)
        .output()
        .unit("m/s")
        .display_unit("km/h")
        .describe("lagged, amplified input"),
    Variable::real("k_db", vr::K_DB)
        .calculated_parameter(Variability::Fixed)
        .unit("1")
        .describe("gain in dB"),
    Variable::real("y_dot", vr::Y_DOT)
        .unit("m/s2")
        .describe("output derivative at the end of the step"),
    Variable::integer("steps", vr::STEPS)
        .output()
        .describe("communication steps taken"),
    Variable::integer("fault", vr::FAULT)
        .input()
        .start_integer(0)
        .integer_range(0, 5)
        .describe("fault injected into the next step (test hook)"),
    Variable::integer("version", vr::VERSION)
        .output()
        .variability(Variability::Constant)
        .start_integer(1)
        .describe("model version"),
    Variable::boolean("saturated", vr::SATURATED)
        .output()
        .describe("|y| above the limit"),
    Variable::boolean("clamp", vr::CLAMP)
        .parameter(Variability::Fixed)
        .start_bool(false)
        .describe("clamp y to the limit"),
    Variable::string("label", vr::LABEL)
        .parameter(Variability::Fixed)
        .start_string("first order")
        .describe("free text"),
    Variable::string("summary", vr::SUMMARY)
        .output()
        .describe("label and step count"),
];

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

    fn get_real(&self, vr: u32) -> Result<f64, FmuError> {
        Ok(match vr {
            vr::K => self.k,
            vr::TAU => self.tau,
            vr::Y0 => self.y0,
            vr::U => self.u,
            vr::Y => self.y,
            vr::K_DB => 20.0 * self.k.abs().log10(),
            vr::Y_DOT => self.y_dot,
            _ => return Err(FmuError::unknown_value_reference("Real", vr)),
        })
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
        let value = check_real_value(Self::variable(vr, fmi2_export::BaseType::Real), value)?;
        match vr {
            vr::K => self.k = value,
            vr::TAU => self.tau = value,
            vr::Y0 => self.y0 = value,
            vr::U => self.u = value,
            _ => return Err(FmuError::unknown_value_reference("Real", vr)),
        }
        Ok(())
    }

    fn get_integer(&self, vr: u32) -> Result<i32, FmuError> {
        match vr {
            vr::STEPS => Ok(self.steps),
            vr::FAULT => Ok(self.fault),
            vr::VERSION => Ok(1),
            _ => Err(FmuError::unknown_value_reference("Integer", vr)),
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), FmuError> {
        match vr {
            vr::FAULT => {
                // (the glue has checked the value against the declared range)
                self.fault = value;
                Ok(())
            }
            _ => Err(FmuError::unknown_value_reference("Integer", vr)),
        }
    }

    fn get_boolean(&self, vr: u32) -> Result<bool, FmuError> {
        match vr {
            vr::SATURATED => Ok(self.y.abs() > LIMIT),
            vr::CLAMP => Ok(self.clamp),
            _ => Err(FmuError::unknown_value_reference("Boolean", vr)),
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), FmuError> {
        match vr {
            vr::CLAMP => {
                self.clamp = value;
                Ok(())
            }
            _ => Err(FmuError::unknown_value_reference("Boolean", vr)),
        }
    }

    fn get_string(&self, vr: u32) -> Result<String, FmuError> {
        match vr {
            vr::LABEL => Ok(self.label.clone()),
            vr::SUMMARY => Ok(format!("{}: {} steps", self.label, self.steps)),
            _ => Err(FmuError::unknown_value_reference("String", vr)),
        }
    }

    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        match vr {
            vr::LABEL => {
                self.label = value.to_owned();
                Ok(())
            }
            _ => Err(FmuError::unknown_value_reference("String", vr)),
        }
    }
}
