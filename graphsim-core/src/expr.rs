//! The surface syntax of expressions in model files, checked but not interpreted.
//!
//! Expressions are plain infix text: numbers, names, `+ - * / ^`, parentheses and the
//! functions in [`FUNCTIONS`]. This module only checks that the text is well formed and
//! lists the names it uses, so that validation can say "unknown parameter" with the
//! offending name and column. What an expression means is the symbolic crate's business.

use crate::Limits;
use std::fmt;

/// The functions an expression may call, each with one argument.
pub const FUNCTIONS: &[&str] = &["sin", "cos", "tan", "exp", "log", "sqrt", "abs", "sign"];

/// The name of time in every expression.
pub const TIME: &str = "t";

/// A name used in an expression, with its byte offset in the text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NameUse {
    pub name: String,
    pub offset: usize,
}

/// A syntax error at a byte offset of the expression text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyntaxError {
    pub offset: usize,
    pub message: String,
}

impl fmt::Display for SyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at character {})", self.message, self.offset + 1)
    }
}

/// A power of anything but a constant may have a constant exponent of at most this
/// size: symbolica expands `(a + b)^n` into n + 1 terms, and derivatives multiply them.
pub const MAX_POWER: f64 = 100.0;

/// A power of a constant may have an exponent of at most this size: symbolica computes it
/// exactly (`(1/2)^n` has an n-bit denominator).
pub const MAX_CONSTANT_POWER: f64 = 10_000.0;

/// The longest number literal, in bytes.
const MAX_LITERAL: usize = 64;

/// A number literal's decimal exponent, counted from its last digit (`1.5e-3` is 15 times
/// 10^-4), may be at most this far from 0 either way: symbolica reads a literal as an exact
/// fraction, whose denominator has that many digits. Every finite f64 that a literal of
/// the longest length graphsim reads (64 bytes) can write is within it (the smallest,
/// 5e-324, needs -324 less the digits of its mantissa).
pub const MAX_DECIMAL_EXPONENT: i64 = 400;

/// Checks `text` and returns every name it uses (not the function names). Besides the
/// syntax it checks every size a text controls: its length and nesting depth against
/// [`crate::Limits`], the range of each number, and the exponents of powers
/// ([`MAX_POWER`], [`MAX_CONSTANT_POWER`]).
pub fn names(text: &str, limits: &Limits) -> Result<Vec<NameUse>, SyntaxError> {
    parse(text, limits).map(|parsed| parsed.names)
}

/// An expression read into its tree, with every name it uses. The same checks as
/// [`names`] hold for it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Parsed {
    pub tree: Node,
    pub names: Vec<NameUse>,
}

/// One subexpression: where it starts in the text, its value where it is a constant (no
/// names in it), and its form. Sums and products are flat lists, so a long chain such as
/// `a + b + c + ...` is one node and the tree is no deeper than the text's nesting, which
/// [`crate::Limits`] bounds.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Node {
    pub offset: usize,
    pub constant: Option<f64>,
    pub form: Form,
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Form {
    Number,
    Name(String),
    Negate(Box<Node>),
    /// Terms, each subtracted (`true`) or added.
    Sum(Vec<(bool, Node)>),
    /// Factors, each a divisor (`true`) or a multiplier.
    Product(Vec<(bool, Node)>),
    Power(Box<Node>, Box<Node>),
    /// One of [`FUNCTIONS`] applied to its argument.
    Call(&'static str, Box<Node>),
}

/// Reads `text` into its tree; see [`names`] for what is checked.
pub fn parse(text: &str, limits: &Limits) -> Result<Parsed, SyntaxError> {
    if let Err(over) = limits.check(
        "expression_bytes",
        "the expression's length",
        text.len() as u64,
    ) {
        return Err(SyntaxError {
            offset: 0,
            message: over.to_string(),
        });
    }
    let tokens = tokenize(text)?;
    let mut parser = Parser {
        tokens: &tokens,
        pos: 0,
        end: text.len(),
        names: Vec::new(),
        depth: 0,
        max_depth: limits.expression_depth,
    };
    let tree = parser.expression()?;
    if let Some(token) = parser.peek() {
        return Err(SyntaxError {
            offset: token.offset,
            message: format!("unexpected `{}` after a complete expression", token.text),
        });
    }
    Ok(Parsed {
        tree,
        names: parser.names,
    })
}

/// A comparison `lhs op rhs`, as used by stop conditions and guards.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Comparison<'a> {
    pub lhs: &'a str,
    pub op: ComparisonOp,
    pub rhs: &'a str,
    /// Byte offset of `rhs` in the original text.
    pub rhs_offset: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComparisonOp {
    GreaterEqual,
    LessEqual,
    Greater,
    Less,
}

impl ComparisonOp {
    pub fn as_str(self) -> &'static str {
        match self {
            ComparisonOp::GreaterEqual => ">=",
            ComparisonOp::LessEqual => "<=",
            ComparisonOp::Greater => ">",
            ComparisonOp::Less => "<",
        }
    }
}

