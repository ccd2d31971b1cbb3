//! The studies over many runs or steady states: the characteristic map.

use crate::code::SystemSource;
use graphsim_core::Model;
use graphsim_core::model::Characteristic;
use graphsim_core::sim::{CharacteristicMap, HybridSystem, Overrides, RunError, SteadyError};

/// Why a study could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    #[error(
        "model `{0}` has no [characteristic] table naming its input and output shafts; add one, e.g.\n\
         [characteristic]\n\
         input = {{ speed = \"omega_p\", torque = \"pump_torque\" }}\n\
         output = {{ speed = \"omega_t\", torque = \"turbine_torque\" }}\n\
         input_speed = 280"
    )]
    NoCharacteristic(String),
    /// An input speed that is not a positive number (rad/s).
    #[error("speed {0} must be a positive number (rad/s)")]
    Speed(f64),
    #[error(transparent)]
    Overrides(#[from] RunError),
    #[error(transparent)]
    Steady(#[from] SteadyError),
}

/// The model's `[characteristic]` table, or the error that shows how to write one.
pub fn characteristic_spec(model: &Model) -> Result<Characteristic, StudyError> {
    model
        .characteristic
        .clone()
        .ok_or_else(|| StudyError::NoCharacteristic(model.name.clone()))
}

/// The input shaft's speed of a map: `speed`, else the table's `input_speed`; a positive
/// number.
pub fn input_speed(spec: &Characteristic, speed: Option<f64>) -> Result<f64, StudyError> {
    let speed = speed.unwrap_or(spec.input_speed);
    if speed.is_finite() && speed > 0.0 {
        Ok(speed)
    } else {
        Err(StudyError::Speed(speed))
    }
}

/// The steady characteristic `spec` ([`characteristic_spec`]) at `ratios` and the input
/// shaft's `speed` ([`input_speed`]), on a fresh system of `source` with the overrides'
/// parameters; the system is returned for the names and modes of the map.
pub fn characteristic(
    spec: &Characteristic,
    source: &SystemSource,
    speed: f64,
    ratios: &[f64],
    overrides: &Overrides,
) -> Result<(CharacteristicMap, Box<dyn HybridSystem + Send>), StudyError> {
    let mut system = source.make();
    overrides.set_parameters(system.as_mut())?;
    let map = graphsim_core::sim::characteristic(system.as_mut(), spec, speed, ratios)?;
    Ok((map, system))
}
