//! Embedded explicit Runge-Kutta pairs, from their tableaux.
// Stage sums read as the tableau writes them, with indices.
#![allow(clippy::needless_range_loop)]

use super::{Problem, StepEnds, Stepper, WithStepper, hermite};
use crate::sim::control::GUSTAFSSON_MEMORY;
use crate::sim::{HybridSystem, SystemError};

pub(super) struct Tableau {
    c: &'static [f64],
    a: &'static [&'static [f64]],
    /// Weights of the solution kept.
    b: &'static [f64],
    /// Weights of the error estimate (kept minus embedded).
    e: &'static [f64],
    /// The last stage is f at the new point (first same as last).
    fsal: bool,
    /// Weights of the free dense output's highest term, where the pair has one.
    dense: Option<&'static [f64]>,
    /// The step-size law's weight of the last error (β k).
    control_memory: f64,
}

/// A pair whose tableau is known when its steps are compiled, so that the final
/// combinations (the kept solution and the error estimate) have the tableau's weights
/// in them and its zeros gone; the stages' rows are read in a loop (unrolling them with
/// a constant index measured a third dearer).
pub(super) trait Pair {
    const TABLEAU: Tableau;
}

pub(super) struct Rkf45;
pub(super) struct Dopri5;

impl Pair for Rkf45 {
    const TABLEAU: Tableau = RKF45;
}

impl Pair for Dopri5 {
    const TABLEAU: Tableau = DOPRI5;
}

const RKF45: Tableau = Tableau {
    c: &[0.0, 1.0 / 4.0, 3.0 / 8.0, 12.0 / 13.0, 1.0, 1.0 / 2.0],
    a: &[
        &[],
        &[1.0 / 4.0],
        &[3.0 / 32.0, 9.0 / 32.0],
        &[1932.0 / 2197.0, -7200.0 / 2197.0, 7296.0 / 2197.0],
        &[439.0 / 216.0, -8.0, 3680.0 / 513.0, -845.0 / 4104.0],
        &[
            -8.0 / 27.0,
            2.0,
            -3544.0 / 2565.0,
            1859.0 / 4104.0,
            -11.0 / 40.0,
        ],
    ],
    b: &[
        16.0 / 135.0,
        0.0,
        6656.0 / 12825.0,
        28561.0 / 56430.0,
        -9.0 / 50.0,
        2.0 / 55.0,
    ],
    e: &[
        16.0 / 135.0 - 25.0 / 216.0,
        0.0,
        6656.0 / 12825.0 - 1408.0 / 2565.0,
        28561.0 / 56430.0 - 2197.0 / 4104.0,
        -9.0 / 50.0 + 1.0 / 5.0,
        2.0 / 55.0,
    ],
    fsal: false,
    dense: None,
    control_memory: GUSTAFSSON_MEMORY,
};

const DOPRI5: Tableau = Tableau {
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    e: &[
        35.0 / 384.0 - 5179.0 / 57600.0,
        0.0,
        500.0 / 1113.0 - 7571.0 / 16695.0,
        125.0 / 192.0 - 393.0 / 640.0,
        -2187.0 / 6784.0 + 92097.0 / 339200.0,
        11.0 / 84.0 - 187.0 / 2100.0,
        -1.0 / 40.0,
    ],
    fsal: true,
    // Shampine's fourth-order interpolant (Math. Comp. 46, 1986), in the nested form of
    // Hairer's DOPRI5: no rate evaluation beyond the step's own stages.
    dense: Some(&[
        -12715105075.0 / 11282082432.0,
        0.0,
        87487479700.0 / 32700410799.0,
        -10690763975.0 / 1880347072.0,
        701980252875.0 / 199316789632.0,
        -1453857185.0 / 822651844.0,
        69997945.0 / 29380423.0,
    ]),
    // Hairer's own β = 0.04 for DOPRI5. Its events are located on its fourth-order
    // interpolant, which keeps them as close with the longer steps of less memory. Against
    // Gustafsson's 0.4 (BENCHMARKS.md): 14 % fewer evaluations on the paper-forward run at
    // rtol 1e-7, and the peer run in ode_solvers' 60 steps (71 before).
    control_memory: 0.2,
};

