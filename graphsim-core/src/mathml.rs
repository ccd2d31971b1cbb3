//! Expressions and a mode's equations as MathML, which browsers render natively.
//!
//! Names read as engineers write them: a Greek name as its letter (`rho` is ρ), the part
//! after the first `_` as a subscript (`omega_p` is ω with p below), division as a fraction.

use crate::Limits;
use crate::equations::ModeEquations;
use crate::expr::{self, Form, Node, SyntaxError};

const GREEK: [(&str, &str); 40] = [
    ("alpha", "α"),
    ("beta", "β"),
    ("gamma", "γ"),
    ("delta", "δ"),
    ("epsilon", "ε"),
    ("zeta", "ζ"),
    ("eta", "η"),
    ("theta", "θ"),
    ("iota", "ι"),
    ("kappa", "κ"),
    ("lambda", "λ"),
    ("mu", "μ"),
    ("nu", "ν"),
    ("xi", "ξ"),
    ("pi", "π"),
    ("rho", "ρ"),
    ("sigma", "σ"),
    ("tau", "τ"),
    ("upsilon", "υ"),
    ("phi", "φ"),
    ("chi", "χ"),
    ("psi", "ψ"),
    ("omega", "ω"),
    ("Gamma", "Γ"),
    ("Delta", "Δ"),
    ("Theta", "Θ"),
    ("Lambda", "Λ"),
    ("Xi", "Ξ"),
    ("Pi", "Π"),
    ("Sigma", "Σ"),
    ("Upsilon", "Υ"),
    ("Phi", "Φ"),
    ("Psi", "Ψ"),
    ("Omega", "Ω"),
    ("varphi", "ϕ"),
    ("vartheta", "ϑ"),
    ("varepsilon", "ϵ"),
    ("varrho", "ϱ"),
    ("varsigma", "ς"),
    ("varpi", "ϖ"),
];

fn escape(text: &str) -> String {
    crate::draw::escape(text)
}

/// A name's base letter(s) in an `<mi>`.
fn letters(base: &str) -> String {
    match GREEK.iter().find(|(name, _)| *name == base) {
        Some((_, letter)) => format!("<mi>{letter}</mi>"),
        None => format!("<mi>{}</mi>", escape(base)),
    }
}

/// A name: `omega_p` as ω with the subscript p; `dot_x` as x with a dot over it; an
/// instance's part as the instance's name, upright, a dot, and the part
/// (`dot_first.omega` as first.ω with the dot over the ω).
pub fn name(text: &str) -> String {
    let (rate, plain) = match text.strip_prefix("dot_") {
        Some(rest) => ("dot_", rest),
        None => ("", text),
    };
    if let Some((instance, part)) = plain.rsplit_once('.') {
        return format!(
            "<mrow><mi mathvariant=\"normal\">{}</mi><mo lspace=\"0\" rspace=\"0\">.</mo>{}</mrow>",
            escape(instance),
            name(&format!("{rate}{part}"))
        );
    }
    if let Some(rest) = text.strip_prefix("dot_") {
        // A middle dot as the over-script: the dot-above accent has no glyph in some
        // fonts, and the time derivative is the one thing that must show.
        return format!("<mover accent=\"true\">{}<mo>·</mo></mover>", name(rest));
    }
    match text.split_once('_') {
        Some((base, sub)) if !base.is_empty() && !sub.is_empty() => {
            format!(
                "<msub>{}<mrow>{}</mrow></msub>",
                letters(base),
                subscript(sub)
            )
        }
        _ => letters(text),
    }
}

fn subscript(text: &str) -> String {
    text.split('_')
        .map(|part| {
            if part.chars().all(|c| c.is_ascii_digit()) {
                format!("<mn>{part}</mn>")
            } else {
                letters(part)
            }
        })
        .collect::<Vec<_>>()
        .join("<mo>,</mo>")
}

/// An expression of graphsim's syntax as a MathML `<mrow>`.
pub fn expression(text: &str, limits: &Limits) -> Result<String, SyntaxError> {
    let parsed = expr::parse(text, limits)?;
    let mut out = String::from("<mrow>");
    node(&parsed.tree, &mut out);
    out.push_str("</mrow>");
    Ok(out)
}

/// Whether `n` needs parentheses where it is a factor or a power's base.
fn is_compound(n: &Node) -> bool {
    matches!(n.form, Form::Sum(_) | Form::Negate(_))
}

fn fenced(n: &Node, out: &mut String) {
    out.push_str("<mrow><mo>(</mo>");
    node(n, out);
    out.push_str("<mo>)</mo></mrow>");
}

fn factor(n: &Node, out: &mut String) {
    if is_compound(n) {
        fenced(n, out);
    } else {
        node(n, out);
    }
}

fn node(n: &Node, out: &mut String) {
    match &n.form {
        Form::Number => out.push_str(&format!("<mn>{}</mn>", n.constant.unwrap_or(f64::NAN))),
        Form::Name(text) => out.push_str(&name(text)),
        Form::Negate(inner) => {
            out.push_str("<mo>−</mo>");
            factor(inner, out);
        }
        Form::Sum(terms) => {
            for (k, (minus, term)) in terms.iter().enumerate() {
                if *minus {
                    out.push_str("<mo>−</mo>");
                } else if k > 0 {
                    out.push_str("<mo>+</mo>");
                }
                factor(term, out);
            }
        }
        Form::Product(factors) => product(factors, out),
        Form::Power(base, exponent) => {
            out.push_str("<msup>");
            if matches!(base.form, Form::Name(_) | Form::Number | Form::Call(..)) {
                node(base, out);
            } else {
                fenced(base, out);
            }
            out.push_str("<mrow>");
            node(exponent, out);
            out.push_str("</mrow></msup>");
        }
        Form::Call(function, argument) => call(function, argument, out),
    }
}

