//! Writing symbolica expressions in graphsim's own expression syntax (and in LaTeX),
//! with every internal symbol shown by the name the user knows.

use std::collections::HashMap;
use std::fmt::Write as _;
use symbolica::atom::{Atom, AtomView, Symbol};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    Plain,
    Latex,
}

/// Display names for symbols, and the names of the functions graphsim knows.
pub struct Printer {
    pub names: HashMap<Symbol, String>,
    euler: Atom,
}

// Binding strength, loosest first.
const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const POWER: u8 = 3;

impl Printer {
    pub fn new(names: HashMap<Symbol, String>) -> Printer {
        Printer {
            names,
            euler: symbolica::parse!("exp(1)"),
        }
    }

    pub fn print(&self, atom: &Atom, style: Style) -> String {
        let mut out = String::new();
        self.write(atom.as_view(), style, 0, &mut out);
        out
    }

    pub fn name(&self, symbol: Symbol, style: Style) -> String {
        let plain = self
            .names
            .get(&symbol)
            .cloned()
            .unwrap_or_else(|| symbol.get_stripped_name().to_owned());
        match style {
            Style::Plain => plain,
            Style::Latex => latex_name(&plain),
        }
    }

    /// Writes `view`, parenthesised if it binds more loosely than `context` needs.
    fn write(&self, view: AtomView<'_>, style: Style, context: u8, out: &mut String) {
        match view {
            AtomView::Num(_) => self.write_number(view, style, context, out),
            AtomView::Var(v) => out.push_str(&self.name(v.get_symbol(), style)),
            AtomView::Fun(_) => self.write_function(view, style, context, out),
            AtomView::Pow(_) => self.write_pow(view, style, context, out),
            AtomView::Mul(_) => self.write_product(view, style, context, out),
            AtomView::Add(_) => self.write_sum(view, style, context, out),
        }
    }

    fn write_number(&self, view: AtomView<'_>, style: Style, context: u8, out: &mut String) {
        let text = view.to_owned().to_string();
        let negative = text.starts_with('-');
        let fraction = text.contains('/');
        let strength = if negative || fraction {
            PRODUCT
        } else {
            u8::MAX
        };
        let body = match (style, text.split_once('/')) {
            (Style::Latex, Some((n, d))) => {
                let (sign, n) = n.strip_prefix('-').map_or(("", n), |n| ("-", n));
                format!("{sign}\\frac{{{n}}}{{{d}}}")
            }
            _ => text,
        };
        self.wrap(strength, context, style, out, |out| out.push_str(&body));
    }