/// An explicit pair's step: stages from its tableau, the kept solution and the error
/// estimate as the tableau's weights.
///
/// Every vector is held padded with zeros to a whole number of [`LANES`], so that each
/// stage combination is whole blocks of fixed size with no remainder: for the small
/// models of this field (a handful of states) the combinations otherwise cost more than
/// the right-hand sides they combine.
///
/// `WIDTH` is the padded length fixed at compile time for small models (0: as the state
/// needs, at run time): with it every combination's length and index is a constant, so
/// its loops unroll and its bounds checks go.
pub(super) struct ExplicitRk<P, const WIDTH: usize = 0> {
    pair: std::marker::PhantomData<P>,
    n: usize,
    /// The padded length when `WIDTH` is 0.
    width: usize,
    /// The stages' rates, one after another (stage l at `l·width`); stage 0 is q̇ at
    /// the step's start.
    k: Vec<f64>,
    y0: Vec<f64>,
    stage: Vec<f64>,
    y_new: Vec<f64>,
    error: Vec<f64>,
    /// The coefficients of the free interpolant of a pair with one, for the step just
    /// taken (`interpolant_ready`): four padded vectors, made from the stages at the first
    /// point asked for, so that a step sampled at many points (a grid, an event's search)
    /// combines its stages once and a step sampled at none not at all.
    interpolant: Vec<f64>,
    interpolant_ready: bool,
}

/// The block size of the stage combinations (four doubles: one AVX register).
const LANES: usize = 4;

/// `work` with an explicit stepper for `n` states, of a fixed width where every mode
/// fits in one (`widest` is the most states of any mode the run may enter).
pub(super) fn with_explicit<P: Pair, W: WithStepper>(
    n: usize,
    widest: usize,
    work: W,
) -> W::Output {
    match widest.max(n).next_multiple_of(LANES) {
        0 | LANES => work.with(ExplicitRk::<P, LANES>::new(n)),
        8 => work.with(ExplicitRk::<P, 8>::new(n)),
        _ => work.with(ExplicitRk::<P>::new(n)),
    }
}

impl<P: Pair, const WIDTH: usize> ExplicitRk<P, WIDTH> {
    const TABLEAU: Tableau = P::TABLEAU;

    /// Whether a step's combinations load their newest stage value by value (see
    /// [`combine`]): only where the state is small, where that stage's stores are still
    /// in flight when the next combination reads them.
    const NEWEST_ALONE: bool = WIDTH != 0;

    pub(super) fn new(n: usize) -> ExplicitRk<P, WIDTH> {
        let mut stepper = ExplicitRk {
            pair: std::marker::PhantomData,
            n: 0,
            width: 0,
            k: Vec::new(),
            y0: Vec::new(),
            stage: Vec::new(),
            y_new: Vec::new(),
            error: Vec::new(),
            interpolant: Vec::new(),
            interpolant_ready: false,
        };
        stepper.resize(n);
        stepper
    }

    fn stage_rate(&self, l: usize) -> &[f64] {
        &self.k[l * self.width()..][..self.n]
    }

    /// Shampine's interpolant of the step just taken, from the stepper's own ends and
    /// stages (an FSAL pair's last stage is q̇ at the end):
    /// y(θ) = y₀ + θ(Δ + (1 − θ)(a + θ(b + (1 − θ) c))), with Δ = y₁ − y₀, a = h f₀ − Δ,
    /// b = Δ − h f₁ − a and c = h Σ dₗ kₗ, for the step of size `h` just taken.
    fn prepare_interpolant(&mut self, d: &[f64], h: f64) {
        let (width, stages) = (self.width(), Self::TABLEAU.c.len());
        let (k, y0, y1) = (
            &self.k[..stages * width],
            &self.y0[..width],
            &self.y_new[..width],
        );
        let (f0, f1) = (&k[..width], &k[(stages - 1) * width..]);
        let [change, first, second, fourth] = interpolant_parts(&mut self.interpolant, width);
        // At grid time, long after the last stage was stored: its vectors load at once.
        combine(fourth, None, d, k, 1.0, false);
        for j in 0..width {
            fourth[j] *= h;
            change[j] = y1[j] - y0[j];
            first[j] = h * f0[j] - change[j];
            second[j] = change[j] - h * f1[j] - first[j];
        }
        self.interpolant_ready = true;
    }

