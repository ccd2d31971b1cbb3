//! Physical dimensions and the unit strings of model files.
//!
//! A unit string (`"N*m*s/rad"`, `"kg/m^3"`, `"km/h"`) is read into its [`Dimension`]:
//! the powers of the seven SI base dimensions. Only the dimension is kept, not the scale:
//! unit checking asks whether an equation can hold in any consistent set of units, and a
//! model's numbers are the user's to give in the units they declare. Plane angle is
//! dimensionless, as in SI, so `rad`, `deg` and `rev` are pure numbers, `N*m/rad` is a
//! torque per radian that reads as `N*m`, and `rpm` is a frequency.

use std::fmt;

/// The SI base dimensions, in the order [`Dimension`] keeps their powers, each shown as
/// its base unit.
const BASE_UNITS: [&str; 7] = ["kg", "m", "s", "A", "K", "mol", "cd"];

/// Exponents are kept in twelfths, so that square and cube roots of any product of whole
/// powers stay exact without fractions to reduce.
const PARTS: i32 = 12;

/// The powers of the SI base dimensions (mass, length, time, current, temperature,
/// amount, luminous intensity).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Dimension([i32; 7]);

impl Dimension {
    /// A pure number.
    pub const NONE: Dimension = Dimension([0; 7]);
    pub const MASS: Dimension = Dimension::base(0);
    pub const LENGTH: Dimension = Dimension::base(1);
    pub const TIME: Dimension = Dimension::base(2);
    pub const CURRENT: Dimension = Dimension::base(3);
    pub const TEMPERATURE: Dimension = Dimension::base(4);
    pub const AMOUNT: Dimension = Dimension::base(5);
    pub const LUMINOUS_INTENSITY: Dimension = Dimension::base(6);

    const fn base(index: usize) -> Dimension {
        let mut powers = [0; 7];
        powers[index] = PARTS;
        Dimension(powers)
    }

    pub fn is_none(self) -> bool {
        self == Dimension::NONE
    }

    pub fn times(self, other: Dimension) -> Dimension {
        Dimension(std::array::from_fn(|i| {
            self.0[i].saturating_add(other.0[i])
        }))
    }

    pub fn over(self, other: Dimension) -> Dimension {
        Dimension(std::array::from_fn(|i| {
            self.0[i].saturating_sub(other.0[i])
        }))
    }

    /// The dimension raised to `exponent`, or `None` when a power comes out as no
    /// whole number of twelfths (`m^0.3`) and so is no dimension.
    pub fn power(self, exponent: f64) -> Option<Dimension> {
        let mut powers = [0; 7];
        for (out, &p) in powers.iter_mut().zip(&self.0) {
            let scaled = f64::from(p) * exponent;
            let rounded = scaled.round();
            if (scaled - rounded).abs() > 1e-9 || rounded.abs() > f64::from(i32::MAX / 2) {
                return None;
            }
            *out = rounded as i32;
        }
        Some(Dimension(powers))
    }
}

/// Written in base units, `kg*m^2/s^2`; a pure number is `1`.
impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let power = |p: i32| {
            if p % PARTS == 0 {
                format!("{}", p / PARTS)
            } else {
                let g = gcd(p.unsigned_abs(), PARTS.unsigned_abs());
                format!(
                    "({}/{})",
                    i64::from(p) / i64::from(g),
                    PARTS.unsigned_abs() / g
                )
            }
        };
        let part = |unit: &str, p: i32| {
            if p == PARTS {
                unit.to_owned()
            } else {
                format!("{unit}^{}", power(p))
            }
        };
        let above: Vec<String> = BASE_UNITS
            .iter()
            .zip(self.0)
            .filter(|(_, p)| *p > 0)
            .map(|(u, p)| part(u, p))
            .collect();
        let below: Vec<String> = BASE_UNITS
            .iter()
            .zip(self.0)
            .filter(|(_, p)| *p < 0)
            .map(|(u, p)| part(u, p.saturating_neg()))
            .collect();
        let top = if above.is_empty() {
            "1".to_owned()
        } else {
            above.join("*")
        };
        match below.len() {
            0 => f.write_str(&top),
            1 => write!(f, "{top}/{}", below[0]),
            _ => write!(f, "{top}/({})", below.join("*")),
        }
    }
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The units a unit string may name, each with its dimension, written as a product of
/// base dimensions' powers (mass, length, time, current, temperature).
const UNITS: &[(&str, [i32; 5])] = &[
    ("1", [0, 0, 0, 0, 0]),
    ("g", [1, 0, 0, 0, 0]),
    ("t", [1, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0]),
    ("s", [0, 0, 1, 0, 0]),
    ("min", [0, 0, 1, 0, 0]),
    ("h", [0, 0, 1, 0, 0]),
    ("A", [0, 0, 0, 1, 0]),
    ("K", [0, 0, 0, 0, 1]),
    ("degC", [0, 0, 0, 0, 1]),
    ("rad", [0, 0, 0, 0, 0]),
    ("deg", [0, 0, 0, 0, 0]),
    ("rev", [0, 0, 0, 0, 0]),
    ("sr", [0, 0, 0, 0, 0]),
    ("percent", [0, 0, 0, 0, 0]),
    ("Hz", [0, 0, -1, 0, 0]),
    ("rpm", [0, 0, -1, 0, 0]),
    ("N", [1, 1, -2, 0, 0]),
    ("J", [1, 2, -2, 0, 0]),
    ("Wh", [1, 2, -2, 0, 0]),
    ("W", [1, 2, -3, 0, 0]),
    ("Pa", [1, -1, -2, 0, 0]),
    ("bar", [1, -1, -2, 0, 0]),
    ("L", [0, 3, 0, 0, 0]),
    ("l", [0, 3, 0, 0, 0]),
    ("C", [0, 0, 1, 1, 0]),
    ("V", [1, 2, -3, -1, 0]),
    ("ohm", [1, 2, -3, -2, 0]),
    ("S", [-1, -2, 3, 2, 0]),
    ("F", [-1, -2, 4, 2, 0]),
    ("H", [1, 2, -2, -2, 0]),
    ("Wb", [1, 2, -2, -1, 0]),
    ("T", [1, 0, -2, -1, 0]),
];

