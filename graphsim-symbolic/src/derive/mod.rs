//! The branch-chord formulation, mode by mode.
//!
//! Unknowns are the primary variables: the across variable of every branch and the
//! through variable of every chord. The cutset and circuit equations give every other
//! edge variable as a signed sum of primaries. Each edge's terminal equation (a
//! transducer's two) then becomes one residual in the primaries and the derivatives of
//! the states. Algebraic primaries are eliminated by solving, preferably, each edge's
//! own equation for its own primary; a residual that constrains states only (a locked
//! clutch) removes the state it fixes; what is left is linear in the state
//! derivatives and reads `M(q) q̇ = f(q, u, t)`.
//!
//! The stages of one mode are modules, each taking the [`ModeDerivation`] so far and
//! adding its part: the residuals of the terminal equations ([`residuals`]), the
//! elimination ([`eliminate`]), M and f ([`assemble`]), the self-checks ([`checks`]),
//! outputs and guards ([`outputs`]), the Jacobians and sensitivities ([`derivatives`]),
//! and the lowering into the symbolica-free IR ([`lower`]).

mod assemble;
mod checks;
mod derivatives;
mod eliminate;
mod faults;
mod lower;
mod outputs;
mod residuals;
mod swell;
mod symbols;

pub use symbols::identical;

use crate::print::Printer;
use graphsim_core::diagnostic::Diagnostic;
use graphsim_core::equations::{Equations, Guard, InputUse, ModeEquations, ParameterValue};
use graphsim_core::expr;
use graphsim_core::{Graph, Mode, VariableKind};
use std::collections::HashMap;
use symbolica::atom::{Atom, AtomCore, Symbol};
use symbols::{Symbols, error, special_functions};

/// What the derivation adds to the outputs, what it may leave out, the sizes it may
/// reach and how it waits for symbolica's lock.
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct Options {
    /// Every edge's through and across variable as an output, besides the named ones.
    pub all_edge_variables: bool,
    /// ∂f/∂u and the outputs' derivatives by q, q̇ and u ([`IoJacobians`]) too.
    ///
    /// [`IoJacobians`]: graphsim_core::equations::IoJacobians
    pub io_jacobians: bool,
    /// No parameter sensitivities (∂f/∂p, ∂(M v)/∂p): for a run that needs none. At
    /// 10,000 stages they are about a sixth of the derivation's time.
    pub without_sensitivities: bool,
    /// Panic in the first mode's derivation, as a bug would: for the tests of the
    /// worker's boundary (`GRAPHSIM_INJECT_PANIC=derive` in the tool).
    #[doc(hidden)]
    pub inject_panic: bool,
    /// The sizes the derivation may reach: coefficients written out, equations while a
    /// mode is solved, expressions read.
    pub limits: graphsim_core::Limits,
    /// How the derivation that starts the symbolica worker waits for the machine's lock.
    pub lock: crate::LockOptions,
}

impl Options {
    /// Every edge variable among the outputs too.
    pub fn with_all_edge_variables(mut self) -> Options {
        self.all_edge_variables = true;
        self
    }

    /// The derivatives through the inputs and of the outputs too.
    pub fn with_io_jacobians(mut self) -> Options {
        self.io_jacobians = true;
        self
    }

    /// The parameter sensitivities left out ([`Equations::sensitivities_derived`]).
    ///
    /// [`Equations::sensitivities_derived`]: graphsim_core::equations::Equations::sensitivities_derived
    pub fn without_sensitivities(mut self) -> Options {
        self.without_sensitivities = true;
        self
    }

    /// Bounded by `limits` instead of the defaults.
    pub fn within(mut self, limits: graphsim_core::Limits) -> Options {
        self.limits = limits;
        self
    }

    /// Waiting for symbolica's lock as `lock` says.
    pub fn with_lock(mut self, lock: crate::LockOptions) -> Options {
        self.lock = lock;
        self
    }

    #[doc(hidden)]
    pub fn with_injected_panic(mut self) -> Options {
        self.inject_panic = true;
        self
    }
}

/// Why a derivation gave no equations.
#[derive(Debug)]
pub enum Failure {
    /// The model's fault: each diagnostic names the mode and edges.
    Model(Vec<Diagnostic>),
    /// A bug in graphsim: a stage panicked while deriving `during`.
    Panicked { during: String, message: String },
}

