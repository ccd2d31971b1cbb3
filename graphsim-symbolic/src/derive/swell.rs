//! Expression swell in algebraic loops. Solving a residual divides by its coefficient,
//! and the coefficient and the rest both repeat what earlier substitutions put there, so
//! in a loop of elements that name each other's variables (a loss whose value names a
//! damper's force) every step can multiply an equation's size: eight dampers took
//! minutes. A solution that grows past [`SETTLE_BYTES`] is written over a common
//! denominator, which cancels what the substitutions repeated; small ones keep their
//! shape, so the equations of ordinary models read as their authors wrote them. What
//! still grows meets the `equation_bytes` limit.

use graphsim_core::{Limits, OverLimit};
use symbolica::atom::{Atom, AtomCore, AtomView};

/// Solutions up to this size are left as derived (the shipped models' largest is 169).
const SETTLE_BYTES: usize = 1024;

/// Terms one power or product of sums in a solution may expand into: past this,
/// writing it over a common denominator would stall on a user's `(a + b + c)^90`.
const SETTLE_TERMS: f64 = 1e5;

/// `solution`, over a common denominator once it has swollen and that is cheap.
pub(super) fn settled(solution: Atom) -> Atom {
    if bytes(&solution) <= SETTLE_BYTES as u64 {
        return solution;
    }
    if largest_expansion(solution.as_view()) > SETTLE_TERMS {
        return solution;
    }
    let together = solution.together();
    if bytes(&together) < bytes(&solution) {
        together
    } else {
        solution
    }
}

/// `atom` against the `equation_bytes` limit.
pub(super) fn bounded(atom: &Atom, what: impl FnOnce() -> String) -> Result<(), OverLimit> {
    let limits = Limits::current();
    let size = bytes(atom);
    if size > limits.equation_bytes as u64 {
        limits.check("equation_bytes", what(), size)
    } else {
        Ok(())
    }
}

fn bytes(atom: &Atom) -> u64 {
    atom.as_view().get_byte_size() as u64
}

/// The most terms any one power or product of sums in `view` expands into, each looked
/// at alone: an integer power `n` of a sum of `t` terms gives the `C(n + t - 1, n)`
/// monomials of its expansion, a product the product of its factors' term counts. Alone,
/// because what swelling nests is what a common denominator cancels; what a user wrote
/// in one power or product is what it cannot.
fn largest_expansion(view: AtomView<'_>) -> f64 {
    let summands = |v: AtomView<'_>| match v {
        AtomView::Add(sum) => sum.iter().count() as f64,
        _ => 1.0,
    };
    let mut largest: f64 = 1.0;
    let mut pending = vec![view];
    while let Some(v) = pending.pop() {
        match v {
            AtomView::Pow(power) => {
                let (base, exponent) = power.get_base_exp();
                if let Ok(n) = exponent.to_owned().to_string().parse::<i64>() {
                    largest = largest.max(monomials(summands(base), n.unsigned_abs()));
                }
                pending.extend([base, exponent]);
            }
            AtomView::Mul(product) => {
                largest = largest.max(product.iter().map(summands).product());
                pending.extend(product.iter());
            }
            AtomView::Add(sum) => pending.extend(sum.iter()),
            AtomView::Fun(f) => pending.extend(f.iter()),
            AtomView::Var(_) | AtomView::Num(_) => {}
        }
    }
    largest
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
        assert!(monomials(10.0, 30.0 as u64) > 2e8);
    }
}