    fn write_function(&self, view: AtomView<'_>, style: Style, context: u8, out: &mut String) {
        let AtomView::Fun(f) = view else {
            return;
        };
        let name = self.name(f.get_symbol(), Style::Plain);
        let args: Vec<AtomView<'_>> = f.iter().collect();
        let arg = |out: &mut String| {
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                self.write(*a, style, 0, out);
            }
        };
        match (style, name.as_str()) {
            (Style::Plain, "sec") => {
                self.wrap(PRODUCT, context, style, out, |out| {
                    out.push_str("1/cos(");
                    arg(out);
                    out.push(')');
                });
            }
            (Style::Latex, "sqrt") => {
                out.push_str("\\sqrt{");
                arg(out);
                out.push('}');
            }
            (Style::Latex, "abs") => {
                out.push_str("\\left|");
                arg(out);
                out.push_str("\\right|");
            }
            (Style::Latex, other) => {
                let head = match other {
                    "sin" | "cos" | "tan" | "sec" | "exp" | "log" => format!("\\{other}"),
                    "sign" => "\\operatorname{sgn}".to_owned(),
                    _ => format!("\\operatorname{{{}}}", other.replace('_', "\\_")),
                };
                out.push_str(&head);
                out.push_str("\\left(");
                arg(out);
                out.push_str("\\right)");
            }
            (Style::Plain, _) => {
                out.push_str(&name);
                out.push('(');
                arg(out);
                out.push(')');
            }
        }
    }

    fn write_pow(&self, view: AtomView<'_>, style: Style, context: u8, out: &mut String) {
        let AtomView::Pow(p) = view else {
            return;
        };
        let (base, exp) = p.get_base_exp();
        if base == self.euler.as_view() {
            self.write_call("exp", exp, style, out);
            return;
        }
        let exp_text = exp.to_owned().to_string();
        if exp_text == "1/2" {
            self.write_call("sqrt", base, style, out);
            return;
        }
        if let Some(positive) = exp_text.strip_prefix('-')
            && !positive.contains('/')
            && positive.bytes().all(|b| b.is_ascii_digit())
        {
            // x^-n as 1/x^n: easier to read, and the same in every syntax.
            self.wrap(PRODUCT, context, style, out, |out| {
                let mut denominator = String::new();
                if positive == "1" {
                    self.write(base, style, POWER, &mut denominator);
                } else {
                    self.write_power(base, positive, style, &mut denominator);
                }
                match style {
                    Style::Plain => {
                        out.push_str("1/");
                        out.push_str(&denominator);
                    }
                    Style::Latex => {
                        let _ = write!(out, "\\frac{{1}}{{{denominator}}}");
                    }
                }
            });
            return;
        }
        self.wrap(POWER, context, style, out, |out| {
            let mut exponent = String::new();
            self.write(exp, style, POWER + 1, &mut exponent);
            self.write_power(base, &exponent, style, out);
        });
    }

    /// Numbers and negative powers go to a numerator over a denominator:
    /// `-rho*Q^2/(2*A^2)` rather than `(-1/2)*rho*Q^2*(1/A^2)`.
    fn write_product(&self, view: AtomView<'_>, style: Style, context: u8, out: &mut String) {
        let AtomView::Mul(m) = view else {
            return;
        };
        // Numbers and negative powers go to a numerator over a denominator:
        // `-rho*Q^2/(2*A^2)` rather than `(-1/2)*rho*Q^2*(1/A^2)`.
        let mut negative = false;
        let mut numerator: Vec<String> = Vec::new();
        let mut denominator: Vec<String> = Vec::new();
        let mut factors: Vec<AtomView<'_>> = Vec::new();
        for f in m.iter() {
            match f {
                AtomView::Num(_) => {
                    let text = f.to_owned().to_string();
                    let (sign, magnitude) = text
                        .strip_prefix('-')
                        .map_or((false, text.as_str()), |t| (true, t));
                    negative ^= sign;
                    let (n, d) = magnitude.split_once('/').unwrap_or((magnitude, "1"));
                    if n != "1" {
                        numerator.push(n.to_owned());
                    }
                    if d != "1" {
                        denominator.push(d.to_owned());
                    }
                }
                AtomView::Pow(p) => {
                    let (base, exp) = p.get_base_exp();
                    let exp_text = exp.to_owned().to_string();
                    match exp_text.strip_prefix('-') {
                        Some(k)
                            if k.bytes().all(|b| b.is_ascii_digit())
                                && base != self.euler.as_view() =>
                        {
                            let mut d = String::new();
                            if k == "1" {
                                self.write(base, style, PRODUCT + 1, &mut d);
                            } else {
                                self.write_power(base, k, style, &mut d);
                            }
                            denominator.push(d);
                        }
                        _ => factors.push(f),
                    }
                }
                _ => factors.push(f),
            }
        }
        for f in factors {
            let mut text = String::new();
            self.write(f, style, PRODUCT + 1, &mut text);
            numerator.push(text);
        }
        let times = if style == Style::Latex {
            " \\cdot "
        } else {
            "*"
        };
        let top = if numerator.is_empty() {
            "1".to_owned()
        } else {
            numerator.join(times)
        };
        self.wrap(PRODUCT, context, style, out, |out| {
            if negative {
                out.push('-');
            }
            match (style, denominator.len()) {
                (_, 0) => out.push_str(&top),
                (Style::Latex, _) => {
                    let _ = write!(out, "\\frac{{{top}}}{{{}}}", denominator.join(times));
                }
                (Style::Plain, 1) => {
                    let _ = write!(out, "{top}/{}", denominator[0]);
                }
                (Style::Plain, _) => {
                    let _ = write!(out, "{top}/({})", denominator.join(times));
                }
            }
        });
    }

    fn write_sum(&self, view: AtomView<'_>, style: Style, context: u8, out: &mut String) {
        let AtomView::Add(a) = view else {
            return;
        };
        self.wrap(SUM, context, style, out, |out| {
            for (i, term) in a.iter().enumerate() {
                let mut text = String::new();
                self.write(term, style, SUM, &mut text);
                if i == 0 {
                    out.push_str(&text);
                } else if let Some(rest) = text.strip_prefix('-') {
                    out.push_str(" - ");
                    out.push_str(rest);
                } else {
                    out.push_str(" + ");
                    out.push_str(&text);
                }
            }
        });
    }

    fn write_call(&self, name: &str, arg: AtomView<'_>, style: Style, out: &mut String) {
        match style {
            Style::Plain => {
                out.push_str(name);
                out.push('(');
                self.write(arg, style, 0, out);
                out.push(')');
            }
            Style::Latex if name == "sqrt" => {
                out.push_str("\\sqrt{");
                self.write(arg, style, 0, out);
                out.push('}');
            }
            Style::Latex => {
                let _ = write!(out, "\\{name}\\left(");
                self.write(arg, style, 0, out);
                out.push_str("\\right)");
            }
        }
    }

    fn write_power(&self, base: AtomView<'_>, exponent: &str, style: Style, out: &mut String) {
        self.write(base, style, POWER + 1, out);
        match style {
            Style::Plain => {
                out.push('^');
                out.push_str(exponent);
            }
            Style::Latex => {
                let _ = write!(out, "^{{{exponent}}}");
            }
        }
    }

    fn wrap(
        &self,
        strength: u8,
        context: u8,
        style: Style,
        out: &mut String,
        body: impl FnOnce(&mut String),
    ) {
        if strength < context {
            out.push_str(if style == Style::Latex {
                "\\left("
            } else {
                "("
            });
            body(out);
            out.push_str(if style == Style::Latex {
                "\\right)"
            } else {
                ")"
            });
        } else {
            body(out);
        }
    }
}