impl From<Vec<Diagnostic>> for Failure {
    fn from(diagnostics: Vec<Diagnostic>) -> Failure {
        Failure::Model(diagnostics)
    }
}

/// `stage()`, a panic inside it caught and said as a [`Failure::Panicked`] while deriving
/// `during` (symbolica's state is its own to keep: the worker carries on with the next
/// job, and the front ends end the run).
fn guarded<T>(
    during: impl FnOnce() -> String,
    stage: impl FnOnce() -> Result<T, Vec<Diagnostic>>,
) -> Result<T, Failure> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(stage)) {
        Ok(outcome) => outcome.map_err(Failure::Model),
        Err(panic) => Err(Failure::Panicked {
            during: during(),
            message: crate::worker::panic_message(panic.as_ref()),
        }),
    }
}

/// What the derivation of one graph shares across its modes.
struct Deriver<'g> {
    graph: &'g Graph,
    symbols: Symbols,
    printer: Printer,
    /// A user name in expressions → its internal text (modes aside: coefficients are per mode).
    names: HashMap<String, String>,
    /// Each edge's primary symbol → the edge.
    primary_edge: HashMap<Symbol, usize>,
    options: Options,
}

/// One mode's derivation as it goes from stage to stage.
struct ModeDerivation<'m> {
    mode: &'m Mode,
    /// `22=locked,flow=forward`, for messages and the IR.
    name: String,
    limits: graphsim_core::Limits,
    /// Each coefficient's internal text in this mode.
    coefficients: HashMap<String, String>,
    /// Within a mode a switch's condition has a known sign: `sign()` and `abs()` of it
    /// are fixed, which keeps each mode's equations smooth.
    sign_rules: Vec<(Atom, Atom)>,
    /// The state edges left once constraints removed theirs, in state order.
    states: Vec<usize>,
    /// States the mode holds fixed, each with its value in the remaining states.
    fixed: Vec<(usize, Atom)>,
    /// Every eliminated unknown in the states alone.
    resolved: HashMap<Symbol, Atom>,
    /// The entries of M that are not zero, as (row, column, value), and f.
    mass: Vec<(usize, usize, Atom)>,
    rhs: Vec<Atom>,
    outputs: Vec<(String, Atom)>,
    guards: Vec<(Guard, Atom)>,
}

impl ModeDerivation<'_> {
    /// A diagnostic of this mode, as the only one.
    fn fail(&self, code: &'static str, message: String) -> Vec<Diagnostic> {
        vec![error(code, format!("mode {}: {message}", self.name))]
    }

    /// `atom` with the switches' signs fixed and every eliminated unknown replaced, its
    /// size counted before it is made (an output may name many large unknowns).
    fn in_states(&self, atom: &Atom) -> Result<Atom, Vec<Diagnostic>> {
        swell::substituted(
            &self.fix_signs(atom.clone()),
            &self.resolved,
            &self.limits,
            || "the size in bytes of an output or guard written in the states".to_owned(),
        )
        .map_err(|over| self.fail("too-large", over.to_string()))
    }

    fn fix_signs(&self, atom: Atom) -> Atom {
        let mut out = atom;
        for (pattern, value) in &self.sign_rules {
            out = out.replace(pattern.clone()).with(value.clone());
        }
        out
    }
}