/// Splits `a >= b` (or `<=`, `>`, `<`) into its sides; both sides are checked with [`names`].
pub fn comparison<'t>(
    text: &'t str,
    limits: &Limits,
) -> Result<(Comparison<'t>, Vec<NameUse>), SyntaxError> {
    let ops = [
        (">=", ComparisonOp::GreaterEqual),
        ("<=", ComparisonOp::LessEqual),
        (">", ComparisonOp::Greater),
        ("<", ComparisonOp::Less),
    ];
    let found = ops
        .iter()
        .filter_map(|(s, op)| text.find(s).map(|at| (at, *s, *op)))
        .min_by_key(|(at, s, _)| (*at, std::cmp::Reverse(s.len())));
    let Some((at, symbol, op)) = found else {
        return Err(SyntaxError {
            offset: 0,
            message: "expected a comparison such as `omega_s >= 80`".to_owned(),
        });
    };
    let rhs_offset = at + symbol.len();
    let (lhs, rhs) = (&text[..at], &text[rhs_offset..]);
    if ops.iter().any(|(s, _)| rhs.contains(s)) {
        return Err(SyntaxError {
            offset: rhs_offset,
            message: "only one comparison is allowed".to_owned(),
        });
    }
    let mut used = names(lhs, limits)?;
    let shift = |mut e: SyntaxError| {
        e.offset += rhs_offset;
        e
    };
    used.extend(names(rhs, limits).map_err(shift)?.into_iter().map(|mut n| {
        n.offset += rhs_offset;
        n
    }));
    Ok((
        Comparison {
            lhs,
            op,
            rhs,
            rhs_offset,
        },
        used,
    ))
}

/// What a rewritten token is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TokenClass {
    Number,
    /// A parameter, variable, input, coefficient or `t`.
    Name,
    /// The name of a function, just before its `(`.
    Function,
}

/// Checks `text` and rebuilds it with every number, name and function name passed
/// through `map`; operators and parentheses are kept, tokens are separated by spaces.
pub fn rewrite(
    text: &str,
    limits: &Limits,
    mut map: impl FnMut(TokenClass, &str) -> String,
) -> Result<String, SyntaxError> {
    names(text, limits)?;
    let tokens = tokenize(text)?;
    let mut out = String::with_capacity(text.len() * 2);
    for (i, token) in tokens.iter().enumerate() {
        // A call keeps its name and `(` together: `sin (x)` would read as sin·x elsewhere.
        let opens_call =
            token.kind == TokenKind::Open && i > 0 && tokens[i - 1].kind == TokenKind::Name;
        if i > 0 && !opens_call {
            out.push(' ');
        }
        match token.kind {
            TokenKind::Number => out.push_str(&map(TokenClass::Number, token.text)),
            TokenKind::Name => {
                let is_call = tokens.get(i + 1).is_some_and(|t| t.kind == TokenKind::Open);
                let class = if is_call {
                    TokenClass::Function
                } else {
                    TokenClass::Name
                };
                out.push_str(&map(class, token.text));
            }
            _ => out.push_str(token.text),
        }
    }
    Ok(out)
}

