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

use crate::print::{Printer, Style};
use crate::tape;
use graphsim_core::diagnostic::{Diagnostic, EdgeField, Place};
use graphsim_core::equations::{
    Direction, Entry, Equations, Guard, InputUse, Layout, ModeEquations, ModeTapes,
    NamedExpression, ParameterValue, ScenarioInput, Sensitivity, SparseMatrix, StateVariable,
};
use graphsim_core::expr::{self, TokenClass};
use graphsim_core::{CoefficientValue, EdgeKind, Graph, Mode, TransducerKind, VariableKind};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::sync::OnceLock;
use symbolica::atom::{Atom, AtomCore, AtomView, EvaluationInfo, Symbol, SymbolBuilder};

/// What the derivation adds to the outputs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Options {
    /// Every edge's through and across variable as an output, besides the named ones.
    pub all_edge_variables: bool,
}

/// graphsim's `sign` and `abs`, with the derivatives symbolica needs (sign' = 0 almost
/// everywhere, abs' = sign) and their numeric evaluation.
fn special_functions() -> (Symbol, Symbol) {
    static FUNCTIONS: OnceLock<(Symbol, Symbol)> = OnceLock::new();
    *FUNCTIONS.get_or_init(|| {
        let sign = SymbolBuilder::new(symbolica::wrap_symbol!("gs_sign"))
            .with_derivative_function(|_, _, out| {
                out.to_num(0);
            })
            .with_evaluation_info(
                EvaluationInfo::new().register(|x: &[f64]| graphsim_core::equations::sign(x[0])),
            )
            .build()
            .expect("gs_sign is defined once");
        let abs = SymbolBuilder::new(symbolica::wrap_symbol!("gs_abs"))
            .with_derivative_function(move |view, _, out| {
                if let AtomView::Fun(f) = view {
                    **out = symbolica::function!(sign, f.get(0));
                }
            })
            .with_evaluation_info(EvaluationInfo::new().register(|x: &[f64]| x[0].abs()))
            .build()
            .expect("gs_abs is defined once");
        (sign, abs)
    })
}

/// Every symbol the derivation of one graph uses.
struct Symbols {
    time: Symbol,
    parameters: Vec<Symbol>,
    inputs: Vec<Symbol>,
    /// The primary unknown of each edge: its across variable if a branch, its through variable if a chord.
    primary: Vec<Symbol>,
    /// Its time derivative.
    derivative: Vec<Symbol>,
}

fn var(s: Symbol) -> Atom {
    Atom::var(s)
}

fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(code, message)
}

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

