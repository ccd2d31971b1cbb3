//! Getting and setting variables by value reference.

use super::{Failure, Instance, Outcome, Phase};
use crate::fmi::layout::{METHODS, Role, SolverSetting};

impl Instance {
    /// Float64 values by value reference.
    pub fn get_float64(&mut self, value_references: &[u32], values: &mut [f64]) -> Outcome {
        expect_count(value_references.len(), values.len())?;
        for (vr, value) in value_references.iter().zip(values.iter_mut()) {
            let role = self.role(*vr)?;
            *value = match role {
                Role::Time => self.t,
                Role::Parameter(k) => self.system.parameters()[k],
                Role::Input(k) => self.inputs_at(self.t)[k],
                Role::Solver(SolverSetting::RelativeTolerance) => self.settings.rtol,
                Role::Solver(SolverSetting::AbsoluteTolerance) => self.settings.atol,
                Role::State(j) => match self.layout.state_outputs[j] {
                    Some(k) => self.evaluated()?.outputs[k],
                    None => self.x[j],
                },
                Role::Derivative(j) => self.evaluated()?.derivatives[j],
                Role::Output(k) => self.evaluated()?.outputs[k],
                Role::EventIndicator(k) => self.indicator(k)?,
                Role::ElementMode(_) | Role::Solver(SolverSetting::Method) => {
                    return Err(wrong_type(*vr, "Float64", role));
                }
            };
        }
        Ok(())
    }

    pub fn set_float64(&mut self, value_references: &[u32], values: &[f64]) -> Outcome {
        expect_count(value_references.len(), values.len())?;
        let mut parameters = self.system.parameters().to_vec();
        let mut parameters_changed = false;
        for (vr, &value) in value_references.iter().zip(values) {
            let role = self.role(*vr)?;
            self.may_set(*vr, role)?;
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "{} (value reference {vr}) cannot be {value}",
                    self.layout.name(role, &*self.system)
                )));
            }
            match role {
                Role::State(j) => self.x[j] = value,
                Role::Input(k) => self.u[k] = value,
                Role::Parameter(k) => {
                    parameters[k] = value;
                    parameters_changed = true;
                }
                Role::Solver(setting) if value > 0.0 => match setting {
                    SolverSetting::RelativeTolerance => self.settings.rtol = value,
                    SolverSetting::AbsoluteTolerance => self.settings.atol = value,
                    SolverSetting::Method => return Err(wrong_type(*vr, "Float64", role)),
                },
                Role::Solver(_) => {
                    return Err(Failure::error(format!(
                        "{} must be positive, not {value}",
                        self.layout.name(role, &*self.system)
                    )));
                }
                _ => return Err(wrong_type(*vr, "Float64", role)),
            }
        }
        if parameters_changed {
            self.system.set_parameters(&parameters)?;
        }
        self.point = None;
        Ok(())
    }

    /// Int32 values: the element modes.
    pub fn get_int32(&mut self, value_references: &[u32], values: &mut [i32]) -> Outcome {
        expect_count(value_references.len(), values.len())?;
        for (vr, value) in value_references.iter().zip(values.iter_mut()) {
            match self.role(*vr)? {
                Role::ElementMode(k) => *value = self.element_mode(k),
                role => return Err(wrong_type(*vr, "Int32", role)),
            }
        }
        Ok(())
    }

    /// Int64 values: the solver method (an enumeration).
    pub fn get_int64(&mut self, value_references: &[u32], values: &mut [i64]) -> Outcome {
        expect_count(value_references.len(), values.len())?;
        for (vr, value) in value_references.iter().zip(values.iter_mut()) {
            match self.role(*vr)? {
                Role::Solver(SolverSetting::Method) => {
                    *value = METHODS
                        .iter()
                        .position(|m| *m == self.settings.method)
                        .map_or(0, |k| k as i64 + 1);
                }
                role => return Err(wrong_type(*vr, "Int64", role)),
            }
        }
        Ok(())
    }

    pub fn set_int64(&mut self, value_references: &[u32], values: &[i64]) -> Outcome {
        expect_count(value_references.len(), values.len())?;
        for (vr, &value) in value_references.iter().zip(values) {
            let role = self.role(*vr)?;
            self.may_set(*vr, role)?;
            if role != Role::Solver(SolverSetting::Method) {
                return Err(wrong_type(*vr, "Int64", role));
            }
            let method = usize::try_from(value)
                .ok()
                .and_then(|k| k.checked_sub(1))
                .and_then(|k| METHODS.get(k));
            match method {
                Some(m) => self.settings.method = *m,
                None => {
                    return Err(Failure::error(format!(
                        "solver.method is 1 (rkf45), 2 (dopri5) or 3 (ros2), not {value}"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Whether the variable may be set now.
    fn may_set(&self, vr: u32, role: Role) -> Outcome {
        let name = self.layout.name(role, &*self.system);
        let before_start = [Phase::Instantiated, Phase::Initialization];
        let why = match role {
            Role::Time
            | Role::Derivative(_)
            | Role::Output(_)
            | Role::EventIndicator(_)
            | Role::ElementMode(_) => Some("the FMU calculates it".to_owned()),
            Role::State(_) if !before_start.contains(&self.phase) => Some(
                "a state is set only before initialization ends (then with fmi3SetContinuousStates)"
                    .to_owned(),
            ),
            Role::Input(_) if self.baked.is_some() => Some(format!(
                "it follows scenario `{}` inside the FMU (exported with baked inputs)",
                self.definition.scenario.unwrap_or_default()
            )),
            Role::Parameter(_) | Role::Solver(_)
                if !before_start.contains(&self.phase)
                    && !matches!(self.phase, Phase::Event | Phase::Step) =>
            {
                Some(format!(
                    "a tunable parameter is set in event or step mode, not {:?} mode",
                    self.phase
                ))
            }
            _ if self.phase == Phase::Terminated => Some("the instance has terminated".to_owned()),
            _ => None,
        };
        match why {
            Some(why) => Err(Failure::error(format!(
                "cannot set {name} (value reference {vr}): {why}"
            ))),
            None => Ok(()),
        }
    }

    fn element_mode(&self, k: usize) -> i32 {
        let (element, modes) = &self.layout.elements[k];
        self.system.modes()[self.mode]
            .element_mode(element)
            .and_then(|m| modes.iter().position(|n| n == m))
            .map_or(-1, |p| p as i32)
    }

    pub(super) fn indicator(&mut self, k: usize) -> Outcome<f64> {
        let n_out = self.system.output_names().len();
        let guards = self.system.modes()[self.mode].guards.len();
        let point = self.evaluated()?;
        // A slot the mode does not use stays away from zero: it never crosses.
        Ok(if k < guards {
            point.outputs[n_out + k]
        } else {
            1.0
        })
    }
}

pub(super) fn expect_count(value_references: usize, values: usize) -> Outcome {
    if value_references == values {
        Ok(())
    } else {
        Err(Failure::error(format!(
            "{value_references} value references but {values} values (every variable here is a scalar)"
        )))
    }
}

fn wrong_type(vr: u32, asked: &str, role: Role) -> Failure {
    let actual = match role {
        Role::ElementMode(_) => "Int32",
        Role::Solver(SolverSetting::Method) => "Int64 (an enumeration)",
        _ => "Float64",
    };
    Failure::error(format!(
        "value reference {vr} is a {actual} variable, not {asked}"
    ))
}