    /// The padded length: a constant where `WIDTH` fixes it.
    #[inline(always)]
    fn width(&self) -> usize {
        if WIDTH == 0 { self.width } else { WIDTH }
    }
}

/// The interpolant's buffer as its four padded coefficient vectors: Δ, a, b and c of
/// [`ExplicitRk::prepare_interpolant`]. (One buffer: four vectors of their own measured
/// 2 % more instructions on the peer benchmark's run.)
#[inline(always)]
fn interpolant_parts(buffer: &mut [f64], width: usize) -> [&mut [f64]; 4] {
    let (change, rest) = buffer[..4 * width].split_at_mut(width);
    let (first, rest) = rest.split_at_mut(width);
    let (second, fourth) = rest.split_at_mut(width);
    [change, first, second, fourth]
}

/// Shampine's interpolant at θ into `out`, from the step's start `y0` and the
/// coefficients [`ExplicitRk::prepare_interpolant`] made.
#[inline(always)]
fn interpolate(
    out: &mut [f64],
    y0: &[f64],
    [change, first, second, fourth]: [&[f64]; 4],
    theta: f64,
) {
    let rest = 1.0 - theta;
    let terms = y0
        .iter()
        .zip(change.iter())
        .zip(first.iter().zip(second.iter()).zip(fourth.iter()));
    for (out, ((&y0, &change), ((&first, &second), &fourth))) in out.iter_mut().zip(terms) {
        *out = y0 + theta * (change + rest * (first + theta * (second + rest * fourth)));
    }
}

/// `out = base + h Σ weights[l] · stage l` over padded vectors, block by block: each
/// block summed in registers and stored once.
///
/// `elementwise`: the newest stage's values are loaded one by one, not as one vector. That
/// stage was just written by the right-hand side one value at a time, and a vector load of
/// values still on their way to memory cannot take them from the stores: it waits until
/// they are written, on the step's critical path. That wait was 5 % of the small peer run
/// (BENCHMARKS.md). The older stages, and a large model's, are written long before.
#[inline(always)]
fn combine(
    out: &mut [f64],
    base: Option<&[f64]>,
    weights: &[f64],
    k: &[f64],
    h: f64,
    elementwise: bool,
) {
    let width = out.len();
    if width == 0 {
        return;
    }
    for block in (0..width).step_by(LANES) {
        let mut acc = [0.0; LANES];
        if let Some(base) = base {
            acc.copy_from_slice(&base[block..][..LANES]);
        }
        // Stage by stage as whole rows: no index arithmetic, and with a fixed width no
        // bounds to check.
        for (l, (&w, stage)) in weights.iter().zip(k.chunks_exact(width)).enumerate() {
            if w != 0.0 {
                let scaled = h * w;
                let stage = &stage[block..][..LANES];
                let newest = l + 1 == weights.len();
                for lane in 0..LANES {
                    // black_box hides where the value lies, so it is loaded alone.
                    let value = if elementwise && newest {
                        *std::hint::black_box(&stage[lane])
                    } else {
                        stage[lane]
                    };
                    acc[lane] += scaled * value;
                }
            }
        }
        out[block..][..LANES].copy_from_slice(&acc);
    }
}

impl<P: Pair, const WIDTH: usize> Stepper for ExplicitRk<P, WIDTH> {
    fn evaluations(&self) -> u64 {
        Self::TABLEAU.c.len() as u64 - 1
    }

    fn error_exponent(&self) -> f64 {
        // Both pairs estimate their error at order 4.
        0.2
    }

    fn control_memory(&self) -> f64 {
        Self::TABLEAU.control_memory
    }

    fn resize(&mut self, n: usize) {
        // A fixed width holds every mode of the run (`explicit` chose it so).
        let width = n.next_multiple_of(LANES).max(WIDTH);
        debug_assert!(
            WIDTH == 0 || width == WIDTH,
            "{n} states in a width of {WIDTH}"
        );
        self.n = n;
        self.width = width;
        // Zeros throughout: the padding must be (the integrator writes stage 0 next).
        self.k.clear();
        self.k.resize(width * Self::TABLEAU.c.len(), 0.0);
        for v in [
            &mut self.y0,
            &mut self.stage,
            &mut self.y_new,
            &mut self.error,
        ] {
            v.clear();
            v.resize(width, 0.0);
        }
        self.interpolant.clear();
        self.interpolant.resize(4 * width, 0.0);
        self.interpolant_ready = false;
    }