/// Derives the equations of every mode of a checked graph.
pub fn derive(graph: &Graph, options: Options) -> Result<Equations, Vec<Diagnostic>> {
    let deriver = Deriver::new(graph, options);
    let mut modes = Vec::new();
    let mut diagnostics = Vec::new();
    for mode in graph.modes() {
        match deriver.mode(&mode) {
            Ok(m) => modes.push(m),
            Err(d) => diagnostics.extend(d),
        }
    }
    let scenario_inputs = deriver.scenario_inputs().unwrap_or_else(|d| {
        diagnostics.extend(d);
        Vec::new()
    });
    if !diagnostics.is_empty() {
        return Err(diagnostics);
    }
    let model = &graph.model;
    Ok(Equations {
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
                            .and_then(|v| expr::names(v).ok())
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
        let model = &graph.model;
        let symbol = |name: String| symbolica::symbol!(&name);
        let symbols = Symbols {
            time: symbol("gs_t".to_owned()),
            parameters: (0..model.parameters.len())
                .map(|i| symbol(format!("gs_p{i}")))
                .collect(),
            inputs: (0..model.inputs.len())
                .map(|i| symbol(format!("gs_u{i}")))
                .collect(),
            primary: (0..model.edges.len())
                .map(|e| symbol(format!("gs_x{e}")))
                .collect(),
            derivative: (0..model.edges.len())
                .map(|e| symbol(format!("gs_v{e}")))
                .collect(),
        };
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
            let kind = if graph.tree.contains(e) {
                VariableKind::Across
            } else {
                VariableKind::Through
            };
            let name = graph.variable_name(e, kind);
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

    fn name_table(&self) -> HashMap<String, String> {
        let model = &self.graph.model;
        let mut names = HashMap::new();
        names.insert(expr::TIME.to_owned(), "gs_t".to_owned());
        for (i, p) in model.parameters.iter().enumerate() {
            names.insert(p.name.clone(), format!("gs_p{i}"));
        }
        for (i, u) in model.inputs.iter().enumerate() {
            names.insert(u.name.clone(), format!("gs_u{i}"));
        }
        for e in 0..model.edges.len() {
            for kind in [VariableKind::Through, VariableKind::Across] {
                names.insert(
                    self.graph.edge_variable_name(e, kind),
                    self.variable_text(e, kind, false),
                );
            }
        }
        for v in &model.variables {
            let e = self.graph.edge_index(&v.edge).expect("checked");
            names.insert(v.name.clone(), self.variable_text(e, v.variable, false));
        }
        names
    }

    /// An edge variable (or its derivative) as a signed sum of primaries.
    fn variable_text(&self, e: usize, kind: VariableKind, derivative: bool) -> String {
        let prefix = if derivative { "gs_v" } else { "gs_x" };
        let terms = self.graph.in_primary_terms(e, kind);
        if terms.is_empty() {
            return "(0)".to_owned();
        }
        let mut text = String::from("(");
        for (i, (p, sign)) in terms.iter().enumerate() {
            match (i, *sign) {
                (0, s) if s < 0 => text.push('-'),
                (0, _) => {}
                (_, s) if s < 0 => text.push_str(" - "),
                _ => text.push_str(" + "),
            }
            text.push_str(&format!("{prefix}{p}"));
        }
        text.push(')');
        text
    }

    /// The internal text of a user expression in a mode: every name replaced, numbers exact.
    fn text(&self, source: &str, coefficients: &HashMap<String, String>) -> Result<String, String> {
        let mut unknown = None;
        let out = expr::rewrite(source, |class, token| match class {
            TokenClass::Number | TokenClass::Function => internal_token(class, token),
            TokenClass::Name => {
                if let Some(text) = coefficients.get(token).or_else(|| self.names.get(token)) {
                    text.clone()
                } else {
                    unknown.get_or_insert_with(|| token.to_owned());
                    "0".to_owned()
                }
            }
        })
        .map_err(|e| e.to_string())?;
        match unknown {
            Some(name) => Err(format!("`{name}` is not defined in this mode")),
            None => Ok(out),
        }
    }

    fn parse(&self, text: &str) -> Result<Atom, String> {
        symbolica::try_parse!(text).map_err(|e| format!("symbolica cannot read `{text}`: {e}"))
    }

    /// Each coefficient's internal text in a mode, in parentheses, nested ones expanded.
    fn coefficient_texts(&self, mode: &Mode) -> Result<HashMap<String, String>, Vec<Diagnostic>> {
        let model = &self.graph.model;
        let mut done: HashMap<String, String> = HashMap::new();
        let mut diagnostics = Vec::new();
        // Coefficients may name each other (validation rules out circles): resolve in rounds.
        let mut pending: Vec<usize> = (0..model.coefficients.len()).collect();
        while !pending.is_empty() {
            let before = pending.len();
            pending.retain(|&i| {
                let c = &model.coefficients[i];
                let source = match &c.value {
                    CoefficientValue::Fixed(text) => text.as_str(),
                    CoefficientValue::PerMode { switch, values } => {
                        let current = mode
                            .elements
                            .iter()
                            .find(|(e, _)| e == switch)
                            .map(|(_, m)| m.as_str());
                        match values.iter().find(|(m, _)| Some(m.as_str()) == current) {
                            Some((_, text)) => text.as_str(),
                            None => {
                                diagnostics.push(
                                    error(
                                        "coefficient-mode",
                                        format!(
                                            "coefficient `{}` has no expression for this mode",
                                            c.name
                                        ),
                                    )
                                    .at(Place::Coefficient(i, None)),
                                );
                                return false;
                            }
                        }
                    }
                };
                let needs_pending = expr::names(source).is_ok_and(|used| {
                    used.iter().any(|n| {
                        model.coefficients.iter().any(|o| o.name == n.name)
                            && !done.contains_key(&n.name)
                    })
                });
                if needs_pending {
                    return true;
                }
                match self.text(source, &done) {
                    Ok(text) => {
                        done.insert(c.name.clone(), format!("({text})"));
                    }
                    Err(message) => diagnostics.push(
                        error(
                            "expression",
                            format!("coefficient `{}`: `{source}`: {message}", c.name),
                        )
                        .at(Place::Coefficient(i, None)),
                    ),
                }
                false
            });
            if pending.len() == before {
                break;
            }
        }
        if diagnostics.is_empty() {
            Ok(done)
        } else {
            Err(diagnostics)
        }
    }

    fn mode(&self, mode: &Mode) -> Result<ModeEquations, Vec<Diagnostic>> {
        let coefficients = self.coefficient_texts(mode)?;
        let graph = self.graph;
        let model = &graph.model;
        let mode_name = mode.name();
        let fail = |code: &'static str, message: String| {
            vec![error(code, format!("mode {mode_name}: {message}"))]
        };

        // Residuals of every terminal equation, each with the edge whose equation it is.
        let mut residuals: Vec<(Atom, usize)> = Vec::new();
        let mut problems = Vec::new();
        let a = |e: usize| self.variable_text(e, VariableKind::Across, false);
        let t = |e: usize| self.variable_text(e, VariableKind::Through, false);
        let da = |e: usize| self.variable_text(e, VariableKind::Across, true);
        let dt = |e: usize| self.variable_text(e, VariableKind::Through, true);
        let value = |e: usize| -> Result<String, Box<Diagnostic>> {
            let edge = &model.edges[e];
            let source = edge.value.as_deref().unwrap_or("0");
            self.text(source, &coefficients)
                .map(|v| format!("({v})"))
                .map_err(|m| {
                    Box::new(
                        error(
                            "expression",
                            format!("edge {} value `{source}`: {m}", edge.id),
                        )
                        .edges([edge.id.as_str()])
                        .at(Place::Edge(e, EdgeField::Value)),
                    )
                })
        };
        for (e, kind) in graph.kinds.iter().enumerate() {
            let v = match kind {
                EdgeKind::Joint | EdgeKind::Port => String::new(),
                _ => match value(e) {
                    Ok(v) => v,
                    Err(d) => {
                        problems.push(*d);
                        continue;
                    }
                },
            };
            let text = match kind {
                EdgeKind::AcrossStorage => format!("{} - {v}*{}", t(e), da(e)),
                EdgeKind::ThroughStorage => format!("{} - {v}*{}", a(e), dt(e)),
                EdgeKind::Spring => format!("{} - {v}*{}", dt(e), a(e)),
                EdgeKind::Damper => format!("{} - {v}*{}", t(e), a(e)),
                EdgeKind::Resistor => format!("{} - {v}*{}", a(e), t(e)),
                EdgeKind::Loss => match model.edges[e].gives {
                    Some(VariableKind::Through) => format!("{} - {v}", t(e)),
                    _ => format!("{} - {v}", a(e)),
                },
                EdgeKind::ThroughDriver => format!("{} - {v}", t(e)),
                EdgeKind::AcrossDriver => format!("{} - {v}", a(e)),
                EdgeKind::Joint => t(e),
                EdgeKind::Port => continue,
                EdgeKind::OneWayClutch => match mode_of(mode, &model.edges[e].id) {
                    Some("locked") => a(e),
                    _ => t(e),
                },
            };
            match self.parse(&text) {
                Ok(atom) => residuals.push((atom, e)),
                Err(m) => problems.push(error("symbolica", m)),
            }
        }
        for tr in &model.transducers {
            let pa = graph.edge_index(&tr.edges[0]).expect("checked");
            let pb = graph.edge_index(&tr.edges[1]).expect("checked");
            let n = match self.text(&tr.value, &coefficients) {
                Ok(n) => format!("({n})"),
                Err(m) => {
                    problems.push(error(
                        "expression",
                        format!("transducer `{}` value `{}`: {m}", tr.id, tr.value),
                    ));
                    continue;
                }
            };
            let pair = match tr.kind().expect("checked") {
                TransducerKind::Transformer | TransducerKind::ModulatedTransformer => [
                    (format!("{} - {n}*{}", a(pb), a(pa)), pb),
                    (format!("{} + {n}*{}", t(pa), t(pb)), pa),
                ],
                TransducerKind::Gyrator => [
                    (format!("{} - {n}*{}", a(pa), t(pb)), pa),
                    (format!("{} + {n}*{}", a(pb), t(pa)), pb),
                ],
                TransducerKind::InertialCoupling => [
                    (format!("{} - {n}*{}", t(pa), dt(pb)), pa),
                    (format!("{} - {n}*{}", a(pb), da(pa)), pb),
                ],
            };
            for (text, owner) in pair {
                match self.parse(&text) {
                    Ok(atom) => residuals.push((atom, owner)),
                    Err(m) => problems.push(error("symbolica", m)),
                }
            }
        }
        if !problems.is_empty() {
            return Err(problems);
        }

        // Within a mode a switch's condition has a known sign: sign() and abs() of it are
        // fixed, which keeps each mode's equations smooth.
        let mut sign_rules: Vec<(Atom, Atom)> = Vec::new();
        let (sign, abs) = special_functions();
        for s in &model.switches {
            let positive = mode_of(mode, &s.name) == Some(s.modes[0].as_str());
            let c = self
                .text(&s.condition, &coefficients)
                .and_then(|text| self.parse(&text))
                .map_err(|m| fail("expression", format!("switch `{}` condition: {m}", s.name)))?;
            let unit = Atom::num(if positive { 1 } else { -1 });
            sign_rules.push((symbolica::function!(sign, &c), unit.clone()));
            sign_rules.push((symbolica::function!(abs, &c), &unit * &c));
        }
        let fix_signs = |atom: Atom| -> Atom {
            let mut out = atom;
            for (pattern, value) in &sign_rules {
                out = out.replace(pattern.clone()).with(value.clone());
            }
            out
        };
        for r in &mut residuals {
            r.0 = fix_signs(r.0.clone());
        }

        // States: the differentiated primaries; the others are algebraic unknowns.
        let mut states: Vec<usize> = graph.states().into_iter().map(|s| s.edge).collect();
        let is_state: HashSet<usize> = states.iter().copied().collect();
        let mut algebraic: BTreeSet<usize> = (0..model.edges.len())
            .filter(|e| !is_state.contains(e))
            .collect();
        let mut solutions: Vec<(Symbol, Atom)> = Vec::new();
        let mut fixed: Vec<(usize, Atom)> = Vec::new();
        let mut open = Residuals::new(residuals);

        loop {
            self.eliminate(&mut open, &mut algebraic, &mut solutions);
            // A residual in the states alone constrains them: solve it for a state.
            let unknown: HashSet<Symbol> = algebraic
                .iter()
                .map(|&e| self.symbols.primary[e])
                .chain(states.iter().map(|&e| self.symbols.derivative[e]))
                .collect();
            let constraint = open.live().find(|&k| !mentions_any(open.atom(k), &unknown));
            let Some(k) = constraint else { break };
            let (r, owner) = open.remove(k);
            let chosen = states.iter().rev().copied().find(|&s| {
                let x = self.symbols.primary[s];
                let coef = r.derivative(x);
                !coef.is_zero() && !coef.contains_symbol(x)
            });
            let Some(s) = chosen else {
                if r.expand().is_zero() {
                    continue;
                }
                return Err(fail(
                    "unsolvable-constraint",
                    format!(
                        "the equation of edge {} constrains the states in a way graphsim cannot solve: {}",
                        model.edges[owner].id,
                        self.printer.print(&r, Style::Plain)
                    ),
                ));
            };
            let x = self.symbols.primary[s];
            let coef = r.derivative(x);
            let rest = r.replace(var(x)).with(Atom::num(0));
            let solution = -(rest / coef);
            let inputs: HashSet<Symbol> = self.symbols.inputs.iter().copied().collect();
            if mentions_any(&solution, &inputs) {
                // The state would follow an input whose rate nobody gives.
                let storage = self.storage_of(s);
                let ids = [
                    model.edges[owner].id.as_str(),
                    model.edges[storage].id.as_str(),
                ];
                return Err(vec![
                    error(
                        "singular-mode",
                        format!(
                            "mode {mode_name}: edge {} fixes the state of storage edge {} to an input, whose \
                             time derivative the equations would need; the mode is structurally singular",
                            ids[0], ids[1]
                        ),
                    )
                    .edges(ids)
                    .help("put a resistance (or a damper) between the driver and the storage element"),
                ]);
            }
            // Its derivative along the motion: Σ ∂/∂q_j · q̇_j + ∂/∂t.
            let mut rate = solution.derivative(self.symbols.time);
            for &j in &states {
                if j != s {
                    rate += solution.derivative(self.symbols.primary[j])
                        * var(self.symbols.derivative[j]);
                }
            }
            open.substitute(x, &solution);
            open.substitute(self.symbols.derivative[s], &rate);
            solutions.push((self.symbols.derivative[s], rate));
            solutions.push((x, solution.clone()));
            fixed.push((s, solution));
            states.retain(|&e| e != s);
        }

        // What is left must be one equation per state, linear in the derivatives.
        let left: HashSet<Symbol> = open
            .live()
            .flat_map(|k| open.atom(k).get_all_symbols(false))
            .collect();
        let leftover: Vec<usize> = algebraic
            .iter()
            .copied()
            .filter(|&e| left.contains(&self.symbols.primary[e]))
            .collect();
        let open = open.into_list();
        if !leftover.is_empty() || open.len() != states.len() {
            let ids: Vec<&str> = leftover
                .iter()
                .map(|&e| model.edges[e].id.as_str())
                .collect();
            let storage: Vec<&str> = states.iter().map(|&e| model.edges[e].id.as_str()).collect();
            return Err(vec![
                error(
                    "singular-mode",
                    format!(
                        "mode {mode_name}: the equations do not reduce to one per state ({} equations for {} states{}); \
                         the mode is structurally singular",
                        open.len(),
                        states.len(),
                        if ids.is_empty() { String::new() } else { format!(", with unknowns of edges {} left over", ids.join(", ")) }
                    ),
                )
                .edges(ids.iter().chain(&storage).copied())
                .help("two storage elements that the mode makes one body (or one loop) must be merged into one"),
            ]);
        }
        // Every solution in the states alone, later ones first (each names only unknowns
        // solved after it), so that substituting is one pass per expression.
        let mut resolved: HashMap<Symbol, Atom> = HashMap::with_capacity(solutions.len());
        for (y, value) in solutions.iter().rev() {
            let value = substitute_map(value, &resolved);
            resolved.insert(*y, value);
        }
        let substitute_all =
            |atom: &Atom| -> Atom { substitute_map(&fix_signs(atom.clone()), &resolved) };

        let n = states.len();
        let state_position: HashMap<Symbol, usize> = states
            .iter()
            .enumerate()
            .map(|(i, &s)| (self.symbols.primary[s], i))
            .collect();
        let derivative_position: HashMap<Symbol, usize> = states
            .iter()
            .enumerate()
            .map(|(i, &s)| (self.symbols.derivative[s], i))
            .collect();
        // Each state gets the equation of its own edge where there is one.
        let own_row: HashMap<usize, usize> =
            states.iter().enumerate().map(|(i, &s)| (s, i)).collect();
        let mut rows: Vec<Option<Atom>> = vec![None; n];
        let mut rest_rows = Vec::new();
        for (r, owner) in open {
            match own_row.get(&owner) {
                Some(&i) if rows[i].is_none() => rows[i] = Some(r),
                _ => rest_rows.push(r),
            }
        }
        let mut free: BTreeSet<usize> = (0..n).filter(|&i| rows[i].is_none()).collect();
        for r in rest_rows {
            let mentioned = positions_in(&r, &derivative_position);
            let i = mentioned
                .into_iter()
                .find(|i| {
                    free.contains(i) && !r.derivative(self.symbols.derivative[states[*i]]).is_zero()
                })
                .or_else(|| free.first().copied())
                .expect("as many rows as states");
            free.remove(&i);
            rows[i] = Some(r);
        }
        let rows: Vec<Atom> = rows.into_iter().map(|r| r.expect("filled")).collect();
        let derivative_symbols: Vec<Symbol> =
            states.iter().map(|&s| self.symbols.derivative[s]).collect();
        // M entry by entry: only the derivatives a row mentions.
        let mut mass: Vec<(usize, usize, Atom)> = Vec::new();
        let mut rhs: Vec<Atom> = Vec::with_capacity(n);
        for (i, r) in rows.iter().enumerate() {
            let mut at_rest = r.clone();
            for j in positions_in(r, &derivative_position) {
                let d = derivative_symbols[j];
                let m = r.derivative(d);
                if !positions_in(&m, &derivative_position).is_empty() {
                    return Err(fail(
                        "nonlinear-derivatives",
                        format!(
                            "an equation is not linear in the state derivatives: {}",
                            self.printer.print(r, Style::Plain)
                        ),
                    ));
                }
                at_rest = at_rest.replace(var(d)).with(Atom::num(0));
                if !m.is_zero() {
                    mass.push((i, j, m));
                }
            }
            rhs.push(-at_rest);
        }

        let layout = Layout {
            states: n,
            inputs: model.inputs.len(),
            parameters: model.parameters.len(),
        };
        let layout_atoms: Vec<Atom> = std::iter::once(var(self.symbols.time))
            .chain(states.iter().map(|&s| var(self.symbols.primary[s])))
            .chain(derivative_symbols.iter().map(|&d| var(d)))
            .chain(self.symbols.inputs.iter().map(|&u| var(u)))
            .chain(self.symbols.parameters.iter().map(|&p| var(p)))
            .collect();
        let probe = probe_point(layout, model);

        // M at the probe point, once: it decides each row's sign (diagonal positive) and,
        // since negating rows keeps the rank, the full-rank self-check.
        let entries: Vec<Atom> = entry_values(&mass).collect();
        let m_values = tape::build(&entries, &layout_atoms, &probe)
            .map(|tape| tape.evaluate_alloc(&probe))
            .map_err(|m| fail("symbolica", m))?;
        let negative: HashSet<usize> = mass
            .iter()
            .zip(&m_values)
            .filter(|((i, j, _), v)| i == j && **v < 0.0)
            .map(|((i, _, _), _)| *i)
            .collect();
        for (i, _, m) in &mut mass {
            if negative.contains(i) {
                *m = -m.clone();
            }
        }
        for &i in &negative {
            rhs[i] = -rhs[i].clone();
        }

        // Self-check: the mass matrix has full rank.
        let numeric: Vec<(usize, usize, f64)> = mass
            .iter()
            .zip(&m_values)
            .map(|((i, j, _), v)| (*i, *j, *v))
            .collect();
        let rank = sparse_rank(n, &numeric);
        if rank < n {
            let ids: Vec<&str> = states.iter().map(|&s| model.edges[s].id.as_str()).collect();
            return Err(vec![
                error(
                    "singular-mass-matrix",
                    format!("mode {mode_name}: the mass matrix has rank {rank} for {n} states; the states are not independent"),
                )
                .edges(ids),
            ]);
        }

        // Self-check: Tellegen's theorem, Σ across·through = 0 identically.
        let power_text = (0..model.edges.len())
            .map(|e| format!("{}*{}", a(e), t(e)))
            .collect::<Vec<_>>()
            .join(" + ");
        let power = self
            .parse(if power_text.is_empty() {
                "0"
            } else {
                &power_text
            })
            .map_err(|m| fail("symbolica", m))?;
        let power = substitute_all(&power).expand();
        if !power.is_zero() {
            return Err(fail(
                "tellegen",
                format!(
                    "Tellegen's theorem fails: the powers sum to {}",
                    self.printer.print(&power, Style::Plain)
                ),
            ));
        }

        // Outputs: named variables, the model's outputs, and on request every edge variable.
        let mut output_names: Vec<(String, String)> = model
            .variables
            .iter()
            .map(|v| (v.name.clone(), v.name.clone()))
            .chain(
                model
                    .outputs
                    .iter()
                    .map(|o| (o.name.clone(), o.expression.clone())),
            )
            .collect();
        let mut named: HashSet<String> = output_names.iter().map(|(n, _)| n.clone()).collect();
        // Every state of every mode is an output, so that the runtime can carry the state
        // across a mode switch by name (a state a mode holds fixed comes out at its value).
        let state_outputs: Vec<(String, String)> = graph
            .states()
            .into_iter()
            .filter(|st| named.insert(st.name.clone()))
            .map(|st| {
                let name = graph.edge_variable_name(st.edge, st.variable);
                (st.name, name)
            })
            .collect();
        let at = model.variables.len();
        output_names.splice(at..at, state_outputs);
        if self.options.all_edge_variables {
            for e in 0..model.edges.len() {
                for kind in [VariableKind::Through, VariableKind::Across] {
                    let name = graph.edge_variable_name(e, kind);
                    if named.insert(name.clone()) {
                        output_names.push((name.clone(), name));
                    }
                }
            }
        }
        let mut outputs = Vec::with_capacity(output_names.len());
        for (name, source) in &output_names {
            let atom = self
                .text(source, &coefficients)
                .and_then(|text| self.parse(&text))
                .map_err(|m| fail("expression", format!("output `{name}`: {m}")))?;
            outputs.push((name.clone(), substitute_all(&atom)));
        }
        // The power balance, for checking a trajectory: the energy stored, the power the
        // drivers deliver and the power the dissipators take (dE/dt = in − lost).
        let (mut stored, mut delivered, mut lost) = (Vec::new(), Vec::new(), Vec::new());
        for (e, kind) in graph.kinds.iter().enumerate() {
            let v = || value(e).map_err(|d| vec![*d]);
            match kind {
                EdgeKind::AcrossStorage => stored.push(format!("{}*{}^2/2", v()?, a(e))),
                EdgeKind::ThroughStorage => stored.push(format!("{}*{}^2/2", v()?, t(e))),
                EdgeKind::Spring => stored.push(format!("{}^2/(2*{})", t(e), v()?)),
                EdgeKind::ThroughDriver | EdgeKind::AcrossDriver => {
                    delivered.push(format!("-{}*{}", a(e), t(e)))
                }
                EdgeKind::Damper | EdgeKind::Resistor | EdgeKind::Loss => {
                    lost.push(format!("{}*{}", a(e), t(e)))
                }
                _ => {}
            }
        }
        for tr in &model.transducers {
            if tr.kind() == Some(TransducerKind::InertialCoupling) {
                let pa = graph.edge_index(&tr.edges[0]).expect("checked");
                let pb = graph.edge_index(&tr.edges[1]).expect("checked");
                let c = self
                    .text(&tr.value, &coefficients)
                    .map_err(|m| fail("expression", m))?;
                stored.push(format!("({c})*{}*{}", a(pa), t(pb)));
            }
        }
        for (name, terms) in [
            ("stored_energy", stored),
            ("power_in", delivered),
            ("power_lost", lost),
        ] {
            if named.contains(name) || self.names.contains_key(name) {
                continue;
            }
            let text = if terms.is_empty() {
                "0".to_owned()
            } else {
                terms.join(" + ")
            };
            let atom = self.parse(&text).map_err(|m| fail("symbolica", m))?;
            outputs.push((name.to_owned(), substitute_all(&atom)));
        }

        // Guards: where a two-mode element or a switch changes mode.
        let mut guards: Vec<(Guard, Atom)> = Vec::new();
        for (e, kind) in graph.kinds.iter().enumerate() {
            if *kind != EdgeKind::OneWayClutch {
                continue;
            }
            let id = &model.edges[e].id;
            let tolerance = value(e).map_err(|d| vec![*d])?;
            let locked = mode_of(mode, id) == Some("locked");
            let (text, to, direction, description) = if locked {
                (
                    format!("{} - {tolerance}", t(e)),
                    "free",
                    Direction::Falling,
                    format!("edge {id} unlocks when its reaction falls below the tolerance"),
                )
            } else {
                (
                    a(e),
                    "locked",
                    Direction::Rising,
                    format!("edge {id} locks again when its across variable rises back to zero"),
                )
            };
            let atom = self.parse(&text).map_err(|m| fail("symbolica", m))?;
            guards.push((
                Guard {
                    element: id.clone(),
                    to: to.to_owned(),
                    expression: String::new(),
                    direction,
                    description,
                },
                substitute_all(&atom),
            ));
        }
        for s in &model.switches {
            let first = mode_of(mode, &s.name) == Some(s.modes[0].as_str());
            let atom = self
                .text(&s.condition, &coefficients)
                .and_then(|text| self.parse(&text))
                .map_err(|m| fail("expression", m))?;
            let (to, direction) = if first {
                (&s.modes[1], Direction::Falling)
            } else {
                (&s.modes[0], Direction::Rising)
            };
            guards.push((
                Guard {
                    element: s.name.clone(),
                    to: to.clone(),
                    expression: String::new(),
                    direction,
                    description: format!(
                        "switch `{}` goes {to} when `{}` crosses zero",
                        s.name, s.condition
                    ),
                },
                substitute_all(&atom),
            ));
        }

        // Derivatives, entry by entry where the variable occurs.
        let state_symbols: Vec<Symbol> = states.iter().map(|&s| self.symbols.primary[s]).collect();
        let jacobian = sparse_derivatives(&rhs, &state_symbols, &state_position);
        let mut mass_times_rate: Vec<Atom> = vec![Atom::num(0); n];
        for (i, j, m) in &mass {
            mass_times_rate[*i] += m * var(derivative_symbols[*j]);
        }
        let mass_jacobian = sparse_derivatives(&mass_times_rate, &state_symbols, &state_position);
        let parameter_position: HashMap<Symbol, usize> = self
            .symbols
            .parameters
            .iter()
            .enumerate()
            .map(|(i, &p)| (p, i))
            .collect();
        // For each parameter the equations read: ∂f/∂p, ∂(M v)/∂p by row and ∂M/∂p by entry.
        let mut by_parameter: BTreeMap<usize, ParameterDerivatives> = BTreeMap::new();
        let mut by_row =
            |rows: &[Atom], column: fn(&mut ParameterDerivatives) -> &mut Vec<(usize, Atom)>| {
                for (i, x) in rows.iter().enumerate() {
                    for k in positions_in(x, &parameter_position) {
                        let d = x.derivative(self.symbols.parameters[k]);
                        column(by_parameter.entry(k).or_default()).push((i, d));
                    }
                }
            };
        by_row(&rhs, |d| &mut d.rhs);
        by_row(&mass_times_rate, |d| &mut d.mass_times_rate);
        for (i, j, m) in &mass {
            for k in positions_in(m, &parameter_position) {
                let d = m.derivative(self.symbols.parameters[k]);
                if !d.is_zero() {
                    by_parameter.entry(k).or_default().mass.push((*i, *j, d));
                }
            }
        }

        // Self-check: nothing but time, states, their rates, inputs and parameters remains.
        let mut allowed: HashSet<Symbol> =
            layout_atoms.iter().filter_map(|x| x.get_symbol()).collect();
        allowed.insert(sign);
        allowed.insert(abs);
        let everything = mass
            .iter()
            .map(|(_, _, m)| m)
            .chain(&rhs)
            .chain(outputs.iter().map(|(_, o)| o))
            .chain(guards.iter().map(|(_, g)| g));
        for x in everything {
            if let Some(stray) = x
                .get_all_symbols(true)
                .into_iter()
                .find(|s| !allowed.contains(s) && !s.is_builtin())
            {
                let shown = self.printer.print(&var(stray), Style::Plain);
                return Err(fail(
                    "unresolved",
                    format!(
                        "`{shown}` is left in the equations: it is neither a state, an input nor a parameter"
                    ),
                ));
            }
        }

        let print = |x: &Atom| self.printer.print(x, Style::Plain);
        let sparse = |entries: &[(usize, usize, Atom)], style: Style| SparseMatrix {
            rows: n,
            columns: n,
            entries: entries
                .iter()
                .map(|(row, column, x)| Entry {
                    row: *row,
                    column: *column,
                    expression: self.printer.print(x, style),
                })
                .collect(),
        };
        let build = |exprs: Vec<Atom>| {
            tape::build(&exprs, &layout_atoms, &probe).map_err(|m| fail("symbolica", m))
        };
        let dynamics = build(entry_values(&mass).chain(rhs.iter().cloned()).collect())?;
        let output_tape = build(
            outputs
                .iter()
                .map(|(_, o)| o.clone())
                .chain(guards.iter().map(|(_, g)| g.clone()))
                .collect(),
        )?;
        let jacobian_tape = build(
            entry_values(&jacobian)
                .chain(entry_values(&mass_jacobian))
                .collect(),
        )?;
        let mut sensitivities = Vec::new();
        let mut sensitivity_exprs = Vec::new();
        for (&k, d) in &by_parameter {
            let spread = |by_row: &[(usize, Atom)]| {
                let mut column = vec![Atom::num(0); n];
                for (i, x) in by_row {
                    column[*i] = x.clone();
                }
                column
            };
            let df = spread(&d.rhs);
            sensitivity_exprs.extend(df.iter().cloned());
            sensitivity_exprs.extend(spread(&d.mass_times_rate));
            sensitivities.push(Sensitivity {
                parameter: model.parameters[k].name.clone(),
                rhs: df.iter().map(print).collect(),
                mass_matrix: sparse(&d.mass, Style::Plain),
            });
        }
        let sensitivity_tape = build(sensitivity_exprs)?;

        let state_variable = |s: usize| {
            let kind = if graph.tree.contains(s) {
                VariableKind::Across
            } else {
                VariableKind::Through
            };
            StateVariable {
                name: graph.variable_name(s, kind),
                edge: model.edges[s].id.clone(),
                variable: kind,
            }
        };
        Ok(ModeEquations {
            name: mode_name.clone(),
            elements: mode.elements.clone(),
            states: states.iter().map(|&s| state_variable(s)).collect(),
            fixed: fixed
                .iter()
                .map(|(s, v)| (state_variable(*s), print(&substitute_map(v, &resolved))))
                .collect(),
            mass_matrix: sparse(&mass, Style::Plain),
            constant_mass: mass.iter().all(|(_, _, m)| {
                m.get_all_symbols(false)
                    .iter()
                    .all(|s| parameter_position.contains_key(s))
            }),
            rhs: rhs.iter().map(print).collect(),
            latex_mass_matrix: sparse(&mass, Style::Latex),
            latex_rhs: rhs
                .iter()
                .map(|f| self.printer.print(f, Style::Latex))
                .collect(),
            outputs: outputs
                .iter()
                .map(|(name, o)| NamedExpression {
                    name: name.clone(),
                    expression: print(o),
                })
                .collect(),
            guards: guards
                .into_iter()
                .map(|(mut g, atom)| {
                    g.expression = print(&atom);
                    g
                })
                .collect(),
            jacobian: sparse(&jacobian, Style::Plain),
            mass_jacobian: sparse(&mass_jacobian, Style::Plain),
            sensitivities,
            layout,
            tapes: ModeTapes {
                dynamics,
                outputs: output_tape,
                jacobian: jacobian_tape,
                sensitivity: sensitivity_tape,
            },
        })
    }

    /// Tapes for the scenario inputs written as expressions of time and the parameters.
    fn scenario_inputs(&self) -> Result<Vec<ScenarioInput>, Vec<Diagnostic>> {
        let model = &self.graph.model;
        let params: Vec<Atom> = std::iter::once(var(self.symbols.time))
            .chain(self.symbols.parameters.iter().map(|&p| var(p)))
            .collect();
        let probe: Vec<f64> = std::iter::once(0.125)
            .chain(model.parameters.iter().map(|p| p.value))
            .collect();
        let mut out = Vec::new();
        for scenario in &model.scenarios {
            for (input, function) in &scenario.inputs {
                let graphsim_core::InputFunction::Expression(text) = function else {
                    continue;
                };
                let atom = self
                    .text(text, &HashMap::new())
                    .and_then(|t| self.parse(&t))
                    .map_err(|m| {
                        vec![error(
                            "expression",
                            format!("scenario `{}` input `{input}`: {m}", scenario.name),
                        )]
                    })?;
                let tape = tape::build(&[atom], &params, &probe)
                    .map_err(|m| vec![error("symbolica", m)])?;
                out.push(ScenarioInput {
                    scenario: scenario.name.clone(),
                    input: input.clone(),
                    expression: text.clone(),
                    tape,
                });
            }
        }
        Ok(out)
    }

    /// The storage edge whose derivative makes primary `p` a state (the first such edge).
    fn storage_of(&self, p: usize) -> usize {
        let graph = self.graph;
        (0..graph.model.edges.len())
            .find(|&e| {
                let variable = match graph.kinds[e] {
                    EdgeKind::AcrossStorage => VariableKind::Across,
                    EdgeKind::ThroughStorage | EdgeKind::Spring => VariableKind::Through,
                    _ => return false,
                };
                graph
                    .in_primary_terms(e, variable)
                    .iter()
                    .any(|&(q, _)| q == p)
            })
            .unwrap_or(p)
    }

    /// Solves residuals for algebraic unknowns until none can be solved: first each
    /// edge's own unknown with a coefficient free of unknowns, then any unknown with such
    /// a coefficient, then the same with any coefficient. A solved unknown is substituted
    /// only into the residuals that mention it, and only those are looked at again.
    fn eliminate(
        &self,
        open: &mut Residuals,
        algebraic: &mut BTreeSet<usize>,
        solutions: &mut Vec<(Symbol, Atom)>,
    ) {
        let mut unknowns: HashSet<Symbol> = algebraic
            .iter()
            .map(|&e| self.symbols.primary[e])
            .chain(self.symbols.derivative.iter().copied())
            .collect();
        // The best way each residual can be solved: (rank of the rule above, edge).
        let choose =
            |r: &Atom, owner: usize, algebraic: &BTreeSet<usize>, unknowns: &HashSet<Symbol>| {
                let mut best: Option<(u8, usize)> = None;
                for e in positions_in(r, &self.primary_edge) {
                    if !algebraic.contains(&e) {
                        continue;
                    }
                    let y = self.symbols.primary[e];
                    let coef = r.derivative(y);
                    if coef.is_zero() || coef.contains_symbol(y) {
                        continue;
                    }
                    let rule = match (e == owner, !mentions_any(&coef, unknowns)) {
                        (true, true) => 0,
                        (false, true) => 1,
                        (true, false) => 2,
                        (false, false) => 3,
                    };
                    if best.is_none_or(|(b, _)| rule < b) {
                        best = Some((rule, e));
                    }
                }
                best
            };
        let mut queue: BTreeSet<(u8, usize, usize)> = BTreeSet::new();
        let mut queued: HashMap<usize, (u8, usize)> = HashMap::new();
        for k in open.live().collect::<Vec<_>>() {
            let (r, owner) = open.get(k);
            if let Some((rule, e)) = choose(r, owner, algebraic, &unknowns) {
                queue.insert((rule, k, e));
                queued.insert(k, (rule, e));
            }
        }
        while let Some((_, k, e)) = queue.pop_first() {
            queued.remove(&k);
            let (r, _) = open.remove(k);
            let y = self.symbols.primary[e];
            let coef = r.derivative(y);
            let rest = r.replace(var(y)).with(Atom::num(0));
            let solution = -(rest / coef);
            algebraic.remove(&e);
            unknowns.remove(&y);
            for changed in open.substitute(y, &solution) {
                if let Some((rule, e)) = queued.remove(&changed) {
                    queue.remove(&(rule, changed, e));
                }
                let (r, owner) = open.get(changed);
                if let Some((rule, e)) = choose(r, owner, algebraic, &unknowns) {
                    queue.insert((rule, changed, e));
                    queued.insert(changed, (rule, e));
                }
            }
            solutions.push((y, solution));
        }
    }
}

/// The residuals still open in one mode, with the residuals each symbol occurs in, so
/// that substituting a solved unknown touches only where it appears.
struct Residuals {
    slots: Vec<Option<(Atom, usize)>>,
    /// May list a residual more than once or after the symbol left it: checked on use.
    occurs: HashMap<Symbol, Vec<usize>>,
}

impl Residuals {
    fn new(list: Vec<(Atom, usize)>) -> Residuals {
        let mut residuals = Residuals {
            slots: list.into_iter().map(Some).collect(),
            occurs: HashMap::new(),
        };
        for k in 0..residuals.slots.len() {
            residuals.index(k);
        }
        residuals
    }

    fn index(&mut self, k: usize) {
        if let Some((atom, _)) = &self.slots[k] {
            for s in atom.get_all_symbols(false) {
                self.occurs.entry(s).or_default().push(k);
            }
        }
    }

    fn live(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.slots.len()).filter(|&k| self.slots[k].is_some())
    }

    fn get(&self, k: usize) -> (&Atom, usize) {
        let (atom, owner) = self.slots[k].as_ref().expect("a live residual");
        (atom, *owner)
    }

    fn atom(&self, k: usize) -> &Atom {
        self.get(k).0
    }

    fn remove(&mut self, k: usize) -> (Atom, usize) {
        self.slots[k].take().expect("a live residual")
    }

    /// Replaces `y` by `value` wherever it occurs; returns the residuals that changed.
    fn substitute(&mut self, y: Symbol, value: &Atom) -> Vec<usize> {
        let mut candidates = self.occurs.remove(&y).unwrap_or_default();
        candidates.sort_unstable();
        candidates.dedup();
        let mut changed = Vec::new();
        for k in candidates {
            if let Some((atom, _)) = &mut self.slots[k]
                && atom.contains_symbol(y)
            {
                *atom = atom.replace(var(y)).with(value.clone());
                changed.push(k);
            }
        }
        for &k in &changed {
            self.index(k);
        }
        changed
    }

    fn into_list(self) -> Vec<(Atom, usize)> {
        self.slots.into_iter().flatten().collect()
    }
}

