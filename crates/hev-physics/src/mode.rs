//! The powertrain's operating modes: thesis Table 3.1's traction modes by TSR, plus rest and
//! the two kinds of braking. The one list of their codes and names, used by both vehicle
//! models, the DP's traces, the controller's `mode` output and the masters' time-in-mode
//! figures.

/// Operating mode of the powertrain (thesis Tables 3.1 and 3.2, plus braking and rest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Mode {
    /// Vehicle at rest.
    Standstill = 0,
    /// TSR = 0: electric motor only.
    MotorOnly = 1,
    /// 0 < TSR < 1: torque assist.
    TorqueAssist = 2,
    /// TSR = 1: engine only.
    EngineOnly = 3,
    /// TSR > 1: the engine also charges the battery.
    Charging = 4,
    /// Braking with regeneration.
    RegenerativeBraking = 5,
    /// Braking with friction brakes (and engine drag) only: thesis Table 4.1's "mechanical
    /// braking".
    FrictionBraking = 6,
}

impl Mode {
    /// Every mode, in the order of its code.
    pub const ALL: [Mode; 7] = [
        Mode::Standstill,
        Mode::MotorOnly,
        Mode::TorqueAssist,
        Mode::EngineOnly,
        Mode::Charging,
        Mode::RegenerativeBraking,
        Mode::FrictionBraking,
    ];

    /// The mode's name, as the co-simulation summaries name the time spent in it.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Standstill => "standstill",
            Mode::MotorOnly => "motor_only",
            Mode::TorqueAssist => "torque_assist",
            Mode::EngineOnly => "engine_only",
            Mode::Charging => "charging",
            Mode::RegenerativeBraking => "regenerative_braking",
            Mode::FrictionBraking => "mechanical_braking",
        }
    }

    /// The code the FMUs' `mode` outputs report.
    pub const fn code(self) -> i32 {
        self as i32
    }

    /// Every code with its mode, as the FMUs' `mode` descriptions list them: "0 standstill,
    /// 1 motor only, ...".
    pub fn code_list() -> String {
        let entries: Vec<String> = Mode::ALL
            .iter()
            .map(|m| format!("{} {}", m.code(), m.name().replace('_', " ")))
            .collect();
        entries.join(", ")
    }

    /// The traction mode of a TSR (thesis Table 3.1).
    ///
    /// ```
    /// use hev_physics::mode::Mode;
    /// assert_eq!(Mode::from_tsr(0.0), Mode::MotorOnly);
    /// assert_eq!(Mode::from_tsr(0.4), Mode::TorqueAssist);
    /// assert_eq!(Mode::from_tsr(1.0), Mode::EngineOnly);
    /// assert_eq!(Mode::from_tsr(1.5), Mode::Charging);
    /// ```
    pub fn from_tsr(tsr: f64) -> Self {
        const EPS: f64 = 1e-9;
        if tsr <= EPS {
            Mode::MotorOnly
        } else if tsr < 1.0 - EPS {
            Mode::TorqueAssist
        } else if tsr <= 1.0 + EPS {
            Mode::EngineOnly
        } else {
            Mode::Charging
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_is_in_code_order() {
        for (code, mode) in Mode::ALL.iter().enumerate() {
            assert_eq!(mode.code(), code as i32, "{mode:?}");
        }
        assert!(Mode::code_list().ends_with("5 regenerative braking, 6 mechanical braking"));
    }
}