/// The SI prefixes a unit may carry (`km`, `mA`, `kPa`, `uF`); only the symbol matters
/// here, the scale does not enter a dimension.
const PREFIXES: &[&str] = &["G", "M", "k", "h", "da", "d", "c", "m", "u", "µ", "n", "p"];

/// The units that take no prefix: `min` is not milli-inches, `h` not a hecto-nothing.
const NO_PREFIX: &[&str] = &[
    "1", "min", "h", "degC", "rad", "deg", "rev", "sr", "percent", "rpm",
];

/// The units, besides the base units, that a unit string may name.
pub const KNOWN_UNITS: &str = "kg, g, t, m, s, min, h, A, K, degC, mol, cd, rad, deg, rev, sr, percent, Hz, rpm, \
N, J, Wh, W, Pa, bar, L, C, V, ohm, S, F, H, Wb, T, and 1; SI prefixes (G M k h da d c m u n p) on any of them \
but min, h, degC, the angles, percent and rpm";

/// A unit string that names no dimension.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message} (at character {})", .offset + 1)]
pub struct UnitError {
    pub offset: usize,
    pub message: String,
}

/// The dimension of one unit symbol, prefixed or not.
fn symbol(name: &str) -> Option<Dimension> {
    let of = |powers: &[i32; 5]| {
        Dimension(std::array::from_fn(|i| {
            powers.get(i).copied().unwrap_or(0) * PARTS
        }))
    };
    let exact = |name: &str| match name {
        "mol" => Some(Dimension::AMOUNT),
        "cd" => Some(Dimension::LUMINOUS_INTENSITY),
        _ => UNITS.iter().find(|(n, _)| *n == name).map(|(_, p)| of(p)),
    };
    exact(name).or_else(|| {
        PREFIXES.iter().find_map(|prefix| {
            let rest = name.strip_prefix(prefix)?;
            (!rest.is_empty() && !NO_PREFIX.contains(&rest))
                .then(|| exact(rest))
                .flatten()
        })
    })
}

/// Reads a unit string: unit symbols joined by `*` and `/`, each with an optional
/// integer power `^2`, `^-1` or `^(-1)`, in parentheses where needed; `1` is a pure
/// number. `*` and `/` bind left to right, so `N*m*s/rad` is (N·m·s)/rad and `W/m^2/K` is
/// W/(m²·K).
pub fn parse_unit(text: &str) -> Result<Dimension, UnitError> {
    const LONGEST: usize = 200;
    if text.len() > LONGEST {
        return Err(UnitError {
            offset: LONGEST,
            message: format!("a unit is at most {LONGEST} characters"),
        });
    }
    let mut reader = UnitReader { text, pos: 0 };
    let dimension = reader.product(0)?;
    reader.skip_spaces();
    if reader.pos < text.len() {
        return Err(reader.error("expected `*`, `/` or the end of the unit"));
    }
    Ok(dimension)
}

struct UnitReader<'a> {
    text: &'a str,
    pos: usize,
}