/// ∂f/∂p, ∂(M v)/∂p and ∂M/∂p of one parameter, where they are not zero.
#[derive(Default)]
struct ParameterDerivatives {
    rhs: Vec<(usize, Atom)>,
    mass_times_rate: Vec<(usize, Atom)>,
    mass: Vec<(usize, usize, Atom)>,
}

/// The positions (in `table`) of the symbols `atom` mentions, in increasing order.
fn positions_in(atom: &Atom, table: &HashMap<Symbol, usize>) -> Vec<usize> {
    let mut out: Vec<usize> = atom
        .get_all_symbols(false)
        .iter()
        .filter_map(|s| table.get(s).copied())
        .collect();
    out.sort_unstable();
    out
}

/// Each row's derivatives by the `variables` it mentions (`table` gives their positions).
fn sparse_derivatives(
    rows: &[Atom],
    variables: &[Symbol],
    table: &HashMap<Symbol, usize>,
) -> Vec<(usize, usize, Atom)> {
    let mut out = Vec::new();
    for (i, f) in rows.iter().enumerate() {
        for j in positions_in(f, table) {
            let d = f.derivative(variables[j]);
            if !d.is_zero() {
                out.push((i, j, d));
            }
        }
    }
    out
}

fn entry_values(entries: &[(usize, usize, Atom)]) -> impl Iterator<Item = Atom> + '_ {
    entries.iter().map(|(_, _, x)| x.clone())
}

