//! The runtime boundary: what a simulator (generated code or the interpreted IR) gives
//! the integrators, and what it may give besides.
//!
//! [`HybridSystem`] is the basic system: its modes, names and parameters, the rate
//! `q̇` from `M q̇ = f`, and the outputs and guards. Two capabilities are traits of their
//! own, reached through the system: [`ImplicitSystem`] (M, f and the Jacobians, which
//! implicit methods and steady states need) and [`ParameterSensitivities`] (the forcing
//! of the forward sensitivity equations). Matrices cross the boundary as the values of
//! their entries in the pattern the mode's [`ModeInfo`] gives ([`Pattern`]); a caller
//! that wants them dense scatters them itself.

use crate::equations::{Direction, StateVariable};
use std::borrow::Cow;

/// What a system could not do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SystemError {
    #[error("the mass matrix is singular")]
    SingularMass,
    /// The system lacks a capability (an implicit method asked a system without
    /// Jacobians, say).
    #[error("the system does not provide {0}")]
    Unsupported(&'static str),
    #[error("mode {0} does not exist")]
    NoSuchMode(usize),
    #[error("{what} has {got} values where the system needs {expected}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A guard that touches zero without crossing it: the switch time has no
    /// sensitivity.
    #[error(
        "the guard touches zero without crossing at t = {t}: the switch time has no sensitivity"
    )]
    TangentGuard { t: f64 },
    /// A dense solve the system would need is over its limit.
    #[error("{0}")]
    OverLimit(#[from] crate::OverLimit),
}

/// Checks a slice's length against what the system needs.
// Inline: generated and interpreted systems check their arguments on every call.
#[inline]
pub fn expect_len(what: &'static str, got: usize, expected: usize) -> Result<(), SystemError> {
    if got == expected {
        Ok(())
    } else {
        Err(SystemError::Length {
            what,
            expected,
            got,
        })
    }
}

/// Where the entries of a sparse matrix are, as (row, column), in the order its values
/// are written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    pub rows: usize,
    pub columns: usize,
    pub entries: Cow<'static, [(usize, usize)]>,
}

impl Pattern {
    pub fn new(
        rows: usize,
        columns: usize,
        entries: impl Into<Cow<'static, [(usize, usize)]>>,
    ) -> Pattern {
        Pattern {
            rows,
            columns,
            entries: entries.into(),
        }
    }

    /// How many values the matrix has.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Spreads `values` (one per entry) over a row-major dense matrix.
    pub fn scatter(&self, values: &[f64], dense: &mut [f64]) {
        dense.fill(0.0);
        for (&(r, c), v) in self.entries.iter().zip(values) {
            dense[r * self.columns + c] = *v;
        }
    }

    /// `out = A x` for the matrix A of these entry values.
    pub fn times(&self, values: &[f64], x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (&(r, c), &v) in self.entries.iter().zip(values) {
            out[r] += v * x[c];
        }
    }

    /// The matrix dense, row-major.
    pub fn dense(&self, values: &[f64]) -> Vec<f64> {
        let mut dense = vec![0.0; self.rows * self.columns];
        self.scatter(values, &mut dense);
        dense
    }
}

/// The largest mode's states against the `dense_states` limit, for what factors an
/// n × n matrix at every evaluation (`what` says so in the message).
pub(crate) fn check_dense(
    modes: &[ModeInfo],
    what: &str,
    limits: &crate::Limits,
) -> Result<(), crate::OverLimit> {
    let largest = modes.iter().map(|m| m.states.len()).max().unwrap_or(0);
    limits.check("dense_states", what, largest as u64)
}

/// What the runtime needs to know about one mode.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ModeInfo {
    pub name: String,
    /// Each two-mode element or switch with its mode here.
    pub elements: Vec<(String, String)>,
    pub states: Vec<StateVariable>,
    /// The guards in the order the outputs evaluation returns them.
    pub guards: Vec<GuardInfo>,
    /// Where M's entries are ([`ImplicitSystem::mass_and_rhs`] writes them in this order).
    pub mass: Pattern,
    /// Where ∂f/∂q's entries are.
    pub jacobian: Pattern,
    /// Where ∂(M v)/∂q's entries are (none where M is constant).
    pub mass_jacobian: Pattern,
    /// Where the entries of ∂f/∂u, ∂g/∂q, ∂g/∂q̇ and ∂g/∂u are, for a system with
    /// [`InputOutputJacobians`] (empty otherwise).
    pub io: [Pattern; 4],
    /// Whether the outputs and guards read q̇ (a sample between steps then needs the
    /// rate there); true unless the system says otherwise.
    pub outputs_read_rate: bool,
}

impl ModeInfo {
    pub fn new(
        name: impl Into<String>,
        elements: Vec<(String, String)>,
        states: Vec<StateVariable>,
        guards: Vec<GuardInfo>,
    ) -> ModeInfo {
        let n = states.len();
        ModeInfo {
            name: name.into(),
            elements,
            states,
            guards,
            mass: Pattern::new(n, n, Vec::new()),
            jacobian: Pattern::new(n, n, Vec::new()),
            mass_jacobian: Pattern::new(n, n, Vec::new()),
            io: std::array::from_fn(|_| Pattern::new(0, 0, Vec::new())),
            outputs_read_rate: true,
        }
    }