/// A literal's digits and its decimal exponent counted from the last digit: `1.5e-3` is
/// ("15", -4). `None` for what is not a decimal literal.
fn decimal_parts(literal: &str) -> Option<(String, i64)> {
    let lower = literal.to_ascii_lowercase();
    let (mantissa, exponent) = match lower.split_once('e') {
        Some((m, e)) => (m, e.parse::<i64>().ok()?),
        None => (lower.as_str(), 0),
    };
    let (whole, fraction) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits = format!("{whole}{fraction}");
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let digits = digits.trim_start_matches('0');
    let digits = if digits.is_empty() { "0" } else { digits };
    Some((
        digits.to_owned(),
        exponent.checked_sub(fraction.len() as i64)?,
    ))
}

/// The decimal exponent of a literal's last digit (0 for a literal that is zero, whose
/// exponent says nothing).
fn decimal_exponent(literal: &str) -> Option<i64> {
    decimal_parts(literal).map(|(digits, scale)| if digits == "0" { 0 } else { scale })
}

/// A number literal as an exact fraction `(numerator/denominator)`, so that a computer
/// algebra system reads `0.106` and `1e-5` exactly and never as a product with `e`.
/// `None` for what is not a decimal literal or has a decimal exponent beyond
/// [`MAX_DECIMAL_EXPONENT`] (which checking refuses).
pub fn exact_fraction(literal: &str) -> Option<String> {
    let (digits, scale) = decimal_parts(literal)?;
    if digits == "0" {
        return Some("(0)".to_owned());
    }
    if scale.abs() > MAX_DECIMAL_EXPONENT {
        return None;
    }
    let zeros = "0".repeat(scale.unsigned_abs() as usize);
    Some(if scale >= 0 {
        format!("({digits}{zeros})")
    } else {
        format!("({digits}/1{zeros})")
    })
}

/// True if `name` can be written in an expression as it is.
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Whether `name` is a name of a component's part as expressions read it: identifiers
/// joined by `.`, each but the last an instance, which may carry an array index
/// (`front_axle.r_w`, `stage[3].u_C`, `gearbox.stage[2].omega`); a plain identifier is one.
pub fn is_qualified_name(name: &str) -> bool {
    let bytes = name.as_bytes();
    let starts = bytes
        .first()
        .is_some_and(|&c| c.is_ascii_alphabetic() || c == b'_');
    starts && qualified_name_end(bytes, 0) == bytes.len() && !name.ends_with(']')
}

/// The instance a qualified name is inside, and its own last part: `("stage[3]", "u_C")`
/// for `stage[3].u_C`, `(None, name)` for a plain one.
pub fn split_qualified(name: &str) -> (Option<&str>, &str) {
    match name.rfind('.') {
        Some(at) => (Some(&name[..at]), &name[at + 1..]),
        None => (None, name),
    }
}

/// Where the qualified name starting at `start` (an identifier's first byte) ends.
fn qualified_name_end(bytes: &[u8], start: usize) -> usize {
    let word = |mut i: usize| {
        while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
            i += 1;
        }
        i
    };
    let mut i = word(start);
    loop {
        // An index, `[digits]`, then `.` and the next part.
        let mut j = i;
        if bytes.get(j) == Some(&b'[') {
            let digits = (j + 1..bytes.len())
                .take_while(|&k| bytes[k].is_ascii_digit())
                .count();
            if digits == 0 || bytes.get(j + 1 + digits) != Some(&b']') {
                return i;
            }
            j += digits + 2;
        }
        let next_starts = bytes
            .get(j + 1)
            .is_some_and(|&c| c.is_ascii_alphabetic() || c == b'_');
        if bytes.get(j) == Some(&b'.') && next_starts {
            i = word(j + 1);
        } else if j > i {
            // An index not followed by a part: the instance itself, read whole so that
            // the name is reported as it is written.
            return j;
        } else {
            return i;
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TokenKind {
    Number,
    Name,
    Operator,
    Open,
    Close,
    Comma,
}

#[derive(Debug, Clone)]
struct Token<'a> {
    kind: TokenKind,
    text: &'a str,
    offset: usize,
}

fn tokenize(text: &str) -> Result<Vec<Token<'_>>, SyntaxError> {
    let bytes = text.as_bytes();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        let kind = if c.is_ascii_whitespace() {
            i += 1;
            continue;
        } else if c.is_ascii_digit()
            || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                    j += 1;
                }
                if j < bytes.len() && bytes[j].is_ascii_digit() {
                    i = j;
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            if text[start..i].matches('.').count() > 1 {
                return Err(SyntaxError {
                    offset: start,
                    message: format!("`{}` is not a number", &text[start..i]),
                });
            }
            TokenKind::Number
        } else if c.is_ascii_alphabetic() || c == b'_' {
            i = qualified_name_end(bytes, i);
            TokenKind::Name
        } else {
            i += 1;
            match c {
                b'+' | b'-' | b'*' | b'/' | b'^' => TokenKind::Operator,
                b'(' => TokenKind::Open,
                b')' => TokenKind::Close,
                b',' => TokenKind::Comma,
                _ => {
                    let ch = text[start..].chars().next().unwrap_or('?');
                    return Err(SyntaxError {
                        offset: start,
                        message: format!("unexpected character `{ch}`"),
                    });
                }
            }
        };
        tokens.push(Token {
            kind,
            text: &text[start..i],
            offset: start,
        });
    }
    Ok(tokens)
}

