//! Step-size control: the first step's size from the problem's own scales, and a
//! proportional-integral controller for every step after it.

/// The PI (Gustafsson) controller of Hairer, Nørsett and Wanner (II, IV.2): the next step
/// from this step's error and the last accepted one's, so that the size settles instead
/// of overshooting into a rejection after every run of growth.
#[derive(Debug, Clone)]
pub(super) struct StepControl {
    /// Exponent of this step's error, 1/k − 0.75 β = 0.7/k (k the error estimate's
    /// order + 1).
    alpha: f64,
    /// Exponent of the last accepted step's error.
    beta: f64,
    /// β times the logarithm of the last accepted step's error (floored at 1e-4, so that
    /// one very accurate step does not license a huge next one): the law's two powers
    /// as one `exp` of a difference of logarithms, one `ln` and one `exp` a step.
    previous: f64,
    /// The step before was rejected: do not grow on the first accepted one after it.
    after_rejection: bool,
}

/// The smallest error the law takes from an accepted step.
const ERROR_FLOOR: f64 = 1e-4;
/// Safety factor on the predicted optimum.
const SAFETY: f64 = 0.9;
/// The most a step may shrink or grow at once.
const SHRINK_LIMIT: f64 = 0.2;
const GROWTH_LIMIT: f64 = 10.0;
/// β k, the weight of the last error: Gustafsson's 0.4, for the methods without their own.
/// Measured on the paper-forward run (rate evaluations / rejected steps) for 0.2 (Hairer's
/// DOPRI5 default, β = 0.04), 0.3 and 0.4: RKF45 at rtol 1e-5 2818 / 63, 2811 / 49,
/// 2775 / 5; at 1e-7 4014 / 22, 4179 / 12, 4672 / 5. Less memory saves evaluations at tight
/// tolerances, but RKF45's longer steps put the events' location on its coarser (Hermite)
/// interpolant: at 0.3 the scenario's own run stops 3.8e-4 past its threshold of 80 rad/s,
/// more than the 1e-4 the Python package's test allows, which 0.4 meets.
pub(super) const GUSTAFSSON_MEMORY: f64 = 0.4;

impl StepControl {
    /// A controller for a method whose error estimate has exponent `exponent` = 1/k,
    /// weighing the last accepted error by `memory` = β k.
    pub(super) fn new(exponent: f64, memory: f64) -> StepControl {
        let beta = memory * exponent;
        StepControl {
            alpha: exponent - 0.75 * beta,
            beta,
            previous: beta * ERROR_FLOOR.ln(),
            after_rejection: false,
        }
    }

    /// The size after a step of size `h` with error `err` (RMS of error over tolerance):
    /// accepted when `err` ≤ 1.
    pub(super) fn next(&mut self, h: f64, err: f64) -> f64 {
        // ln 0 = −∞, whose exp is 0: an exact step grows by the limit.
        let log_err = err.ln();
        if err > 1.0 {
            self.after_rejection = true;
            let own = (self.alpha * log_err).exp();
            return h / (own / SAFETY).min(1.0 / SHRINK_LIMIT);
        }
        let ratio = (self.alpha * log_err - self.previous).exp();
        let shrink = (ratio / SAFETY).clamp(1.0 / GROWTH_LIMIT, 1.0 / SHRINK_LIMIT);
        self.previous = self.beta * log_err.max(ERROR_FLOOR.ln());
        let grown = h / shrink;
        if std::mem::take(&mut self.after_rejection) {
            grown.min(h)
        } else {
            grown
        }
    }

    /// After a step that failed outright (a value not finite): shrink hard, and do not
    /// grow on the next accepted step.
    pub(super) fn failed(&mut self, h: f64) -> f64 {
        self.after_rejection = true;
        h * 0.25
    }
}

