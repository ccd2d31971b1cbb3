//! Expression swell in algebraic loops. Solving a residual divides by its coefficient,
//! and the coefficient and the rest both repeat what earlier substitutions put there, so
//! in a loop of elements that name each other's variables (a loss whose value names a
//! damper's force) every step can multiply an equation's size: eight dampers took
//! minutes. A solution that grows past [`SETTLE_BYTES`] is written over a common
//! denominator, which cancels what the substitutions repeated; small ones keep their
//! shape, so the equations of ordinary models read as their authors wrote them. What
//! still grows meets the `equation_bytes` limit.

use super::symbols::{children, substitute_map};
use graphsim_core::{Limits, OverLimit};
use std::cell::Cell;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::panic::AssertUnwindSafe;
use std::sync::Once;
use symbolica::atom::{Atom, AtomCore, AtomView, Symbol};

/// Solutions up to this size are left as derived (the shipped models' largest is 169).
const SETTLE_BYTES: usize = 1024;

/// Terms one power or product of sums in a solution may expand into: past this,
/// writing it over a common denominator would stall on a user's `(a + b + c)^90`.
const SETTLE_TERMS: f64 = 1e5;

/// Characters of the longest number a solution written over a common denominator may
/// hold.
const SETTLE_DIGITS: usize = 12;

/// `solution`, over a common denominator once it has swollen and that is cheap.
pub(super) fn settled(solution: Atom) -> Atom {
    if bytes(&solution) <= SETTLE_BYTES as u64 {
        return solution;
    }
    if costly_to_settle(solution.as_view()) || !finite_at_a_probe(&solution) {
        return solution;
    }
    match quietly(|| solution.together()) {
        Some(together) if bytes(&together) < bytes(&solution) => together,
        _ => solution,
    }
}

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

/// `f`'s value, or `None` if it panicked, without the panic's report. `together` panics
/// on a denominator that its common form shows to be zero (`1/((x + 1)^2 - x^2 - 2x - 1)`
/// in a user's value, or a coefficient the elimination could not see was zero); such a
/// solution keeps its shape and the mode's own checks judge it. Other panics, and
/// panics on other threads, are reported as before.
fn quietly<R>(f: impl FnOnce() -> R) -> Option<R> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let report = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                report(info);
            }
        }));
    });
    QUIET.with(|quiet| quiet.set(true));
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|quiet| quiet.set(false));
    outcome.ok()
}

/// `atom` against the `equation_bytes` limit.
pub(super) fn bounded(
    atom: &Atom,
    limits: &Limits,
    what: impl FnOnce() -> String,
) -> Result<(), OverLimit> {
    bounded_size(bytes(atom), limits, what)
}

/// `atom` with the symbols `values` names replaced, once the size that gives has been
/// counted against the `equation_bytes` limit: a residual that names an unknown a
/// thousand times, given a megabyte's solution, would be a gigabyte at once.
pub(super) fn substituted(
    atom: &Atom,
    values: &HashMap<Symbol, Atom>,
    limits: &Limits,
    what: impl FnOnce() -> String,
) -> Result<Atom, OverLimit> {
    let mut size = bytes(atom);
    let mut pending = vec![atom.as_view()];
    while let Some(v) = pending.pop() {
        if let AtomView::Var(var) = v
            && let Some(value) = values.get(&var.get_symbol())
        {
            size = size.saturating_add(bytes(value));
        }
        pending.extend(children(v));
    }
    bounded_size(size, limits, what)?;
    Ok(substitute_map(atom, values))
}

/// `size` against the `equation_bytes` limit.
fn bounded_size(
    size: u64,
    limits: &Limits,
    what: impl FnOnce() -> String,
) -> Result<(), OverLimit> {
    if size > limits.equation_bytes as u64 {
        limits.check("equation_bytes", what(), size)
    } else {
        Ok(())
    }
}

fn bytes(atom: &Atom) -> u64 {
    atom.as_view().get_byte_size() as u64
}

/// Whether `solution` is finite at a point of its own: a denominator that vanishes
/// there is (almost surely) zero everywhere, an elimination that divided by a coefficient
/// only its common denominator shows to be zero, which `together` cannot invert. Such a
/// solution keeps its shape and the mode's own checks judge it.
fn finite_at_a_probe(solution: &Atom) -> bool {
    let values: HashMap<Atom, f64> = solution
        .get_all_symbols(false)
        .into_iter()
        .map(|symbol| (Atom::var(symbol), probe_value(symbol.get_name())))
        .collect();
    solution
        .evaluate(&values)
        .is_ok_and(|value: f64| value.is_finite() && value.abs() < PROBE_MAGNITUDE)
}

/// Past this the value at the probe is a near-zero denominator's rounding, not a value.
const PROBE_MAGNITUDE: f64 = 1e12;

/// A value in [0.6, 1.6) from the name, so that no two symbols share it.
fn probe_value(name: &str) -> f64 {
    let mut hasher = std::hash::DefaultHasher::new();
    name.hash(&mut hasher);
    0.6 + (hasher.finish() % 1_000_003) as f64 / 1_000_003.0
}

/// Whether a common denominator of `view` would cost more than it saves: one power or
/// product of sums in it expands into more than [`SETTLE_TERMS`] terms (an integer power
/// `n` of a sum of `t` terms gives the `C(n + t - 1, n)` monomials of its expansion, a
/// product the product of its factors' term counts), or a number in it has more than
/// [`SETTLE_DIGITS`] characters (the greatest common divisors then work in large
/// integers, and a literal like `435.805582240753` under a square root took minutes).
/// Each power or product is looked at alone, because what swelling nests is what a common
/// denominator cancels; what a user wrote in one is what it cannot.
fn costly_to_settle(view: AtomView<'_>) -> bool {
    let summands = |v: AtomView<'_>| match v {
        AtomView::Add(sum) => sum.iter().count() as f64,
        _ => 1.0,
    };
    let mut pending = vec![view];
    while let Some(v) = pending.pop() {
        let expansion = match v {
            AtomView::Pow(power) => {
                let (base, exponent) = power.get_base_exp();
                match exponent.to_owned().to_string().parse::<i64>() {
                    Ok(n) => monomials(summands(base), n.unsigned_abs()),
                    Err(_) => 1.0,
                }
            }
            AtomView::Mul(product) => product.iter().map(summands).product(),
            AtomView::Num(_) if v.to_string().len() > SETTLE_DIGITS => return true,
            AtomView::Add(_) | AtomView::Fun(_) | AtomView::Var(_) | AtomView::Num(_) => 1.0,
        };
        if expansion > SETTLE_TERMS {
            return true;
        }
        pending.extend(children(v));
    }
    false
}

/// The monomials of `(x_1 + … + x_t)^n`: `C(n + t - 1, n)`, saturating to infinity.
fn monomials(t: f64, n: u64) -> f64 {
    if t <= 1.0 || n == 0 {
        return 1.0;
    }
    let k = n.min(t as u64 - 1) as f64;
    let total = n as f64 + t - 1.0;
    (0..k as u64).fold(1.0, |c, i| c * (total - i as f64) / (i as f64 + 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomials_count_the_expansion() {
        // (a + b)^3: a^3, a^2 b, a b^2, b^3; (a + b + c)^2: six.
        assert_eq!(monomials(2.0, 3), 4.0);
        assert_eq!(monomials(3.0, 2), 6.0);
        assert_eq!(monomials(1.0, 50), 1.0);
        assert!(monomials(10.0, 30) > 2e8);
    }
}