struct Parser<'t, 'a> {
    tokens: &'t [Token<'a>],
    pos: usize,
    end: usize,
    names: Vec<NameUse>,
    /// How deep the descent is now, and how deep it may go.
    depth: usize,
    max_depth: usize,
}

impl<'a> Parser<'_, 'a> {
    fn peek(&self) -> Option<&Token<'a>> {
        self.tokens.get(self.pos)
    }

    fn at_operator(&self, ops: &[&str]) -> bool {
        self.peek()
            .is_some_and(|t| t.kind == TokenKind::Operator && ops.contains(&t.text))
    }

    fn offset(&self) -> usize {
        self.peek().map_or(self.end, |t| t.offset)
    }

    fn error_here(&self, what: &str) -> SyntaxError {
        match self.peek() {
            Some(t) => SyntaxError {
                offset: t.offset,
                message: format!("expected {what}, found `{}`", t.text),
            },
            None => SyntaxError {
                offset: self.end,
                message: format!("expected {what}, found the end of the expression"),
            },
        }
    }

    /// Runs `step` one level deeper; a text nested beyond the limit is an error, not a
    /// stack overflow.
    fn deeper(
        &mut self,
        step: impl FnOnce(&mut Self) -> Result<Node, SyntaxError>,
    ) -> Result<Node, SyntaxError> {
        if self.depth >= self.max_depth {
            return Err(SyntaxError {
                offset: self.offset(),
                message: format!(
                    "the expression is nested more than {} deep (raise it with --limit expression_depth=N)",
                    self.max_depth
                ),
            });
        }
        self.depth += 1;
        let parsed = step(self);
        self.depth -= 1;
        parsed
    }

    fn expression(&mut self) -> Result<Node, SyntaxError> {
        self.deeper(|p| {
            let first = p.term()?;
            let mut terms = vec![(false, first)];
            while let Some(op) = p.peek().filter(|_| p.at_operator(&["+", "-"])) {
                let minus = op.text == "-";
                p.pos += 1;
                terms.push((minus, p.term()?));
            }
            Ok(Node::chain(terms, Form::Sum, |acc, minus, x| {
                if minus { acc - x } else { acc + x }
            }))
        })
    }

    fn term(&mut self) -> Result<Node, SyntaxError> {
        let first = self.unary()?;
        let mut factors = vec![(false, first)];
        while let Some(op) = self.peek().filter(|_| self.at_operator(&["*", "/"])) {
            let divide = op.text == "/";
            self.pos += 1;
            factors.push((divide, self.unary()?));
        }
        Ok(Node::chain(factors, Form::Product, |acc, divide, x| {
            if divide { acc / x } else { acc * x }
        }))
    }

    fn unary(&mut self) -> Result<Node, SyntaxError> {
        if self.at_operator(&["+", "-"]) {
            let offset = self.offset();
            let minus = self.peek().is_some_and(|t| t.text == "-");
            self.pos += 1;
            let operand = self.deeper(Self::unary)?;
            if !minus {
                return Ok(operand);
            }
            return Ok(Node {
                offset,
                constant: operand.constant.map(|v| -v),
                form: Form::Negate(Box::new(operand)),
            });
        }
        let base = self.atom()?;
        if !self.at_operator(&["^"]) {
            return Ok(base);
        }
        let at = self.offset();
        self.pos += 1;
        let exponent = self.deeper(Self::unary)?;
        self.power(base, exponent, at)
    }

    /// `base^exponent`, with the exponent's size checked where it is a constant.
    fn power(&self, base: Node, exponent: Node, at: usize) -> Result<Node, SyntaxError> {
        let value = match exponent.constant {
            Some(e) => self.constant_power(base.constant, e, at)?,
            None => None,
        };
        Ok(Node {
            offset: base.offset,
            constant: value,
            form: Form::Power(Box::new(base), Box::new(exponent)),
        })
    }

    fn constant_power(
        &self,
        base: Option<f64>,
        e: f64,
        at: usize,
    ) -> Result<Option<f64>, SyntaxError> {
        let limit = if base.is_some() {
            MAX_CONSTANT_POWER
        } else {
            MAX_POWER
        };
        if e.is_nan() || e.abs() > limit {
            return Err(SyntaxError {
                offset: at,
                message: format!(
                    "the exponent {e} is larger than {limit}, the most graphsim takes for a power of {}",
                    if base.is_some() {
                        "a number"
                    } else {
                        "anything but a number"
                    }
                ),
            });
        }
        let value = base.map(|b| b.powf(e));
        match value {
            Some(v) if !v.is_finite() && base.is_some_and(f64::is_finite) => Err(SyntaxError {
                offset: at,
                message:
                    "this power of numbers is out of the range of numbers graphsim computes with"
                        .to_owned(),
            }),
            _ => Ok(value),
        }
    }

    fn atom(&mut self) -> Result<Node, SyntaxError> {
        let Some(token) = self.peek().cloned() else {
            return Err(self.error_here("a number, a name or `(`"));
        };
        match token.kind {
            TokenKind::Number => {
                self.pos += 1;
                Ok(Node {
                    offset: token.offset,
                    constant: Some(number(&token)?),
                    form: Form::Number,
                })
            }
            TokenKind::Open => {
                self.pos += 1;
                let value = self.expression()?;
                self.close()?;
                Ok(value)
            }
            TokenKind::Name => self.name_or_call(&token),
            _ => Err(self.error_here("a number, a name or `(`")),
        }
    }

    fn name_or_call(&mut self, token: &Token<'a>) -> Result<Node, SyntaxError> {
        self.pos += 1;
        let is_call = self.peek().is_some_and(|t| t.kind == TokenKind::Open);
        if !is_call {
            if FUNCTIONS.contains(&token.text) {
                return Err(SyntaxError {
                    offset: token.offset,
                    message: format!(
                        "the function `{}` needs an argument in parentheses",
                        token.text
                    ),
                });
            }
            self.names.push(NameUse {
                name: token.text.to_owned(),
                offset: token.offset,
            });
            return Ok(Node {
                offset: token.offset,
                constant: None,
                form: Form::Name(token.text.to_owned()),
            });
        }
        let Some(&function) = FUNCTIONS.iter().find(|&&f| f == token.text) else {
            return Err(SyntaxError {
                offset: token.offset,
                message: format!(
                    "`{}` is not a known function (known: {})",
                    token.text,
                    FUNCTIONS.join(", ")
                ),
            });
        };
        self.pos += 1;
        let argument = self.expression()?;
        if self.peek().is_some_and(|t| t.kind == TokenKind::Comma) {
            return Err(SyntaxError {
                offset: self.tokens[self.pos].offset,
                message: format!("`{}` takes one argument", token.text),
            });
        }
        self.close()?;
        // A function of a constant is a constant, but its value is symbolica's to
        // compute; nothing here needs it.
        Ok(Node {
            offset: token.offset,
            constant: None,
            form: Form::Call(function, Box::new(argument)),
        })
    }

    fn close(&mut self) -> Result<(), SyntaxError> {
        if self.peek().is_some_and(|t| t.kind == TokenKind::Close) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.error_here("`)`"))
        }
    }
}