/// Replaces every variable that `map` names by its value, in one pass over `atom`.
fn substitute_map(atom: &Atom, map: &HashMap<Symbol, Atom>) -> Atom {
    if map.is_empty() {
        return atom.clone();
    }
    atom.replace_map(|term, _context, out| {
        if let AtomView::Var(v) = term
            && let Some(value) = map.get(&v.get_symbol())
        {
            **out = value.clone();
        }
    })
}

/// The rank of a sparse n × n matrix by Gaussian elimination with partial pivoting,
/// touching only entries that are not zero (a chain's or a ladder's mass matrix is
/// diagonal or banded, so this is linear where a dense rank would be cubic).
fn sparse_rank(n: usize, entries: &[(usize, usize, f64)]) -> usize {
    let scale = entries
        .iter()
        .fold(0.0f64, |m, e| m.max(e.2.abs()))
        .max(1e-300);
    let tolerance = 1e-12 * scale;
    let mut rows: Vec<BTreeMap<usize, f64>> = vec![BTreeMap::new(); n];
    let mut in_column: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for &(i, j, v) in entries {
        if v != 0.0 {
            *rows[i].entry(j).or_insert(0.0) += v;
            in_column[j].insert(i);
        }
    }
    let mut used = vec![false; n];
    let mut rank = 0;
    for c in 0..n {
        let pivot = in_column[c]
            .iter()
            .copied()
            .filter(|&r| !used[r])
            .map(|r| (r, rows[r].get(&c).copied().unwrap_or(0.0)))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let Some((p, pivot_value)) = pivot else {
            continue;
        };
        if pivot_value.abs() <= tolerance {
            continue;
        }
        used[p] = true;
        rank += 1;
        let pivot_row: Vec<(usize, f64)> = rows[p].iter().map(|(&k, &v)| (k, v)).collect();
        let targets: Vec<usize> = in_column[c].iter().copied().filter(|&r| !used[r]).collect();
        for r in targets {
            let factor = rows[r].get(&c).copied().unwrap_or(0.0) / pivot_value;
            for &(k, v) in &pivot_row {
                let entry = rows[r].entry(k).or_insert(0.0);
                *entry -= factor * v;
                in_column[k].insert(r);
            }
            rows[r].remove(&c);
            in_column[c].remove(&r);
        }
    }
    rank
}