/// The first step's size (Hairer, Nørsett and Wanner I, II.4): a step over which an
/// explicit Euler step would change y by 1 % of its scale, bounded by one over which f
/// would change by 1 %, raised to the method's order. `f0` is f(t0, y0), `f1` is f at
/// (t0 + h0, y0 + h0 f0) for the `h0` [`euler_probe`] gives.
pub(super) fn initial_step(
    scale: &Scale,
    h0: f64,
    f0: &[f64],
    f1: &[f64],
    order: f64,
    largest: f64,
) -> f64 {
    let change = rms(f1
        .iter()
        .zip(f0)
        .map(|(a, b)| a - b)
        .zip(scale.of.iter().copied()))
        / h0;
    let steepest = change.max(scale.rate);
    let h1 = if steepest <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / steepest).powf(1.0 / order)
    };
    (100.0 * h0).min(h1).min(largest)
}

/// The tolerance's scale of each state at the start, and the sizes of y and f in it.
pub(super) struct Scale {
    of: Vec<f64>,
    state: f64,
    rate: f64,
}

impl Scale {
    pub(super) fn new(y0: &[f64], f0: &[f64], rtol: f64, atol: f64) -> Scale {
        let of: Vec<f64> = y0.iter().map(|y| atol + rtol * y.abs()).collect();
        Scale {
            state: rms(y0.iter().copied().zip(of.iter().copied())),
            rate: rms(f0.iter().copied().zip(of.iter().copied())),
            of,
        }
    }

    /// The probe step of the Euler estimate: 1 % of y over f, or 1e-6 where either is
    /// too small to say.
    pub(super) fn euler_probe(&self, largest: f64) -> f64 {
        let h = if self.state <= 1e-5 || self.rate <= 1e-5 {
            1e-6
        } else {
            0.01 * self.state / self.rate
        };
        h.min(largest)
    }
}

/// The larger of two numbers neither of which is NaN: one comparison, where `f64::max`
/// must also sort out NaNs, and the step's error asks it once a state every step.
#[inline(always)]
pub(super) fn larger(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Root mean square of values each in units of its scale, given as (value, scale)
/// pairs; 0 for none.
pub(super) fn rms(pairs: impl ExactSizeIterator<Item = (f64, f64)>) -> f64 {
    let count = pairs.len();
    if count == 0 {
        return 0.0;
    }
    let sum: f64 = pairs.map(|(v, s)| (v / s).powi(2)).sum();
    (sum / count as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rejected_step_shrinks_and_the_next_accepted_one_does_not_grow() {
        let mut control = StepControl::new(0.2, GUSTAFSSON_MEMORY);
        let shrunk = control.next(1.0, 32.0);
        // (32^0.17 / 0.9)^-1, not below the shrink limit.
        assert!((SHRINK_LIMIT..1.0).contains(&shrunk), "{shrunk}");
        assert_eq!(control.next(shrunk, 1e-6), shrunk);
        assert!(control.next(shrunk, 1e-6) > shrunk);
    }

    #[test]
    fn growth_is_bounded_and_an_error_of_one_shrinks_by_the_safety_factor() {
        let mut control = StepControl::new(0.2, GUSTAFSSON_MEMORY);
        assert_eq!(control.next(1.0, 0.0), GROWTH_LIMIT);
        let mut steady = StepControl::new(0.2, GUSTAFSSON_MEMORY);
        // With the last error also 1, the PI law reduces to the safety factor.
        steady.next(1.0, 1.0);
        let h = steady.next(1.0, 1.0);
        assert!((h - SAFETY).abs() < 1e-12, "{h}");
    }

    #[test]
    fn the_first_step_of_exponential_decay_follows_its_time_constant() {
        // y' = -y/τ: f changes by |f|/τ per second, so h ≈ (0.01 τ / |y|_scale)^(1/5)·…;
        // the step must shrink in proportion to τ^(1/5) at most and never exceed the span.
        for tau in [1e-6, 1e-3, 1.0, 1e3] {
            let y0 = [1.0];
            let f0 = [-1.0 / tau];
            let scale = Scale::new(&y0, &f0, 1e-6, 1e-9);
            let h0 = scale.euler_probe(10.0);
            let f1 = [-(1.0 + h0 * f0[0]) / tau];
            let h = initial_step(&scale, h0, &f0, &f1, 5.0, 10.0);
            assert!(h > 0.0 && h <= 10.0, "{tau}: {h}");
            // One step of that size stays inside the solution's own time scale.
            assert!(h <= 100.0 * h0 && h <= tau, "{tau}: {h} (probe {h0})");
        }
    }
}
