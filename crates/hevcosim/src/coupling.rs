//! Which output drives which input, read from the two model descriptions.
//!
//! The system's one coupling rule (docs/fmu-interface.md, "HevSystem.ssp"): every input of one FMU is driven
//! by the output of the same name and type of the other. `scripts/hevtools/cosim.py` and
//! `scripts/build-ssp.py` apply the same rule, so no list of connections is written anywhere.

use crate::Error;
use crate::fmu::{Causality, Fmu, Kind};
use crate::values::quoted;

/// The connections of the plant and controller, in the model descriptions' order of the inputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Coupling {
    /// Plant outputs into the controller's inputs of the same names (all Real).
    pub plant_to_controller: Vec<String>,
    /// Controller Real outputs into the plant's Real inputs.
    pub controller_to_plant_real: Vec<String>,
    /// Controller Boolean outputs into the plant's Boolean inputs.
    pub controller_to_plant_boolean: Vec<String>,
}

impl Coupling {
    /// Every input of each FMU with the other's output of the same name; an input without one
    /// (or of another type) is an error naming it.
    pub fn by_name(plant: &Fmu, controller: &Fmu) -> Result<Self, Error> {
        let plant_to_controller = inputs_driven_by(controller, plant, Kind::Real)?;
        let controller_to_plant_real = inputs_driven_by(plant, controller, Kind::Real)?;
        let controller_to_plant_boolean = inputs_driven_by(plant, controller, Kind::Boolean)?;
        for (fmu, driver, kinds) in [
            (controller, plant, [Kind::Real, Kind::Real]),
            (plant, controller, [Kind::Real, Kind::Boolean]),
        ] {
            if let Some(v) = fmu
                .variables()
                .iter()
                .find(|v| v.causality == Causality::Input && !kinds.contains(&v.kind))
            {
                return Err(Error::Cosim(format!(
                    "{} input {} is of a type the coupling with {} does not carry",
                    fmu.id(),
                    quoted(&v.name),
                    driver.id()
                )));
            }
        }
        Ok(Self {
            plant_to_controller,
            controller_to_plant_real,
            controller_to_plant_boolean,
        })
    }
}

/// The `kind` inputs of `fmu`, each checked to be an output of `driver` of the same kind.
fn inputs_driven_by(fmu: &Fmu, driver: &Fmu, kind: Kind) -> Result<Vec<String>, Error> {
    let mut names = Vec::new();
    for v in fmu.variables() {
        if v.causality != Causality::Input || v.kind != kind {
            continue;
        }
        let partner = driver.variable(&v.name);
        if partner.is_none_or(|o| o.causality != Causality::Output || o.kind != kind) {
            return Err(Error::Cosim(format!(
                "{} input {} has no {} output of the same name and type to drive it",
                fmu.id(),
                quoted(&v.name),
                driver.id()
            )));
        }
        names.push(v.name.clone());
    }
    Ok(names)
}