/// A number or function name as symbolica should read it: numbers as exact fractions,
/// `abs` and `sign` as graphsim's own (with their derivatives).
fn internal_token(class: TokenClass, token: &str) -> String {
    match (class, token) {
        (TokenClass::Number, _) => expr::exact_fraction(token).unwrap_or_else(|| token.to_owned()),
        (_, "abs") => "gs_abs".to_owned(),
        (_, "sign") => "gs_sign".to_owned(),
        (_, other) => other.to_owned(),
    }
}

fn mode_of<'m>(mode: &'m Mode, element: &str) -> Option<&'m str> {
    mode.elements
        .iter()
        .find(|(e, _)| e == element)
        .map(|(_, m)| m.as_str())
}

fn mentions_any(atom: &Atom, symbols: &HashSet<Symbol>) -> bool {
    atom.get_all_symbols(false)
        .iter()
        .any(|s| symbols.contains(s))
}

/// A point where every tape is checked and every sign decided: parameters at their
/// values, other inputs at distinct, non-zero values.
fn probe_point(layout: Layout, model: &graphsim_core::Model) -> Vec<f64> {
    let mut point = Vec::with_capacity(layout.len());
    point.push(0.125);
    point.extend((0..layout.states).map(|i| 0.6 + 0.17 * i as f64));
    point.extend((0..layout.states).map(|i| 0.3 + 0.11 * i as f64));
    point.extend((0..layout.inputs).map(|i| 0.7 + 0.13 * i as f64));
    point.extend(model.parameters.iter().map(|p| p.value));
    point
}