/// Derives the equations of every mode of a checked graph.
pub fn derive(graph: &Graph, options: &Options) -> Result<Equations, Failure> {
    let model_name = || format!("model `{}`", graph.model().name);
    let deriver = guarded(model_name, || Ok(Deriver::new(graph, options.clone())))?;
    let faults = guarded(
        || format!("the numeric checks of {}", model_name()),
        || Ok(deriver.numeric_faults()),
    )?;
    if !faults.is_empty() {
        return Err(Failure::Model(faults));
    }
    let mut modes = Vec::new();
    let mut diagnostics = Vec::new();
    for (k, mode) in graph.modes().iter().enumerate() {
        let during = || format!("mode {} of {}", mode.name(), model_name());
        let derived = guarded(during, || {
            if options.inject_panic && k == 0 {
                panic!("a panic injected for the test of the worker's boundary");
            }
            deriver.mode(mode)
        });
        match derived {
            Ok(m) => modes.push(m),
            Err(Failure::Model(d)) => diagnostics.extend(d),
            Err(panicked) => return Err(panicked),
        }
    }
    let scenario_inputs = match guarded(
        || format!("the scenario inputs of {}", model_name()),
        || deriver.scenario_inputs(),
    ) {
        Ok(inputs) => inputs,
        Err(Failure::Model(d)) => {
            diagnostics.extend(d);
            Vec::new()
        }
        Err(panicked) => return Err(panicked),
    };
    if !diagnostics.is_empty() {
        return Err(Failure::Model(diagnostics));
    }
    let model = graph.model();
    Ok(Equations {
        sensitivities_derived: !options.without_sensitivities,
        scenario_inputs,
        model: model.name.clone(),
        parameters: model
            .parameters
            .iter()
            .map(|p| ParameterValue {
                name: p.name.clone(),
                value: p.value,
                unit: p.unit.clone(),
            })
            .collect(),
        inputs: model
            .inputs
            .iter()
            .map(|input| InputUse {
                name: input.name.clone(),
                edges: model
                    .edges
                    .iter()
                    .filter(|e| {
                        e.value
                            .as_deref()
                            .and_then(|v| expr::names(v, &options.limits).ok())
                            .is_some_and(|used| used.iter().any(|n| n.name == input.name))
                    })
                    .map(|e| e.id.clone())
                    .collect(),
            })
            .collect(),
        modes,
    })
}

impl<'g> Deriver<'g> {
    fn new(graph: &'g Graph, options: Options) -> Deriver<'g> {
        let model = graph.model();
        let symbols = Symbols::new(
            model.parameters.len(),
            model.inputs.len(),
            model.edges.len(),
        );
        let (sign, abs) = special_functions();
        let mut display = HashMap::new();
        display.insert(symbols.time, "t".to_owned());
        display.insert(sign, "sign".to_owned());
        display.insert(abs, "abs".to_owned());
        for (p, s) in model.parameters.iter().zip(&symbols.parameters) {
            display.insert(*s, p.name.clone());
        }
        for (u, s) in model.inputs.iter().zip(&symbols.inputs) {
            display.insert(*s, u.name.clone());
        }
        for e in 0..model.edges.len() {
            let name = graph.variable_name(e, primary_kind(graph, e));
            display.insert(symbols.derivative[e], format!("dot_{name}"));
            display.insert(symbols.primary[e], name);
        }
        let primary_edge = symbols
            .primary
            .iter()
            .enumerate()
            .map(|(e, &s)| (s, e))
            .collect();
        let mut deriver = Deriver {
            graph,
            primary_edge,
            symbols,
            printer: Printer::new(display),
            names: HashMap::new(),
            options,
        };
        deriver.names = deriver.name_table();
        deriver
    }

    /// One mode, stage by stage.
    fn mode(&self, mode: &Mode) -> Result<ModeEquations, Vec<Diagnostic>> {
        let mut d = ModeDerivation {
            mode,
            name: mode.name(),
            limits: self.options.limits,
            coefficients: self.coefficient_texts(mode)?,
            sign_rules: Vec::new(),
            states: Vec::new(),
            fixed: Vec::new(),
            resolved: HashMap::new(),
            mass: Vec::new(),
            rhs: Vec::new(),
            outputs: Vec::new(),
            guards: Vec::new(),
        };
        let residuals = self.residuals(&d)?;
        self.sign_rules(&mut d)?;
        let residuals = residuals
            .into_iter()
            .map(|(r, owner)| (d.fix_signs(r), owner))
            .collect();
        let rows = self.reduce(&mut d, residuals)?;
        let layout = self.assemble(&mut d, rows)?;
        self.check_tellegen(&d, &layout)?;
        self.outputs(&mut d)?;
        self.guards(&mut d)?;
        let derivatives = self.derivatives(&d);
        self.check_resolved(&d)?;
        self.lower(d, &layout, derivatives)
    }
}

/// The kind of an edge's primary unknown: across for a branch, through for a chord.
fn primary_kind(graph: &Graph, e: usize) -> VariableKind {
    if graph.tree().contains(e) {
        VariableKind::Across
    } else {
        VariableKind::Through
    }
}