    fn start_rate(&self) -> &[f64] {
        self.stage_rate(0)
    }

    fn start_rate_mut(&mut self) -> &mut [f64] {
        &mut self.k[..self.n]
    }

    /// Leaves the new state in `y_new`, the error estimate in `error`, and for FSAL
    /// pairs f(t+h, y_new) in the last stage.
    fn step<S: HybridSystem + ?Sized>(
        &mut self,
        problem: &mut Problem<'_, '_, S>,
        mode: usize,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<(), SystemError> {
        let (n, width, tableau) = (self.n, self.width(), Self::TABLEAU);
        let stages = tableau.c.len();
        self.y0[..n].copy_from_slice(y);
        let y0 = &self.y0[..width];
        for i in 1..stages {
            combine(
                &mut self.stage[..width],
                Some(y0),
                tableau.a[i],
                &self.k[..stages * width],
                h,
                Self::NEWEST_ALONE,
            );
            let rate = &mut self.k[i * width..][..n];
            problem.rate(mode, t + tableau.c[i] * h, &self.stage[..n], rate)?;
        }
        let k = &self.k[..stages * width];
        if tableau.fsal {
            // The last stage was taken at the new point: its state is the kept solution.
            std::mem::swap(&mut self.stage, &mut self.y_new);
        } else {
            combine(
                &mut self.y_new[..width],
                Some(y0),
                tableau.b,
                k,
                h,
                Self::NEWEST_ALONE,
            );
        }
        combine(
            &mut self.error[..width],
            None,
            tableau.e,
            k,
            h,
            Self::NEWEST_ALONE,
        );
        self.interpolant_ready = false;
        Ok(())
    }

    fn y_new(&self) -> &[f64] {
        &self.y_new[..self.n]
    }

    fn error(&self) -> &[f64] {
        &self.error[..self.n]
    }

    fn dense_state(&mut self, step: &StepEnds<'_>, theta: f64, out: &mut [f64]) {
        let Some(d) = Self::TABLEAU.dense else {
            return hermite(step, self.y_new(), theta, out);
        };
        if !self.interpolant_ready {
            self.prepare_interpolant(d, step.h);
        }
        let width = self.width();
        let parts = interpolant_parts(&mut self.interpolant, width).map(|part| &*part);
        let y0 = &self.y0[..width];
        // A state exactly as wide as the fixed width: the same loop at a constant length,
        // unrolled, its values stored at once for the outputs that read them next.
        if let Ok(fixed) = <&mut [f64; WIDTH]>::try_from(&mut *out) {
            interpolate(fixed, y0, parts, theta);
        } else {
            interpolate(out, y0, parts, theta);
        }
    }

    fn end_rate(&self) -> Option<&[f64]> {
        Self::TABLEAU
            .fsal
            .then(|| self.stage_rate(Self::TABLEAU.c.len() - 1))
    }
}

#[cfg(test)]
mod tests {
    use super::super::rotation::on_rotation;
    use super::*;