/// See [`crate::identical`].
pub fn identical(a: &str, b: &str) -> Result<bool, String> {
    let read = |text: &str| -> Result<Atom, String> {
        let internal = expr::rewrite(text, |class, token| match class {
            TokenClass::Number | TokenClass::Function => internal_token(class, token),
            TokenClass::Name => format!("gs_n_{token}"),
        })
        .map_err(|e| format!("`{text}`: {e}"))?;
        symbolica::try_parse!(&internal).map_err(|e| format!("`{text}`: {e}"))
    };
    special_functions();
    let difference = read(a)? - read(b)?;
    Ok(difference.expand().is_zero())
}

#[cfg(test)]
mod tests {
    use super::sparse_rank;

    /// Against nalgebra's dense rank (SVD), on random sparse matrices with rows made
    /// dependent on purpose, and on a banded one whose elimination fills in.
    #[test]
    fn sparse_rank_agrees_with_a_dense_rank() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut random = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..200 {
            let n = 1 + trial % 9;
            let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
            for i in 0..n {
                for j in 0..n {
                    if random() < 0.35 {
                        dense[(i, j)] = random() * 4.0 - 2.0;
                    }
                }
            }
            if n > 2 && trial % 3 == 0 {
                // Row 0 becomes a combination of rows 1 and 2.
                let combination = dense.row(1) * 0.5 - dense.row(2) * 1.5;
                dense.set_row(0, &combination);
            }
            let entries: Vec<(usize, usize, f64)> = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .filter(|&(i, j)| dense[(i, j)] != 0.0)
                .map(|(i, j)| (i, j, dense[(i, j)]))
                .collect();
            let expected = dense.rank(1e-12 * dense.amax().max(1e-300));
            assert_eq!(sparse_rank(n, &entries), expected, "{dense}");
        }
        let n = 50;
        let banded: Vec<(usize, usize, f64)> = (0..n)
            .flat_map(|i| {
                [(i, i, 4.0)]
                    .into_iter()
                    .chain((i + 1 < n).then(|| (i, i + 1, 1.0)))
                    .chain((i > 0).then(|| (i, i - 1, 1.0)))
                    .chain((i + 7 < n).then(|| (i + 7, i, 0.5)))
            })
            .collect();
        assert_eq!(sparse_rank(n, &banded), n);
    }
}
