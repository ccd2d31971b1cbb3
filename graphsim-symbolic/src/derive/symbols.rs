//! The symbols a derivation uses, and user text rewritten for symbolica to read.
//!
//! Every user name is rewritten to an internal symbol before symbolica reads the text
//! (numbers become exact fractions, so `1e-5` never reads as a product with Euler's
//! `e`), and an edge variable becomes the signed sum of primaries the cutset and circuit
//! equations make it.

use super::Deriver;
use graphsim_core::diagnostic::abbreviated;
use graphsim_core::diagnostic::{Diagnostic, Place};
use graphsim_core::expr::{self, TokenClass};
use graphsim_core::{CoefficientValue, Mode, VariableKind};
use std::collections::HashMap;
use std::sync::OnceLock;
use symbolica::atom::{Atom, AtomCore, AtomView, EvaluationInfo, Symbol, SymbolBuilder};

/// graphsim's `sign` and `abs`, with the derivatives symbolica needs (sign' = 0 almost
/// everywhere, abs' = sign) and their numeric evaluation.
pub(super) fn special_functions() -> (Symbol, Symbol) {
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
pub(super) struct Symbols {
    pub(super) time: Symbol,
    pub(super) parameters: Vec<Symbol>,
    pub(super) inputs: Vec<Symbol>,
    /// The primary unknown of each edge: its across variable if a branch, its through
    /// variable if a chord.
    pub(super) primary: Vec<Symbol>,
    /// Its time derivative.
    pub(super) derivative: Vec<Symbol>,
}

impl Symbols {
    /// The symbols of a graph with these counts. Symbolica orders the terms of its
    /// expressions by when their symbols were first made, and the process keeps every
    /// symbol it has made: so that a model's derived equations (and generated code) do
    /// not depend on the models the process derived before it, symbols are made in one
    /// global order, by index first and role second, up to the largest count: symbol
    /// (i, role) never exists before every (j < i, any role) does.
    pub(super) fn new(parameters: usize, inputs: usize, edges: usize) -> Symbols {
        special_functions();
        let symbol = |role: &str, i: usize| symbolica::symbol!(&format!("gs_{role}{i}"));
        let time = symbolica::symbol!("gs_t");
        let roles = ["p", "u", "x", "v"];
        for i in 0..parameters.max(inputs).max(edges) {
            for role in roles {
                symbol(role, i);
            }
        }
        Symbols {
            time,
            parameters: (0..parameters).map(|i| symbol("p", i)).collect(),
            inputs: (0..inputs).map(|i| symbol("u", i)).collect(),
            primary: (0..edges).map(|e| symbol("x", e)).collect(),
            derivative: (0..edges).map(|e| symbol("v", e)).collect(),
        }
    }
}

pub(super) fn var(s: Symbol) -> Atom {
    Atom::var(s)
}

pub(super) fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(code, message)
}

/// A number or function name as symbolica should read it: numbers as exact fractions,
/// `abs` and `sign` as graphsim's own (with their derivatives).
pub(super) fn internal_token(class: TokenClass, token: &str) -> String {
    match (class, token) {
        (TokenClass::Number, _) => expr::exact_fraction(token).unwrap_or_else(|| token.to_owned()),
        (_, "abs") => "gs_abs".to_owned(),
        (_, "sign") => "gs_sign".to_owned(),
        (_, other) => other.to_owned(),
    }
}

pub(super) fn mentions_any(atom: &Atom, symbols: &std::collections::HashSet<Symbol>) -> bool {
    atom.get_all_symbols(false)
        .iter()
        .any(|s| symbols.contains(s))
}

/// The positions (in `table`) of the symbols `atom` mentions, in increasing order.
pub(super) fn positions_in(atom: &Atom, table: &HashMap<Symbol, usize>) -> Vec<usize> {
    let mut out: Vec<usize> = atom
        .get_all_symbols(false)
        .iter()
        .filter_map(|s| table.get(s).copied())
        .collect();
    out.sort_unstable();
    out
}