    /// The same mode, its outputs and guards declared not to read q̇.
    pub fn without_rate_in_outputs(mut self) -> ModeInfo {
        self.outputs_read_rate = false;
        self
    }

    /// The same mode with the patterns of its input and output Jacobians, in
    /// [`InputOutputJacobians`] order (∂f/∂u, ∂g/∂q, ∂g/∂q̇, ∂g/∂u).
    pub fn with_io_patterns(mut self, io: [Pattern; 4]) -> ModeInfo {
        self.io = io;
        self
    }

    /// The same mode with the sparsity patterns of its matrices.
    pub fn with_patterns(
        mut self,
        mass: impl Into<Cow<'static, [(usize, usize)]>>,
        jacobian: impl Into<Cow<'static, [(usize, usize)]>>,
        mass_jacobian: impl Into<Cow<'static, [(usize, usize)]>>,
    ) -> ModeInfo {
        let n = self.states.len();
        self.mass = Pattern::new(n, n, mass);
        self.jacobian = Pattern::new(n, n, jacobian);
        self.mass_jacobian = Pattern::new(n, n, mass_jacobian);
        self
    }

    /// The mode of one two-mode element or switch here.
    pub fn element_mode(&self, element: &str) -> Option<&str> {
        crate::equations::element_mode(&self.elements, element)
    }
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct GuardInfo {
    pub element: String,
    pub to: String,
    pub direction: Direction,
}

impl GuardInfo {
    pub fn new(
        element: impl Into<String>,
        to: impl Into<String>,
        direction: Direction,
    ) -> GuardInfo {
        GuardInfo {
            element: element.into(),
            to: to.into(),
            direction,
        }
    }
}

/// Where a mode switch happened, for [`HybridSystem::after_switch`].
#[non_exhaustive]
pub struct SwitchPoint<'a> {
    pub from: usize,
    pub to: usize,
    /// The guard of mode `from` that fired.
    pub guard: usize,
    pub t: f64,
    /// True when the guard crossed zero; false when mode `from` was left at once on
    /// entry because it does not hold there (the switch time then does not move with
    /// the parameters).
    pub crossing: bool,
    /// The state just before the switch, in mode `from`'s order.
    pub before: &'a [f64],
    /// The inputs as functions of time.
    pub inputs: &'a dyn Fn(f64, &mut [f64]),
}

impl std::fmt::Debug for SwitchPoint<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SwitchPoint")
            .field("from", &self.from)
            .field("to", &self.to)
            .field("guard", &self.guard)
            .field("t", &self.t)
            .field("crossing", &self.crossing)
            .field("before", &self.before)
            .finish_non_exhaustive()
    }
}

/// A scenario input as a function of time (`Send`, so that a system holding one, such
/// as an FMU instance, can move between the threads of an importer).
pub type TimeFunction = Box<dyn Fn(f64) -> f64 + Send>;

/// A model the runtime can integrate: generated code or the interpreted IR.
pub trait HybridSystem {
    fn modes(&self) -> &[ModeInfo];
    /// Parameter names in model order: the order of [`HybridSystem::parameters`].
    fn parameter_names(&self) -> &[String];
    /// The parameter values in use, in SI units.
    fn parameters(&self) -> &[f64];
    /// Replaces every parameter value (in model order, SI units).
    fn set_parameters(&mut self, values: &[f64]) -> Result<(), SystemError>;
    /// Outputs in the order [`HybridSystem::outputs`] writes them, the same in every mode.
    fn output_names(&self) -> &[String];
    fn input_names(&self) -> &[String];
    /// Solves `M q̇ = f` in `mode`.
    fn rate(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError>;
    /// Writes the outputs, then the mode's guards, into `out`.
    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError>;
    /// A scenario input written as an expression (`{ expr = "..." }`), as a function of
    /// time with the parameters in use now.
    fn scenario_input(&self, _scenario: &str, _input: &str) -> Option<TimeFunction> {
        None
    }
    /// Adjusts the state just mapped by name into the new mode of a switch. Plain
    /// systems keep it; the sensitivity system applies the jump conditions.
    fn after_switch(
        &mut self,
        _at: &SwitchPoint<'_>,
        _state: &mut [f64],
    ) -> Result<(), SystemError> {
        Ok(())
    }
    /// M, f and the Jacobians, where the system has them.
    fn implicit(&mut self) -> Option<&mut dyn ImplicitSystem> {
        None
    }
    /// The forcing of the forward sensitivity equations, where the system has it.
    fn sensitivities(&mut self) -> Option<&mut dyn ParameterSensitivities> {
        None
    }
    /// The derivatives through the inputs and of the outputs, where the system has them.
    fn io_jacobians(&mut self) -> Option<&mut dyn InputOutputJacobians> {
        None
    }
    /// The mode with every listed element in the listed mode, if there is one.
    fn find_mode(&self, elements: &[(String, String)]) -> Option<usize> {
        self.modes().iter().position(|m| {
            elements
                .iter()
                .all(|(e, want)| m.elements.iter().any(|(me, mm)| me == e && mm == want))
        })
    }
}

/// M and f of `M q̇ = f`, and the Jacobians, each matrix as the values of its entries in
/// the pattern of the mode's [`ModeInfo`].
pub trait ImplicitSystem {
    /// Writes M's entries (in `ModeInfo::mass` order) into `m` and f into `f`.
    fn mass_and_rhs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
    ) -> Result<(), SystemError>;
    /// Writes ∂f/∂q's entries (in `ModeInfo::jacobian` order) into `df` and those of
    /// ∂(M v)/∂q with v = `qdot` (in `ModeInfo::mass_jacobian` order) into `dmv`.
    #[allow(clippy::too_many_arguments)]
    fn jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        df: &mut [f64],
        dmv: &mut [f64],
    ) -> Result<(), SystemError>;
}