impl UnitReader<'_> {
    fn error(&self, message: &str) -> UnitError {
        UnitError {
            offset: self.pos,
            message: message.to_owned(),
        }
    }

    fn skip_spaces(&mut self) {
        let rest = &self.text[self.pos..];
        self.pos += rest.len() - rest.trim_start().len();
    }

    fn eat(&mut self, c: char) -> bool {
        self.skip_spaces();
        let found = self.text[self.pos..].starts_with(c);
        if found {
            self.pos += c.len_utf8();
        }
        found
    }

    fn product(&mut self, depth: usize) -> Result<Dimension, UnitError> {
        let mut dimension = self.factor(depth)?;
        loop {
            if self.eat('*') {
                dimension = dimension.times(self.factor(depth)?);
            } else if self.eat('/') {
                dimension = dimension.over(self.factor(depth)?);
            } else {
                return Ok(dimension);
            }
        }
    }

    fn factor(&mut self, depth: usize) -> Result<Dimension, UnitError> {
        const DEEPEST: usize = 8;
        let base = if self.eat('(') {
            if depth >= DEEPEST {
                return Err(self.error("the unit is nested too deep"));
            }
            let inner = self.product(depth + 1)?;
            if !self.eat(')') {
                return Err(self.error("expected `)`"));
            }
            inner
        } else {
            self.symbol()?
        };
        if !self.eat('^') {
            return Ok(base);
        }
        let exponent = self.exponent()?;
        base.power(f64::from(exponent))
            .ok_or_else(|| self.error("the power is too large"))
    }

    fn symbol(&mut self) -> Result<Dimension, UnitError> {
        self.skip_spaces();
        let start = self.pos;
        let rest = &self.text[start..];
        let len = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let name = &rest[..len];
        if name.is_empty() {
            return Err(self.error("expected a unit such as `m`, `N` or `1`"));
        }
        let dimension = symbol(name).ok_or_else(|| UnitError {
            offset: start,
            message: format!("`{name}` is not a unit graphsim knows (it knows {KNOWN_UNITS})"),
        })?;
        self.pos += len;
        Ok(dimension)
    }

    fn exponent(&mut self) -> Result<i32, UnitError> {
        let parenthesized = self.eat('(');
        self.skip_spaces();
        let rest = &self.text[self.pos..];
        let sign = usize::from(rest.starts_with('-') || rest.starts_with('+'));
        let digits = rest[sign..]
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len() - sign);
        let exponent = rest[..sign + digits]
            .parse::<i32>()
            .ok()
            .filter(|e| e.abs() <= 12)
            .ok_or_else(|| {
                self.error("expected a whole power from -12 to 12, such as `2` or `-1`")
            })?;
        self.pos += sign + digits;
        if parenthesized && !self.eat(')') {
            return Err(self.error("expected `)`"));
        }
        Ok(exponent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dim(text: &str) -> String {
        parse_unit(text)
            .map(|d| d.to_string())
            .unwrap_or_else(|e| format!("error: {e}"))
    }

    #[test]
    fn derived_units_reduce_to_their_base_units() {
        assert_eq!(dim("N"), "kg*m/s^2");
        assert_eq!(dim("N*m*s/rad"), "kg*m^2/s");
        assert_eq!(dim("kg*m^2"), "kg*m^2");
        assert_eq!(dim("Pa"), "kg/(m*s^2)");
        assert_eq!(dim("m^3/s"), "m^3/s");
        assert_eq!(dim("ohm"), dim("V/A"));
        assert_eq!(dim("H"), dim("V*s/A"));
        assert_eq!(dim("F"), dim("A*s/V"));
        assert_eq!(dim("W"), dim("J/s"));
        assert_eq!(dim("J"), dim("N*m"));
        assert_eq!(dim("Hz"), "1/s");
        assert_eq!(dim("rpm"), dim("rad/s"));
        assert_eq!(dim("deg"), "1");
        assert_eq!(dim("1"), "1");
        assert_eq!(dim("km/h"), dim("m/s"));
        assert_eq!(dim("kPa"), dim("Pa"));
        assert_eq!(dim("uF"), dim("F"));
        assert_eq!(dim("W/m^2/K"), dim("W/(m^2*K)"));
        assert_eq!(dim("m^-1"), dim("1/m"));
        assert_eq!(dim("m^(-1)"), dim("1/m"));
        assert_eq!(dim("mol"), "mol");
    }

    #[test]
    fn roots_of_dimensions_stay_exact() {
        let area = parse_unit("m^2").unwrap_or_default();
        assert_eq!(area.power(0.5), Some(Dimension::LENGTH));
        assert_eq!(
            Dimension::LENGTH
                .power(0.5)
                .map(|d| d.to_string())
                .as_deref(),
            Some("m^(1/2)")
        );
        assert_eq!(Dimension::LENGTH.power(0.3), None);
    }

    #[test]
    fn says_what_is_not_a_unit() {
        assert!(
            dim("furlong").contains("`furlong` is not a unit"),
            "{}",
            dim("furlong")
        );
        assert!(dim("kmin").contains("not a unit"));
        assert!(dim("N*").contains("expected a unit"));
        assert!(dim("m^x").contains("whole power"));
        assert!(dim("m^99").contains("whole power"));
        assert!(dim("(m").contains("`)`"));
        assert!(dim("m m").contains("expected `*`"));
        assert!(dim(&"(".repeat(50)).contains("nested"));
    }
}