/// Replaces every variable that `map` names by its value, in one pass over `atom`.
/// The operands of one node of an expression: a power's base and exponent, a function's
/// arguments, a product's factors, a sum's terms.
pub(super) fn children(view: AtomView<'_>) -> Vec<AtomView<'_>> {
    match view {
        AtomView::Pow(p) => {
            let (base, exponent) = p.get_base_exp();
            vec![base, exponent]
        }
        AtomView::Fun(f) => f.iter().collect(),
        AtomView::Mul(m) => m.iter().collect(),
        AtomView::Add(a) => a.iter().collect(),
        AtomView::Num(_) | AtomView::Var(_) => Vec::new(),
    }
}

pub(super) fn substitute_map(atom: &Atom, map: &HashMap<Symbol, Atom>) -> Atom {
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

impl Deriver<'_> {
    /// A user name in expressions → its internal text (coefficients aside: they are
    /// per mode).
    pub(super) fn name_table(&self) -> HashMap<String, String> {
        let model = self.graph.model();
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
    pub(super) fn variable_text(&self, e: usize, kind: VariableKind, derivative: bool) -> String {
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

    /// [`Self::variable_text`] as an atom, made from the primaries' symbols: for the
    /// residuals and powers the derivation writes itself, which need no text for
    /// symbolica to read (the text stays for user expressions, rewritten then read).
    pub(super) fn variable_atom(&self, e: usize, kind: VariableKind, rate: bool) -> Atom {
        let symbols = if rate {
            &self.symbols.derivative
        } else {
            &self.symbols.primary
        };
        let mut sum = Atom::num(0);
        for (p, sign) in self.graph.in_primary_terms(e, kind) {
            let term = var(symbols[p]);
            sum = if sign < 0 { sum - term } else { sum + term };
        }
        sum
    }

    /// The internal text of a user expression in a mode: every name replaced, numbers exact.
    pub(super) fn text(
        &self,
        source: &str,
        coefficients: &HashMap<String, String>,
    ) -> Result<String, String> {
        let mut unknown = None;
        // Coefficients are written out where they are named: a text that names a large one
        // many times is bounded as it is built, not after.
        let limits = &self.options.limits;
        let limit = limits.coefficient_bytes;
        let mut written = 0usize;
        let out = expr::rewrite(source, limits, |class, token| {
            let text = match class {
                TokenClass::Number | TokenClass::Function => internal_token(class, token),
                TokenClass::Name => {
                    if let Some(text) = coefficients.get(token).or_else(|| self.names.get(token)) {
                        text.clone()
                    } else {
                        unknown.get_or_insert_with(|| token.to_owned());
                        "0".to_owned()
                    }
                }
            };
            written += text.len();
            if written > limit {
                "0".to_owned()
            } else {
                text
            }
        })
        .map_err(|e| e.to_string())?;
        if written > limit {
            return Err(format!(
                "written out with its coefficients it is more than {limit} bytes (raise it with --limit coefficient_bytes=N)"
            ));
        }
        match unknown {
            Some(name) => Err(format!("`{name}` is not defined in this mode")),
            None => Ok(out),
        }
    }

    pub(super) fn parse(&self, text: &str) -> Result<Atom, String> {
        symbolica::try_parse!(text)
            .map_err(|e| format!("symbolica cannot read `{}`: {e}", abbreviated(text)))
    }

    /// A user expression of a mode, read: rewritten and parsed.
    pub(super) fn read(
        &self,
        source: &str,
        coefficients: &HashMap<String, String>,
    ) -> Result<Atom, String> {
        let atom = self
            .text(source, coefficients)
            .and_then(|text| self.parse(&text))?;
        match oversized_power(atom.as_view()) {
            Some((base, exponent)) => Err(format!(
                "it raises `{}` to the power {exponent} once its factors are gathered, more than {}, the most graphsim takes",
                self.printer.print(&base, crate::print::Style::Plain),
                graphsim_core::expr::MAX_POWER
            )),
            None => Ok(atom),
        }
    }

    /// Each coefficient's internal text in a mode, in parentheses, nested ones expanded.
    pub(super) fn coefficient_texts(
        &self,
        mode: &Mode,
    ) -> Result<HashMap<String, String>, Vec<Diagnostic>> {
        let model = self.graph.model();
        let mut done: HashMap<String, String> = HashMap::new();
        let mut diagnostics = Vec::new();
        let limits = self.options.limits;
        let mut written = 0u64;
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
                let needs_pending = expr::names(source, &limits).is_ok_and(|used| {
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
                        written += text.len() as u64;
                        if let Err(over) = limits.check(
                            "coefficient_bytes",
                            "the coefficients written out in terms of each other",
                            written,
                        ) {
                            diagnostics.push(
                                error("too-large", format!("coefficient `{}`: {over}", c.name))
                                    .at(Place::Coefficient(i, None))
                                    .help("a coefficient named several times by the next, chained, doubles at every link"),
                            );
                            return false;
                        }
                        done.insert(c.name.clone(), format!("({text})"));
                    }
                    Err(message) => diagnostics.push(
                        error(
                            "expression",
                            format!("coefficient `{}`: `{}`: {message}", c.name, abbreviated(source)),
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
}

/// See [`crate::identical`].
pub fn identical(a: &str, b: &str, limits: &graphsim_core::Limits) -> Result<bool, String> {
    let read = |text: &str| -> Result<Atom, String> {
        let internal = expr::rewrite(text, limits, |class, token| match class {
            TokenClass::Number | TokenClass::Function => internal_token(class, token),
            TokenClass::Name => format!("gs_n_{token}"),
        })
        .map_err(|e| format!("`{}`: {e}", abbreviated(text)))?;
        symbolica::try_parse!(&internal).map_err(|e| format!("`{}`: {e}", abbreviated(text)))
    };
    special_functions();
    let difference = read(a)? - read(b)?;
    Ok(difference.expand().is_zero())
}

/// Whether `base^exponent` is a power larger than expressions may write (`x*x*…*x` is
/// `x^n` once normalized): evaluating it would be a product of n factors, and building
/// its evaluator takes time growing with n.
pub(super) fn oversized(base: AtomView<'_>, exponent: &str) -> bool {
    let size = exponent
        .split('/')
        .next()
        .and_then(|n| n.parse::<f64>().ok());
    !matches!(base, AtomView::Num(_)) && size.is_some_and(|n| n.abs() > expr::MAX_POWER)
}

/// The first oversized power in `view`, as (base, exponent).
pub(super) fn oversized_power(view: AtomView<'_>) -> Option<(Atom, String)> {
    if let AtomView::Pow(p) = view {
        let (base, exponent) = p.get_base_exp();
        let exponent = exponent.to_owned().to_string();
        if oversized(base, &exponent) {
            return Some((base.to_owned(), exponent));
        }
    }
    children(view).into_iter().find_map(oversized_power)
}
