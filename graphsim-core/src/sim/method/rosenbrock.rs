//! Linearly implicit Rosenbrock-W methods for stiff models, through the system's mass
//! matrix and Jacobians: ROS2 (Verwer, Spee, Blom and Hundsdorfer 1999; order 2,
//! L-stable) and ROS34PW2 (Rang and Angermann 2005; order 3 with an embedded order 2,
//! L-stable, stiffly accurate). Both are W-methods: their order holds with any
//! approximation of the Jacobian, so ∂f/∂t (the inputs' rates) is left out and the
//! Jacobian of M q̇ is taken with q̇ at the step's start.
//!
//! A method is given as the literature writes it, (α, Γ, b, b̂) with Γ lower triangular
//! and one γ on its diagonal; each step runs it in the transformed variables
//! uᵢ = Σⱼ γᵢⱼ kⱼ of Hairer and Wanner (IV.7), which need no product with the Jacobian:
//!
//! W uᵢ = hγ M₀ q̇(t + αᵢh, y + Σⱼ aᵢⱼ uⱼ) + M₀ Σⱼ γ cᵢⱼ uⱼ,  W = M₀ − γh J,
//! y₁ = y + Σ mᵢ uᵢ,  error Σ (mᵢ − m̂ᵢ) uᵢ,
//!
//! with A = αΓ⁻¹, C = diag(1/γ) − Γ⁻¹, m = bΓ⁻¹ and J = ∂f/∂q − ∂(M q̇)/∂q. The stages
//! read q̇ from the system (M solved at each stage) and multiply by M at the step's start,
//! which keeps the method's order when M depends on the state.
//!
//! **W kept across steps.** Multiplied by M₀⁻¹, a step is the W-method on q̇ = g(q) with
//! the matrix M₀⁻¹J in place of g's Jacobian, and a W-method keeps its order whatever that
//! matrix is. So M₀, J and W's factorization may come from an earlier point, as long as the
//! stages multiply by the same M₀ that W holds and W's γh is this step's: a step that
//! continues the last one at the same size reuses all three, evaluating neither M nor the
//! Jacobians and factoring nothing. Any other step (the first in a mode, a retry after a
//! rejection, one after an event or a breakpoint, or one of a new size) linearizes afresh,
//! so a rejection always gets a current Jacobian. The step keeps its exact γh, and with it
//! the method's L-stability: reusing W at another size would make it a W-method with the
//! Jacobian scaled, which damps less at infinity (ROS34PW2 is not even A-stable once the
//! step is 1.63 times W's). The stepper's `next_size` holds the size where the control
//! would grow it only a little, so that runs of steps share one W.

use super::step_matrix::StepMatrix;
use super::{Problem, Stepper};
use crate::sim::{HybridSystem, ModeInfo, Pattern, SystemError};

/// The most stages a method here has.
const MOST_STAGES: usize = 4;

/// The most the control may grow a step for the size to be held instead, so that the
/// next step reuses W. Holding costs steps (the size grows more slowly) and saves
/// factorizations; on the stiff ladder (BENCHMARKS.md) 1.1 did the least work of 1 (never
/// held), 1.1, 1.2 (RADAU5's bound) and 1.5. Shrinking is never held back.
const HELD_GROWTH: f64 = 1.1;

/// A Rosenbrock-W method in the literature's form, for methods of up to four stages
/// (unused rows and columns zero).
pub(super) struct Coefficients {
    pub(super) stages: usize,
    pub(super) alpha: [[f64; MOST_STAGES]; MOST_STAGES],
    /// Γ below its diagonal; the diagonal is `gamma`.
    pub(super) gamma_below: [[f64; MOST_STAGES]; MOST_STAGES],
    pub(super) gamma: f64,
    pub(super) b: [f64; MOST_STAGES],
    pub(super) b_embedded: [f64; MOST_STAGES],
    /// The order of the embedded solution, whose difference from y₁ is the error.
    pub(super) embedded_order: u32,
}

