//! The FMU's variables and their value references, read from a system. The model
//! description (written by graphsim-codegen from the interpreted system) and the binary
//! (which reads its generated simulator) both take them from here, so the two agree by
//! construction.

use crate::sim::{HybridSystem, Method};
use std::collections::{HashMap, HashSet};

/// What one value reference stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Role {
    Time,
    /// One of the FMU's continuous states (an index into [`Layout::states`]).
    State(usize),
    /// The derivative of a continuous state.
    Derivative(usize),
    Parameter(usize),
    Input(usize),
    /// An output of the system that is not a state (an index into its outputs).
    Output(usize),
    /// One of the guard slots: in each mode, its guard of that index.
    EventIndicator(usize),
    /// The mode of one two-mode element or switch, as an index into its modes (an
    /// Int32 output).
    ElementMode(usize),
    Solver(SolverSetting),
}

/// The integrator settings a co-simulation step uses, as FMU parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverSetting {
    /// An enumeration (Int64) of [`Method`]s, numbered from 1 in [`METHODS`] order.
    Method,
    RelativeTolerance,
    AbsoluteTolerance,
}

const SOLVER_SETTINGS: [SolverSetting; 3] = [
    SolverSetting::Method,
    SolverSetting::RelativeTolerance,
    SolverSetting::AbsoluteTolerance,
];

/// Each two-mode element or switch with its modes, in the order the modes name them.
fn element_modes(modes: &[crate::sim::ModeInfo]) -> Vec<(String, Vec<String>)> {
    let mut elements: Vec<(String, Vec<String>)> = Vec::new();
    for mode in modes {
        for (element, its_mode) in &mode.elements {
            match elements.iter_mut().find(|(e, _)| e == element) {
                Some((_, list)) if !list.contains(its_mode) => list.push(its_mode.clone()),
                Some(_) => {}
                None => elements.push((element.clone(), vec![its_mode.clone()])),
            }
        }
    }
    elements
}

/// The methods a co-simulation step may use, in the order the FMU numbers them (from 1).
pub const METHODS: [Method; 4] = Method::ALL;

/// The FMU's variables for one system.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Layout {
    /// The continuous states: every state of every mode, by name, largest mode first.
    pub states: Vec<String>,
    /// For each mode, where each of its states is in [`Layout::states`].
    pub mode_states: Vec<Vec<usize>>,
    /// For each continuous state, the system output of the same name (a mode that does
    /// not have the state gives its value there).
    pub state_outputs: Vec<Option<usize>>,
    /// For each mode, the continuous states it does not have but gives a value (an
    /// output of their name): the states it holds by a constraint.
    pub held: Vec<Vec<usize>>,
    /// The system outputs that are not states, in the system's order.
    pub outputs: Vec<usize>,
    /// Each two-mode element or switch with its modes, in the order the modes name them.
    pub elements: Vec<(String, Vec<String>)>,
    /// As many as the mode with the most guards has.
    pub event_indicators: usize,
    /// The role of every value reference, indexed by it.
    pub roles: Vec<Role>,
}

impl Layout {
    pub fn of(system: &dyn HybridSystem) -> Layout {
        let modes = system.modes();
        let mut by_size: Vec<usize> = (0..modes.len()).collect();
        by_size.sort_by_key(|&m| std::cmp::Reverse(modes[m].states.len()));
        let mut states: Vec<String> = Vec::new();
        let mut position: HashMap<String, usize> = HashMap::new();
        for &m in &by_size {
            for st in &modes[m].states {
                if !position.contains_key(&st.name) {
                    position.insert(st.name.clone(), states.len());
                    states.push(st.name.clone());
                }
            }
        }
        let mode_states: Vec<Vec<usize>> = modes
            .iter()
            .map(|mode| mode.states.iter().map(|st| position[&st.name]).collect())
            .collect();
        let output_names = system.output_names();
        let output_position: HashMap<&str, usize> = output_names
            .iter()
            .enumerate()
            .map(|(k, o)| (o.as_str(), k))
            .collect();
        let state_outputs: Vec<Option<usize>> = states
            .iter()
            .map(|s| output_position.get(s.as_str()).copied())
            .collect();
        let held = mode_states
            .iter()
            .map(|own| {
                let own: HashSet<usize> = own.iter().copied().collect();
                (0..states.len())
                    .filter(|j| !own.contains(j) && state_outputs[*j].is_some())
                    .collect()
            })
            .collect();
        let outputs = (0..output_names.len())
            .filter(|&k| !position.contains_key(&output_names[k]))
            .collect::<Vec<_>>();
        let elements = element_modes(modes);
        let event_indicators = modes.iter().map(|m| m.guards.len()).max().unwrap_or(0);
        let n = states.len();
        let mut roles = vec![Role::Time];
        roles.extend((0..n).map(Role::State));
        roles.extend((0..n).map(Role::Derivative));
        roles.extend((0..system.parameter_names().len()).map(Role::Parameter));
        roles.extend((0..system.input_names().len()).map(Role::Input));
        roles.extend(outputs.iter().map(|&k| Role::Output(k)));
        roles.extend((0..event_indicators).map(Role::EventIndicator));
        roles.extend((0..elements.len()).map(Role::ElementMode));
        roles.extend(SOLVER_SETTINGS.map(Role::Solver));
        Layout {
            states,
            mode_states,
            state_outputs,
            held,
            outputs,
            elements,
            event_indicators,
            roles,
        }
    }

    /// Mode `mode`'s state vector, taken from the FMU's continuous states `x`.
    pub fn gather(&self, mode: usize, x: &[f64]) -> Vec<f64> {
        self.mode_states[mode].iter().map(|&j| x[j]).collect()
    }

    /// Writes mode `mode`'s state vector (or its rate) `q` into the FMU's `x`.
    pub fn scatter(&self, mode: usize, q: &[f64], x: &mut [f64]) {
        for (&j, v) in self.mode_states[mode].iter().zip(q) {
            x[j] = *v;
        }
    }

    pub fn role(&self, value_reference: u32) -> Option<Role> {
        self.roles.get(value_reference as usize).copied()
    }

    pub fn value_reference(&self, role: Role) -> u32 {
        self.roles
            .iter()
            .position(|r| *r == role)
            .map_or(u32::MAX, |k| k as u32)
    }

    /// The name of the variable with this role, given the system's names.
    pub fn name(&self, role: Role, system: &dyn HybridSystem) -> String {
        match role {
            Role::Time => "time".to_owned(),
            Role::State(k) => self.states[k].clone(),
            Role::Derivative(k) => format!("der({})", self.states[k]),
            Role::Parameter(k) => system.parameter_names()[k].clone(),
            Role::Input(k) => system.input_names()[k].clone(),
            Role::Output(k) => system.output_names()[k].clone(),
            Role::EventIndicator(k) => format!("guard[{k}]"),
            Role::ElementMode(k) => format!("mode.{}", self.elements[k].0),
            Role::Solver(SolverSetting::Method) => "solver.method".to_owned(),
            Role::Solver(SolverSetting::RelativeTolerance) => "solver.rtol".to_owned(),
            Role::Solver(SolverSetting::AbsoluteTolerance) => "solver.atol".to_owned(),
        }
    }
}