/// Multipliers side by side, divisors under a fraction bar.
fn product(factors: &[(bool, Node)], out: &mut String) {
    let joined = |parts: Vec<&Node>, out: &mut String| {
        out.push_str("<mrow>");
        for (k, part) in parts.iter().enumerate() {
            if k > 0 {
                out.push_str("<mo>·</mo>");
            }
            factor(part, out);
        }
        out.push_str("</mrow>");
    };
    let mut above: Vec<&Node> = factors.iter().filter(|(d, _)| !d).map(|(_, n)| n).collect();
    // `-rho*Q` reads as −ρ·Q, not (−ρ)·Q.
    if let Some(Form::Negate(inner)) = above.first().map(|n| &n.form) {
        out.push_str("<mo>−</mo>");
        above[0] = inner;
    }
    let below: Vec<&Node> = factors.iter().filter(|(d, _)| *d).map(|(_, n)| n).collect();
    if below.is_empty() {
        joined(above, out);
        return;
    }
    out.push_str("<mfrac>");
    if above.is_empty() {
        out.push_str("<mn>1</mn>");
    } else {
        joined(above, out);
    }
    joined(below, out);
    out.push_str("</mfrac>");
}

fn call(function: &str, argument: &Node, out: &mut String) {
    match function {
        "sqrt" => {
            out.push_str("<msqrt>");
            node(argument, out);
            out.push_str("</msqrt>");
        }
        "abs" => {
            out.push_str("<mrow><mo>|</mo>");
            node(argument, out);
            out.push_str("<mo>|</mo></mrow>");
        }
        _ => {
            out.push_str(&format!("<mi>{function}</mi><mo>&#x2061;</mo>"));
            fenced(argument, out);
        }
    }
}

/// The most states a mode's equations are written out for: beyond, the matrices are no
/// reading for anyone.
pub const MAX_STATES: usize = 40;

/// A mode's `M q̇ = f` as a block `<math>`: M as a matrix (each entry with its source text in
/// `data-source`), q̇ and f as columns; `None` above [`MAX_STATES`] states. An entry
/// longer or deeper than `limits` allow an expression is shown as its text.
pub fn mode_equations(mode: &ModeEquations, limits: &Limits) -> Option<String> {
    let n = mode.states.len();
    if n > MAX_STATES {
        return None;
    }
    let cell = |text: &str| {
        let body =
            expression(text, limits).unwrap_or_else(|_| format!("<mtext>{}</mtext>", escape(text)));
        format!("<mtd data-source=\"{}\">{body}</mtd>", escape(text))
    };
    // Brackets as the table's borders: a stretched `[` needs a math font with stretchy
    // glyphs, which not every machine has.
    let mut matrix = String::from("<mtable class=\"matrix\">");
    for row in 0..n {
        matrix.push_str("<mtr>");
        for column in 0..n {
            matrix.push_str(&cell(mode.mass_matrix.get(row, column).unwrap_or("0")));
        }
        matrix.push_str("</mtr>");
    }
    matrix.push_str("</mtable>");
    let column = |cells: Vec<String>, align: &str| {
        let rows: String = cells
            .into_iter()
            .map(|c| format!("<mtr>{c}</mtr>"))
            .collect();
        format!("<mtable class=\"matrix\" columnalign=\"{align}\">{rows}</mtable>")
    };

    let rates = column(
        mode.states
            .iter()
            .map(|s| format!("<mtd>{}</mtd>", name(&format!("dot_{}", s.name))))
            .collect(),
        "center",
    );
    let forcing = column(mode.rhs.iter().map(|f| cell(f)).collect(), "left");
    Some(format!(
        "<math display=\"block\"><mrow>{matrix}<mo>&#x2062;</mo>{rates}<mo>=</mo>{forcing}</mrow></math>"
    ))
}

#[cfg(test)]
mod tests {
    use super::{Limits, expression};

    #[test]
    fn reads_as_written_by_hand() {
        let m = |t: &str| expression(t, &Limits::default()).unwrap_or_default();
        assert_eq!(
            m("rho*Sp"),
            "<mrow><mrow><mi>ρ</mi><mo>·</mo><mi>Sp</mi></mrow></mrow>"
        );
        assert!(m("rho*L/A").contains(
            "<mfrac><mrow><mi>ρ</mi><mo>·</mo><mi>L</mi></mrow><mrow><mi>A</mi></mrow></mfrac>"
        ));
        assert!(m("omega_p^2").contains(
            "<msup><msub><mi>ω</mi><mrow><mi>p</mi></mrow></msub><mrow><mn>2</mn></mrow></msup>"
        ));
        assert!(m("-(a + b)*c").contains("<mo>(</mo><mi>a</mi><mo>+</mo><mi>b</mi><mo>)</mo>"));
        assert!(m("first.omega_p").contains(
            "<mrow><mi mathvariant=\"normal\">first</mi><mo lspace=\"0\" rspace=\"0\">.</mo><msub><mi>ω</mi>"
        ));
        assert!(m("tan(alpha_s)").contains("<mi>tan</mi><mo>&#x2061;</mo><mrow><mo>(</mo>"));
        assert!(m("sqrt(x)").contains("<msqrt>"));
        assert!(m("tau_22").contains("<mn>22</mn>"));
    }
}