const SQRT_HALF: f64 = std::f64::consts::FRAC_1_SQRT_2;
const ROS2_GAMMA: f64 = 1.0 + SQRT_HALF;

/// ROS2: W k₁ = f(y), W k₂ = f(y + h k₁) − 2 M k₁, y₁ = y + h (3k₁ + k₂)/2 in Verwer's
/// notation; its embedded solution is the linearly implicit Euler step.
pub(super) const ROS2: Coefficients = Coefficients {
    stages: 2,
    alpha: [[0.0; 4], [1.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]],
    gamma_below: [
        [0.0; 4],
        [-2.0 * ROS2_GAMMA, 0.0, 0.0, 0.0],
        [0.0; 4],
        [0.0; 4],
    ],
    gamma: ROS2_GAMMA,
    b: [0.5, 0.5, 0.0, 0.0],
    b_embedded: [1.0, 0.0, 0.0, 0.0],
    embedded_order: 1,
};

/// ROS34PW2 (Rang and Angermann, BIT 45, 2005, table 3): four stages, the last one's
/// weights those of the solution (stiffly accurate).
// The digits as published, so that the table can be checked against the paper.
#[allow(clippy::excessive_precision)]
pub(super) const ROS34PW2: Coefficients = Coefficients {
    stages: 4,
    alpha: [
        [0.0; 4],
        [8.7173304301691801e-01, 0.0, 0.0, 0.0],
        [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ],
    gamma_below: [
        [0.0; 4],
        [-8.7173304301691801e-01, 0.0, 0.0, 0.0],
        [-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0, 0.0],
        [
            2.4212380706095346e-01,
            -1.2232505839045147e+00,
            5.4526025533510214e-01,
            0.0,
        ],
    ],
    gamma: 4.3586652150845900e-01,
    b: [
        2.4212380706095346e-01,
        -1.2232505839045147e+00,
        1.5452602553351020e+00,
        4.3586652150845900e-01,
    ],
    b_embedded: [
        3.7810903145819369e-01,
        -9.6042292212423178e-02,
        5.0000000000000000e-01,
        2.1793326075422950e-01,
    ],
    embedded_order: 2,
};

/// A method's coefficients in the transformed variables.
struct Transformed {
    stages: usize,
    gamma: f64,
    a: [[f64; MOST_STAGES]; MOST_STAGES],
    /// γ C, the weights of M₀ uⱼ in stage i's right-hand side.
    gamma_c: [[f64; MOST_STAGES]; MOST_STAGES],
    /// αᵢ = Σⱼ αᵢⱼ, where stage i samples time.
    times: [f64; MOST_STAGES],
    m: [f64; MOST_STAGES],
    /// m − m̂.
    error: [f64; MOST_STAGES],
    exponent: f64,
}

impl Coefficients {
    // Matrices indexed by row and column, as the formulas write them.
    #[allow(clippy::needless_range_loop)]
    fn transformed(&self) -> Transformed {
        let s = self.stages;
        // Γ⁻¹ by forward substitution, column by column.
        let mut inverse = [[0.0; MOST_STAGES]; MOST_STAGES];
        for j in 0..s {
            inverse[j][j] = 1.0 / self.gamma;
            for i in j + 1..s {
                let sum: f64 = (j..i).map(|k| self.gamma_below[i][k] * inverse[k][j]).sum();
                inverse[i][j] = -sum / self.gamma;
            }
        }
        let times_inverse = |row: &[f64; MOST_STAGES], j: usize| -> f64 {
            (0..s).map(|k| row[k] * inverse[k][j]).sum()
        };
        let mut out = Transformed {
            stages: s,
            gamma: self.gamma,
            a: [[0.0; MOST_STAGES]; MOST_STAGES],
            gamma_c: [[0.0; MOST_STAGES]; MOST_STAGES],
            times: [0.0; MOST_STAGES],
            m: [0.0; MOST_STAGES],
            error: [0.0; MOST_STAGES],
            exponent: 1.0 / f64::from(self.embedded_order + 1),
        };
        for i in 0..s {
            out.times[i] = self.alpha[i].iter().sum();
            for j in 0..i {
                out.a[i][j] = times_inverse(&self.alpha[i], j);
                out.gamma_c[i][j] = -self.gamma * inverse[i][j];
            }
            out.m[i] = times_inverse(&self.b, i);
            out.error[i] = out.m[i] - times_inverse(&self.b_embedded, i);
        }
        out
    }
}

/// A Rosenbrock-W method's step for M q̇ = f, W sparse ([`StepMatrix`]) so that the
/// work of a step grows with the model's entries, not with the cube of its states.
pub(super) struct Rosenbrock {
    method: Transformed,
    /// q̇ at the step's start (the Jacobian of M q̇ is taken there).
    start: Vec<f64>,
    /// The transformed stage values uᵢ.
    u: Vec<Vec<f64>>,
    stage: Vec<f64>,
    rate: Vec<f64>,
    product: Vec<f64>,
    y_new: Vec<f64>,
    error: Vec<f64>,
    /// The mode whose patterns and W are below.
    patterns_of: Option<usize>,
    patterns: [Pattern; 3],
    w: Option<StepMatrix>,
    /// M's and the Jacobians' entry values where W was last linearized, and f there.
    m: Vec<f64>,
    df: Vec<f64>,
    dmv: Vec<f64>,
    f: Vec<f64>,
    /// Where the last step ends and its size: a step from there of that size reuses W.
    reusable: Option<(f64, f64)>,
    /// What the last step did, from which its work is counted.
    last_step: LastStep,
}

/// A step's work on W, which fixes the rate evaluations and factorizations it made.
#[derive(Clone, Copy, PartialEq, Eq)]
enum LastStep {
    /// A mode without states: nothing evaluated, nothing factored.
    Still,
    /// W kept from the step before: the stages after the first evaluated q̇.
    KeptW,
    /// Linearized afresh: f with M at the start as well, M and the Jacobians, W factored.
    Linearized,
}

impl Rosenbrock {
    pub(super) fn new(coefficients: &Coefficients, n: usize) -> Rosenbrock {
        let empty = || Pattern::new(0, 0, Vec::new());
        let method = coefficients.transformed();
        Rosenbrock {
            u: vec![vec![0.0; n]; method.stages],
            method,
            start: vec![0.0; n],
            stage: vec![0.0; n],
            rate: vec![0.0; n],
            product: vec![0.0; n],
            y_new: vec![0.0; n],
            error: vec![0.0; n],
            patterns_of: None,
            patterns: [empty(), empty(), empty()],
            w: None,
            m: Vec::new(),
            df: Vec::new(),
            dmv: Vec::new(),
            f: vec![0.0; n],
            reusable: None,
            last_step: LastStep::Still,
        }
    }

    /// The mode's patterns and W's analysis, made once per mode entered.
    fn patterns_for(
        &mut self,
        modes: &[ModeInfo],
        mode: usize,
        n: usize,
    ) -> Result<(), SystemError> {
        if self.patterns_of == Some(mode) {
            return Ok(());
        }
        let info = modes.get(mode).ok_or(SystemError::NoSuchMode(mode))?;
        self.patterns = [
            info.mass.clone(),
            info.jacobian.clone(),
            info.mass_jacobian.clone(),
        ];
        self.m.resize(self.patterns[0].len(), 0.0);
        self.df.resize(self.patterns[1].len(), 0.0);
        self.dmv.resize(self.patterns[2].len(), 0.0);
        self.w = Some(StepMatrix::new(n, self.patterns.each_ref())?);
        self.patterns_of = Some(mode);
        self.reusable = None;
        Ok(())
    }

    /// M, f and the Jacobians at the step's start, and W factored.
    fn linearize<S: HybridSystem + ?Sized>(
        &mut self,
        problem: &mut Problem<'_, '_, S>,
        mode: usize,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<(), SystemError> {
        problem.evaluate_inputs(t);
        let implicit = problem
            .system
            .implicit()
            .ok_or(SystemError::Unsupported("the mass matrix and Jacobians"))?;
        implicit.mass_and_rhs(mode, t, y, &problem.u, &mut self.m, &mut self.f)?;
        implicit.jacobians(
            mode,
            t,
            y,
            &self.start,
            &problem.u,
            &mut self.df,
            &mut self.dmv,
        )?;
        let w = self.w.as_mut().ok_or(SystemError::SingularMass)?;
        w.factor([&self.m, &self.df, &self.dmv], self.method.gamma * h)
    }
}

/// `out` = `base` + Σⱼ `weights`ⱼ uⱼ, entry by entry (the sum taken first, in stage order).
fn combination(out: &mut [f64], base: Option<&[f64]>, weights: &[f64], u: &[Vec<f64>]) {
    for (k, value) in out.iter_mut().enumerate() {
        let sum: f64 = weights.iter().zip(u).map(|(w, uj)| w * uj[k]).sum();
        *value = base.map_or(sum, |base| base[k] + sum);
    }
}

impl Stepper for Rosenbrock {
    fn evaluations(&self) -> u64 {
        let stages = self.method.stages as u64;
        match self.last_step {
            LastStep::Still => 0,
            LastStep::KeptW => stages - 1,
            LastStep::Linearized => stages,
        }
    }

    fn factorizations(&self) -> u64 {
        u64::from(self.last_step == LastStep::Linearized)
    }

    fn next_size(&self, h: f64, proposed: f64) -> f64 {
        if (h..=HELD_GROWTH * h).contains(&proposed) {
            h
        } else {
            proposed
        }
    }

    fn error_exponent(&self) -> f64 {
        self.method.exponent
    }

    fn resize(&mut self, n: usize) {
        for v in self.u.iter_mut().chain([
            &mut self.start,
            &mut self.stage,
            &mut self.rate,
            &mut self.product,
            &mut self.y_new,
            &mut self.error,
            &mut self.f,
        ]) {
            v.resize(n, 0.0);
        }
        self.patterns_of = None;
        self.w = None;
        self.reusable = None;
    }

    fn start_rate(&self) -> &[f64] {
        &self.start
    }

    fn start_rate_mut(&mut self) -> &mut [f64] {
        &mut self.start
    }

    // The stage vectors are read at the same index, as the formulas write them.
    #[allow(clippy::needless_range_loop)]
    fn step<S: HybridSystem + ?Sized>(
        &mut self,
        problem: &mut Problem<'_, '_, S>,
        mode: usize,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<(), SystemError> {
        let n = y.len();
        if n == 0 {
            // A mode without states (every storage element held): nothing moves, and a
            // 0 × 0 factorization is no factorization at all.
            self.last_step = LastStep::Still;
            return Ok(());
        }
        self.patterns_for(problem.system.modes(), mode, n)?;
        let continues = std::mem::take(&mut self.reusable) == Some((t, h));
        // Linearizing also evaluates f with M at the start (the integrator's rate there
        // does not carry M).
        let linearized = !continues;
        self.last_step = if linearized {
            LastStep::Linearized
        } else {
            LastStep::KeptW
        };
        if linearized {
            self.linearize(problem, mode, t, y, h)?;
        }
        let (stages, gamma_h) = (self.method.stages, self.method.gamma * h);
        for i in 0..stages {
            // hγ M₀ q̇ at the stage; at the first stage that is hγ f at the start, or
            // with a kept W, hγ M₀ times the integrator's q̇ there.
            if i == 0 && linearized {
                self.product.copy_from_slice(&self.f);
            } else if i == 0 {
                self.patterns[0].times(&self.m, &self.start, &mut self.product);
            } else {
                combination(&mut self.stage, Some(y), &self.method.a[i][..i], &self.u);
                let time = t + self.method.times[i] * h;
                problem.rate(mode, time, &self.stage, &mut self.rate)?;
                self.patterns[0].times(&self.m, &self.rate, &mut self.product);
            }
            for k in 0..n {
                self.rate[k] = gamma_h * self.product[k];
            }
            // Plus M₀ Σⱼ γcᵢⱼ uⱼ.
            if i > 0 {
                combination(&mut self.stage, None, &self.method.gamma_c[i][..i], &self.u);
                self.patterns[0].times(&self.m, &self.stage, &mut self.product);
                for k in 0..n {
                    self.rate[k] += self.product[k];
                }
            }
            let w = self.w.as_mut().ok_or(SystemError::SingularMass)?;
            w.solve(&mut self.rate)?;
            self.u[i].copy_from_slice(&self.rate);
        }
        combination(&mut self.y_new, Some(y), &self.method.m[..stages], &self.u);
        combination(&mut self.error, None, &self.method.error[..stages], &self.u);
        self.reusable = Some((t + h, h));
        Ok(())
    }

    fn y_new(&self) -> &[f64] {
        &self.y_new
    }

    fn error(&self) -> &[f64] {
        &self.error
    }

    fn end_rate(&self) -> Option<&[f64]> {
        None
    }

    fn supports<S: HybridSystem + ?Sized>(&self, system: &mut S) -> Result<(), SystemError> {
        system
            .implicit()
            .map(|_| ())
            .ok_or(SystemError::Unsupported("the mass matrix and Jacobians"))
    }
}

#[cfg(test)]
mod tests {
    use super::super::rotation::on_rotation;
    use super::*;

    /// A stepper after `count` steps of size h from (1, 0) at t = 0, each continuing the
    /// last, so that every step after the first keeps the first one's W; or `afresh`,
    /// each linearizing again.
    fn stepped(coefficients: &Coefficients, h: f64, count: usize, afresh: bool) -> Rosenbrock {
        on_rotation(|problem| {
            let mut stepper = Rosenbrock::new(coefficients, 2);
            let (mut t, mut y) = (0.0, vec![1.0, 0.0]);
            for k in 0..count {
                if afresh {
                    stepper.reusable = None;
                }
                stepper.start_rate_mut().copy_from_slice(&[y[1], -y[0]]);
                stepper.step(problem, 0, t, &y, h).expect("steps");
                assert_eq!(stepper.factorizations(), u64::from(afresh || k == 0));
                y.copy_from_slice(stepper.y_new());
                t += h;
            }
            stepper
        })
    }

    /// The error at t = 1 after steps of size h from (1, 0).
    fn global_error(coefficients: &Coefficients, h: f64, afresh: bool) -> f64 {
        let stepper = stepped(coefficients, h, (1.0 / h).round() as usize, afresh);
        let y = stepper.y_new();
        (y[0] - 1f64.cos()).hypot(y[1] + 1f64.sin())
    }

    /// Halving the step divides the global error by 2^p: ROS2 of order 2 and ROS34PW2 of
    /// order 3, with a mass matrix that depends on the state. They keep their order with
    /// the M, Jacobian and W of t = 0 kept for the whole second (the W-method's property
    /// the reuse of W rests on), while M moves from 2 to 1.3.
    #[test]
    fn each_method_converges_at_its_order() {
        for (coefficients, order) in [(&ROS2, 2.0), (&ROS34PW2, 3.0)] {
            for afresh in [true, false] {
                let ratio = global_error(coefficients, 0.02, afresh)
                    / global_error(coefficients, 0.01, afresh);
                let observed = ratio.log2();
                assert!(
                    (observed - order).abs() < 0.15,
                    "order {order}, afresh {afresh}: observed {observed} (ratio {ratio})"
                );
            }
        }
    }

    /// A step in a mode without states does nothing, and its counts say so rather than
    /// repeat the last real step's.
    #[test]
    fn a_step_without_states_counts_no_work() {
        on_rotation(|problem| {
            let mut stepper = Rosenbrock::new(&ROS2, 2);
            stepper.start_rate_mut().copy_from_slice(&[0.0, -1.0]);
            stepper
                .step(problem, 0, 0.0, &[1.0, 0.0], 0.01)
                .expect("steps");
            assert_eq!((stepper.evaluations(), stepper.factorizations()), (2, 1));
            stepper.resize(0);
            stepper.step(problem, 0, 0.01, &[], 0.01).expect("steps");
            assert_eq!((stepper.evaluations(), stepper.factorizations()), (0, 0));
        })
    }

    /// A small growth is held so that the next step keeps W; a larger one, and every
    /// shrink, is taken as the control proposes.
    #[test]
    fn only_a_small_growth_is_held() {
        let stepper = Rosenbrock::new(&ROS34PW2, 2);
        assert_eq!(stepper.next_size(1.0, 1.05), 1.0);
        assert_eq!(stepper.next_size(1.0, HELD_GROWTH), 1.0);
        assert_eq!(stepper.next_size(1.0, 1.5), 1.5);
        assert_eq!(stepper.next_size(1.0, 0.99), 0.99);
    }

    /// The embedded solution is one order lower: on one step its error estimate
    /// shrinks as h^(p̂ + 1).
    #[test]
    fn the_error_estimate_is_of_the_embedded_order() {
        for coefficients in [&ROS2, &ROS34PW2] {
            let estimate = |h: f64| {
                let stepper = stepped(coefficients, h, 1, true);
                stepper.error()[0].hypot(stepper.error()[1])
            };
            let observed = (estimate(0.02) / estimate(0.01)).log2();
            let expected = f64::from(coefficients.embedded_order + 1);
            assert!(
                (observed - expected).abs() < 0.2,
                "embedded order {}: observed {observed}",
                coefficients.embedded_order
            );
        }
    }

    /// The method's stability function R(z): one step of y' = λy from y = 1, z = hλ,
    /// M = 1, with W factored for a step `ratio` times this one's:
    /// (1 − γ·ratio·z) uᵢ = γz (1 + Σ aᵢⱼ uⱼ) + Σ γcᵢⱼ uⱼ.
    fn stability(method: &Transformed, z: f64, ratio: f64) -> f64 {
        let mut u = [0.0; MOST_STAGES];
        for i in 0..method.stages {
            let stage = 1.0 + (0..i).map(|j| method.a[i][j] * u[j]).sum::<f64>();
            let coupling: f64 = (0..i).map(|j| method.gamma_c[i][j] * u[j]).sum();
            u[i] = (method.gamma * z * stage + coupling) / (1.0 - method.gamma * ratio * z);
        }
        1.0 + (0..method.stages).map(|i| method.m[i] * u[i]).sum::<f64>()
    }

    /// L-stable: R(z) → 0 as z → −∞; and consistent: R(z) ≈ e^z for small z, to the
    /// method's order.
    #[test]
    fn a_very_stiff_decay_is_damped_in_one_step() {
        for (coefficients, order) in [(&ROS2, 2), (&ROS34PW2, 3)] {
            let method = coefficients.transformed();
            let far = stability(&method, -1e8, 1.0);
            assert!(far.abs() < 1e-6, "R(−1e8) = {far}");
            // R(z) − e^z shrinks as z^(p + 1).
            let defect = |z: f64| (stability(&method, z, 1.0) - z.exp()).abs();
            let observed = (defect(-2e-2) / defect(-1e-2)).log2();
            let expected = f64::from(order + 1);
            assert!(
                (observed - expected).abs() < 0.1,
                "order {order}: observed {observed}"
            );
        }
    }

    /// Why a kept W needs the step's size held exactly: factored for another size it no
    /// longer damps the stiffest decay to nothing, and for ROS34PW2 a step 1.7 times W's
    /// grows it instead (the bound is 1/0.614).
    #[test]
    fn a_factorization_for_another_size_damps_less() {
        for coefficients in [&ROS2, &ROS34PW2] {
            let method = coefficients.transformed();
            for ratio in [0.8, 1.25] {
                let far = stability(&method, -1e12, ratio).abs();
                assert!((0.15..1.0).contains(&far), "ratio {ratio}: |R(∞)| = {far}");
            }
        }
        let grown = stability(&ROS34PW2.transformed(), -1e12, 1.0 / 1.7).abs();
        assert!(grown > 1.0, "|R(∞)| = {grown}");
    }
}