/// The derivatives through the inputs and of the outputs y = g(t, q, q̇, u): with
/// M and the Jacobians of [`ImplicitSystem`] they give a linear model's every block.
pub trait InputOutputJacobians {
    /// Writes the entries of ∂f/∂u, ∂g/∂q, ∂g/∂q̇ and ∂g/∂u, one matrix after another,
    /// each in the order of its pattern in [`ModeInfo::io`], into `out`.
    #[allow(clippy::too_many_arguments)]
    fn io_jacobians(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError>;
}

/// The forcing of the forward sensitivity equations.
pub trait ParameterSensitivities {
    /// For every parameter in model order, ∂f/∂p − ∂(M v)/∂p with v = `qdot` (n values
    /// each), into `out`.
    fn parameter_derivatives(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError>;
}

/// `values` as an array of exactly `N`, or the length error naming `what`.
pub fn array<'a, const N: usize>(
    what: &'static str,
    values: &'a [f64],
) -> Result<&'a [f64; N], SystemError> {
    <&[f64; N]>::try_from(values).map_err(|_| SystemError::Length {
        what,
        expected: N,
        got: values.len(),
    })
}

/// `values` as a mutable array of exactly `N`, or the length error naming `what`.
pub fn array_mut<'a, const N: usize>(
    what: &'static str,
    values: &'a mut [f64],
) -> Result<&'a mut [f64; N], SystemError> {
    let got = values.len();
    <&mut [f64; N]>::try_from(values).map_err(|_| SystemError::Length {
        what,
        expected: N,
        got,
    })
}

/// The first `N` of `values` as a mutable array (a buffer sized for the largest mode),
/// or the length error naming `what`.
pub fn prefix_mut<'a, const N: usize>(
    what: &'static str,
    values: &'a mut [f64],
) -> Result<&'a mut [f64; N], SystemError> {
    let got = values.len();
    values
        .get_mut(..N)
        .and_then(|v| <&mut [f64; N]>::try_from(v).ok())
        .ok_or(SystemError::Length {
            what,
            expected: N,
            got,
        })
}

/// A rate that came out finite, or a singular mass matrix (a zero pivot divides to
/// infinity).
// Inline: generated code in another crate calls this at the end of every rate
// evaluation, where a call costs as much as the check (about 36 instructions a call
// for the torque converter's four states, callgrind).
#[inline]
pub fn finite_rate(rate: &[f64]) -> Result<(), SystemError> {
    if rate.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(SystemError::SingularMass)
    }
}

/// A boxed system is a system (the CLI and the embedding API hold systems chosen at run
/// time).
impl<S: HybridSystem + ?Sized> HybridSystem for Box<S> {
    fn modes(&self) -> &[ModeInfo] {
        (**self).modes()
    }
    fn parameter_names(&self) -> &[String] {
        (**self).parameter_names()
    }
    fn parameters(&self) -> &[f64] {
        (**self).parameters()
    }
    fn set_parameters(&mut self, values: &[f64]) -> Result<(), SystemError> {
        (**self).set_parameters(values)
    }
    fn output_names(&self) -> &[String] {
        (**self).output_names()
    }
    fn input_names(&self) -> &[String] {
        (**self).input_names()
    }
    fn rate(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError> {
        (**self).rate(mode, t, q, u, qdot)
    }
    fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        u: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        (**self).outputs(mode, t, q, qdot, u, out)
    }
    fn scenario_input(&self, scenario: &str, input: &str) -> Option<TimeFunction> {
        (**self).scenario_input(scenario, input)
    }
    fn after_switch(&mut self, at: &SwitchPoint<'_>, state: &mut [f64]) -> Result<(), SystemError> {
        (**self).after_switch(at, state)
    }
    fn implicit(&mut self) -> Option<&mut dyn ImplicitSystem> {
        (**self).implicit()
    }
    fn sensitivities(&mut self) -> Option<&mut dyn ParameterSensitivities> {
        (**self).sensitivities()
    }
    fn io_jacobians(&mut self) -> Option<&mut dyn InputOutputJacobians> {
        (**self).io_jacobians()
    }
    fn find_mode(&self, elements: &[(String, String)]) -> Option<usize> {
        (**self).find_mode(elements)
    }
}