impl Node {
    /// One operand alone, or the sum or product `form` of several, folded by `apply`
    /// where every operand is a constant.
    fn chain(
        mut operands: Vec<(bool, Node)>,
        form: fn(Vec<(bool, Node)>) -> Form,
        apply: fn(f64, bool, f64) -> f64,
    ) -> Node {
        if let [(false, _)] = operands.as_slice() {
            return operands.swap_remove(0).1;
        }
        let constant = operands
            .iter()
            .try_fold(None, |acc: Option<f64>, (flag, node)| {
                let x = node.constant?;
                Some(Some(acc.map_or(x, |a| apply(a, *flag, x))))
            });
        Node {
            offset: operands[0].1.offset,
            constant: constant.flatten(),
            form: form(operands),
        }
    }
}

/// A number literal's value; one too long or out of range is an error.
fn number(token: &Token<'_>) -> Result<f64, SyntaxError> {
    if token.text.len() > MAX_LITERAL {
        return Err(SyntaxError {
            offset: token.offset,
            message: format!(
                "a number of {} characters is longer than the {MAX_LITERAL} graphsim reads",
                token.text.len()
            ),
        });
    }
    let value = match token.text.parse::<f64>() {
        Ok(v) if v.is_finite() => v,
        _ => {
            return Err(SyntaxError {
                offset: token.offset,
                message: format!(
                    "`{}` is out of the range of numbers graphsim computes with",
                    token.text
                ),
            });
        }
    };
    if let Some(scale) = decimal_exponent(token.text)
        && scale.abs() > MAX_DECIMAL_EXPONENT
    {
        return Err(SyntaxError {
            offset: token.offset,
            message: format!(
                "`{}` has the decimal exponent {scale}, beyond the ±{MAX_DECIMAL_EXPONENT} graphsim reads \
                 (MAX_DECIMAL_EXPONENT: a number that small or large is out of the range of f64)",
                token.text
            ),
        });
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    // The default limits, which the tests of sizes below are written against.
    fn names(text: &str) -> Result<Vec<NameUse>, SyntaxError> {
        super::names(text, &Limits::default())
    }

    fn comparison(text: &str) -> Result<(Comparison<'_>, Vec<NameUse>), SyntaxError> {
        super::comparison(text, &Limits::default())
    }

    fn rewrite(
        text: &str,
        map: impl FnMut(TokenClass, &str) -> String,
    ) -> Result<String, SyntaxError> {
        super::rewrite(text, &Limits::default(), map)
    }

    fn used(text: &str) -> Vec<String> {
        names(text).unwrap().into_iter().map(|n| n.name).collect()
    }

    #[test]
    fn lists_names_but_not_functions() {
        assert_eq!(
            used("rho*(Rp^2*omega_p + Rp*Q/A*tan(alpha_p)) - 1.5e-3*sign(Q)"),
            ["rho", "Rp", "omega_p", "Rp", "Q", "A", "alpha_p", "Q"]
        );
        assert_eq!(used("-x^-2"), ["x"]);
    }

    #[test]
    fn reports_where_the_text_goes_wrong() {
        assert_eq!(names("a + * b").unwrap_err().offset, 4);
        assert_eq!(names("(a + b").unwrap_err().offset, 6);
        assert_eq!(names("a b").unwrap_err().offset, 2);
        assert_eq!(names("sinh(a)").unwrap_err().offset, 0);
        assert_eq!(names("a $ b").unwrap_err().offset, 2);
        assert_eq!(names("1.2.3").unwrap_err().offset, 0);
        assert_eq!(names("").unwrap_err().offset, 0);
        assert!(names("tan").is_err());
    }

    #[test]
    fn rewrites_tokens_and_reads_numbers_exactly() {
        let out = rewrite("2*sin(x) - 1.5e-3/y", |class, text| match class {
            TokenClass::Number => exact_fraction(text).unwrap(),
            TokenClass::Name => format!("v_{text}"),
            TokenClass::Function => text.to_uppercase(),
        })
        .unwrap();
        assert_eq!(out, "(2) * SIN( v_x ) - (15/10000) / v_y");
        assert_eq!(exact_fraction("0.106").as_deref(), Some("(106/1000)"));
        assert_eq!(exact_fraction("840").as_deref(), Some("(840)"));
        assert_eq!(exact_fraction("2.5E2").as_deref(), Some("(250)"));
        assert_eq!(exact_fraction(".5").as_deref(), Some("(5/10)"));
        assert_eq!(exact_fraction("0").as_deref(), Some("(0)"));
        assert_eq!(exact_fraction("0.0e-2147483648").as_deref(), Some("(0)"));
        assert_eq!(exact_fraction("1e-2147483648"), None);
        assert_eq!(exact_fraction("1e-99999999999999999999"), None);
    }

    /// A decimal exponent far below zero is refused like one far above it, by a bound
    /// that names itself; a zero with any exponent is zero.
    #[test]
    fn bounds_negative_decimal_exponents() {
        for text in ["c*1e-2147483648", "c*1e-401", "c*1.5e-400"] {
            let e = names(text).unwrap_err();
            assert!(e.message.contains("MAX_DECIMAL_EXPONENT"), "{text}: {e}");
        }
        assert!(names("c*1e-400").is_ok());
        assert!(names("c*0e-2147483648").is_ok());
        let e = names("c*1e999").unwrap_err();
        assert!(e.message.contains("out of the range"), "{e}");
    }

    /// Every size a text controls is refused with its offset, never a stack overflow or
    /// an exponent symbolica would spend forever on.
    #[test]
    fn refuses_what_would_not_end() {
        let deep = format!("{}x{}", "(".repeat(100_000), ")".repeat(100_000));
        let e = names(&deep).unwrap_err();
        assert!(e.message.contains("nested more than"), "{e}");
        let signs = format!("{}x", "- ".repeat(100_000));
        assert!(
            names(&signs)
                .unwrap_err()
                .message
                .contains("nested more than")
        );
        let powers = format!("x{}", "^x".repeat(100_000));
        assert!(
            names(&powers)
                .unwrap_err()
                .message
                .contains("nested more than")
        );
        let nested_within_the_limit = format!("{}x{}", "(".repeat(150), ")".repeat(150));
        assert!(names(&nested_within_the_limit).is_ok());
        let e = names("2*1e999").unwrap_err();
        assert_eq!(e.offset, 2);
        assert!(e.message.contains("out of the range"), "{e}");
        assert!(
            names(&"1".repeat(65))
                .unwrap_err()
                .message
                .contains("longer than")
        );
        assert!(names(&"1".repeat(64)).is_ok());
        assert_eq!(names("x^1000").unwrap_err().offset, 1);
        assert!(names("(1/2)^100000").is_err());
        assert!(names("2^(10^10)").is_err());
        assert!(
            names("10^400")
                .unwrap_err()
                .message
                .contains("out of the range")
        );
        for fine in [
            "x^2",
            "x^-2",
            "x^0.5",
            "2^10",
            "(1/2)^1000",
            "x^y",
            "x^(2*3)",
        ] {
            assert!(names(fine).is_ok(), "{fine}");
        }
        let long = "x+".repeat(600_000) + "x";
        assert!(
            names(&long)
                .unwrap_err()
                .message
                .contains("expression_bytes")
        );
    }

    #[test]
    fn splits_comparisons() {
        let (c, used) = comparison("omega_s >= 80").unwrap();
        assert_eq!(
            (c.lhs.trim(), c.op, c.rhs.trim()),
            ("omega_s", ComparisonOp::GreaterEqual, "80")
        );
        assert_eq!(used.len(), 1);
        let (c, _) = comparison("x < y").unwrap();
        assert_eq!(c.op, ComparisonOp::Less);
        let err = comparison("x < y +").unwrap_err();
        assert_eq!(err.offset, 7);
        assert!(comparison("x + y").is_err());
    }
}