/// `omega_p` → `\omega_{p}`, `dot_Q` → `\dot{Q}`; an instance's name upright before its
/// part's (`front_axle.omega` → `\mathrm{front\_axle}.\omega`, the dot of a state on the
/// part: `\mathrm{first}.\dot{\omega}`), so that a prefix does not read as a product of
/// letters; other names as they are.
pub fn latex_name(name: &str) -> String {
    let (dot, plain) = match name.strip_prefix("dot_") {
        Some(inner) => (true, inner),
        None => (false, name),
    };
    if let Some((instance, part)) = plain.rsplit_once('.') {
        let part = latex_name(&if dot {
            format!("dot_{part}")
        } else {
            part.to_owned()
        });
        let instance = (instance.split('.'))
            .map(|level| format!("\\mathrm{{{}}}", level.replace('_', "\\_")))
            .collect::<Vec<_>>()
            .join(".");
        return format!("{instance}.{part}");
    }
    if dot {
        return format!("\\dot{{{}}}", latex_name(plain));
    }
    const GREEK: &[&str] = &[
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "kappa", "lambda",
        "mu", "nu", "xi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
    ];
    let (head, tail) = plain
        .split_once('_')
        .map_or((name, None), |(h, t)| (h, Some(t)));
    let head = if GREEK.contains(&head) {
        format!("\\{head}")
    } else {
        head.to_owned()
    };
    match tail {
        Some(t) => format!("{head}_{{{}}}", t.replace('_', "\\_")),
        None => head,
    }
}

#[cfg(test)]
mod tests {
    use super::latex_name;

    #[test]
    fn instance_names_are_upright_before_their_parts() {
        for (name, latex) in [
            ("omega_p", "\\omega_{p}"),
            ("dot_Q", "\\dot{Q}"),
            ("first.omega", "\\mathrm{first}.\\omega"),
            ("dot_first.omega", "\\mathrm{first}.\\dot{\\omega}"),
            ("front_axle.r_w", "\\mathrm{front\\_axle}.r_{w}"),
            ("box.stage[3].u_C", "\\mathrm{box}.\\mathrm{stage[3]}.u_{C}"),
        ] {
            assert_eq!(latex_name(name), latex, "{name}");
        }
    }
}