    /// `then` of one step of size `h` of the rotation from (1, 0), with the step's ends.
    fn one_step<P: Pair, const WIDTH: usize, R>(
        h: f64,
        then: impl FnOnce(&mut ExplicitRk<P, WIDTH>, &StepEnds<'_>) -> R,
    ) -> R {
        let y0 = [1.0, 0.0];
        let mut stepper = ExplicitRk::<P, WIDTH>::new(2);
        stepper.start_rate_mut().copy_from_slice(&[0.0, -1.0]);
        on_rotation(|problem| stepper.step(problem, 0, 0.0, &y0, h)).expect("steps");
        let y1 = stepper.y_new();
        let f1 = [y1[1], -y1[0]];
        let ends = StepEnds {
            y0: &y0,
            f0: &[0.0, -1.0],
            f1: &f1,
            h,
        };
        then(&mut stepper, &ends)
    }

    /// The largest error of the dense output inside one step of size `h` from (1, 0).
    fn dense_error<P: Pair>(h: f64) -> f64 {
        one_step::<P, 0, _>(h, |stepper, ends| {
            let mut out = [0.0; 2];
            stepper.dense_state(ends, 0.0, &mut out);
            assert_eq!(out, ends.y0, "the interpolant starts at the step's start");
            stepper.dense_state(ends, 1.0, &mut out);
            let y1 = stepper.y_new();
            assert!((out[0] - y1[0]).abs() < 1e-15 && (out[1] - y1[1]).abs() < 1e-15);
            (1..10)
                .map(|i| {
                    let theta = i as f64 / 10.0;
                    stepper.dense_state(ends, theta, &mut out);
                    let t = theta * h;
                    (out[0] - t.cos()).abs().max((out[1] + t.sin()).abs())
                })
                .fold(0.0, f64::max)
        })
    }

    #[test]
    fn dopri5_dense_output_is_of_fourth_order_and_hermite_of_third() {
        // A local error of order p + 1: halving h divides it by 2^(p+1).
        let dopri5 = dense_error::<Dopri5>(0.2) / dense_error::<Dopri5>(0.1);
        assert!((28.0..36.0).contains(&dopri5), "Dopri5's ratio {dopri5}");
        let hermite = dense_error::<Rkf45>(0.2) / dense_error::<Rkf45>(0.1);
        assert!((14.0..18.0).contains(&hermite), "Hermite's ratio {hermite}");
        // And at one size the method's own interpolant is the more accurate.
        assert!(dense_error::<Dopri5>(0.1) < dense_error::<Rkf45>(0.1) / 10.0);
    }

    /// The interpolant, prepared at the first point asked of a step, is each step's own:
    /// after a second step it starts and ends where that step does.
    #[test]
    fn the_interpolant_is_the_last_steps() {
        on_rotation(|problem| {
            let mut stepper = ExplicitRk::<Dopri5, 4>::new(2);
            let (h, mut y, mut out) = (0.1, [1.0, 0.0], [0.0; 2]);
            for k in 0..3 {
                let f0 = [y[1], -y[0]];
                stepper.start_rate_mut().copy_from_slice(&f0);
                stepper
                    .step(problem, 0, k as f64 * h, &y, h)
                    .expect("steps");
                let y1 = [stepper.y_new()[0], stepper.y_new()[1]];
                let ends = StepEnds {
                    y0: &y,
                    f0: &f0,
                    f1: &[y1[1], -y1[0]],
                    h,
                };
                stepper.dense_state(&ends, 0.0, &mut out);
                assert_eq!(out, y, "step {k} starts at its start");
                stepper.dense_state(&ends, 1.0, &mut out);
                assert!((out[0] - y1[0]).abs() < 1e-15 && (out[1] - y1[1]).abs() < 1e-15);
                y = y1;
            }
        })
    }

    /// A pair that is first same as last takes its last stage at its kept solution: the
    /// stage's row is the weights, and the last weight is zero.
    #[test]
    fn an_fsal_pairs_last_row_is_its_weights() {
        for tableau in [RKF45, DOPRI5].into_iter().filter(|t| t.fsal) {
            let last = tableau.c.len() - 1;
            assert_eq!(tableau.c[last], 1.0);
            assert_eq!(tableau.a[last], &tableau.b[..last]);
            assert_eq!(tableau.b[last], 0.0);
        }
    }

    /// A step and its interpolant at a few points, bit by bit.
    fn step_bits<P: Pair, const WIDTH: usize>(h: f64) -> Vec<u64> {
        one_step::<P, WIDTH, _>(h, |stepper, ends| {
            let mut values: Vec<f64> = [stepper.y_new(), stepper.error()].concat();
            for theta in [0.25, 0.5, 0.9] {
                let mut out = [0.0; 2];
                stepper.dense_state(ends, theta, &mut out);
                values.extend(out);
            }
            values.iter().map(|v| v.to_bits()).collect()
        })
    }

    /// The small models' fixed widths do the arithmetic of the run-time width, to the bit.
    #[test]
    fn a_fixed_width_gives_the_run_time_widths_bits() {
        for h in [0.3, 0.01] {
            let (dynamic, four, eight) = (
                step_bits::<Dopri5, 0>(h),
                step_bits::<Dopri5, 4>(h),
                step_bits::<Dopri5, 8>(h),
            );
            assert_eq!(four, dynamic);
            assert_eq!(eight, dynamic);
            assert_eq!(step_bits::<Rkf45, 4>(h), step_bits::<Rkf45, 0>(h));
        }
    }
}
