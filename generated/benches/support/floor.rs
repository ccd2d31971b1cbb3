//! The floor under an RKF45 run: what the method itself must do on a system and nothing
//! more. Its six stages over fixed-size arrays, the error norm, an elementary step-size
//! law (one `powf` a step) and one outputs call per accepted step with a sign test of its
//! guards (a hybrid run must read them at every step it keeps). No events, no grid, no
//! samples, no mode switch, no checks. [`given_steps`] goes below even that: the stages
//! and the solution over steps given, no error control. It is written apart from
//! graphsim's integrator, with Fehlberg's coefficients of its own, so that it bounds the
//! integrator from below instead of copying it.
// Stage sums read as the tableau writes them, with indices.
#![allow(clippy::needless_range_loop)]

use graphsim_core::sim::HybridSystem;

/// Where the floor runs: one mode from `t_start` to `t_end`, its inputs affine in time.
pub struct Segment {
    pub mode: usize,
    pub t_start: f64,
    pub t_end: f64,
    pub inputs_at_start: Vec<f64>,
    pub inputs_slope: Vec<f64>,
    pub rtol: f64,
    pub atol: f64,
}

/// What a floor run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Counts {
    pub rates: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// Guards whose sign changed across an accepted step (read so that the test is kept).
    pub crossings: u64,
}

const C: [f64; 6] = [0.0, 1.0 / 4.0, 3.0 / 8.0, 12.0 / 13.0, 1.0, 1.0 / 2.0];
const A: [[f64; 5]; 6] = [
    [0.0; 5],
    [1.0 / 4.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 32.0, 9.0 / 32.0, 0.0, 0.0, 0.0],
    [1932.0 / 2197.0, -7200.0 / 2197.0, 7296.0 / 2197.0, 0.0, 0.0],
    [439.0 / 216.0, -8.0, 3680.0 / 513.0, -845.0 / 4104.0, 0.0],
    [
        -8.0 / 27.0,
        2.0,
        -3544.0 / 2565.0,
        1859.0 / 4104.0,
        -11.0 / 40.0,
    ],
];
/// The fifth-order weights (the solution kept) and the fourth-order ones (embedded).
const FIFTH: [f64; 6] = [
    16.0 / 135.0,
    0.0,
    6656.0 / 12825.0,
    28561.0 / 56430.0,
    -9.0 / 50.0,
    2.0 / 55.0,
];
const FOURTH: [f64; 6] = [
    25.0 / 216.0,
    0.0,
    1408.0 / 2565.0,
    2197.0 / 4104.0,
    -1.0 / 5.0,
    0.0,
];

impl Segment {
    fn inputs_at(&self, t: f64, u: &mut [f64]) {
        let elapsed = t - self.t_start;
        for ((u, start), slope) in u
            .iter_mut()
            .zip(&self.inputs_at_start)
            .zip(&self.inputs_slope)
        {
            *u = start + slope * elapsed;
        }
    }
}

/// Stages 1 to 5 of a step of size `h` from `(t, y)`, stage 0 (q̇ at the start) given in
/// `k[0]`; false where the system fails.
#[inline(always)]
fn stages<S: HybridSystem, const N: usize>(
    system: &mut S,
    segment: &Segment,
    (t, y, h): (f64, &[f64; N], f64),
    k: &mut [[f64; N]; 6],
    u: &mut [f64],
) -> bool {
    for s in 1..6 {
        let mut stage = *y;
        for l in 0..s {
            let weight = h * A[s][l];
            for i in 0..N {
                stage[i] += weight * k[l][i];
            }
        }
        let ts = t + C[s] * h;
        segment.inputs_at(ts, u);
        if system.rate(segment.mode, ts, &stage, u, &mut k[s]).is_err() {
            return false;
        }
    }
    true
}

/// Integrates `segment` from `y0` with RKF45 (local extrapolation, as graphsim's own),
/// `N` the mode's number of states; `None` where the system fails or a step underflows.
/// Never inlined, so that a profile can count it alone; the right-hand side is inlined
/// into it, as graphsim's run has it for a system whose type it knows.
#[inline(never)]
pub fn rkf45<S: HybridSystem, const N: usize>(
    system: &mut S,
    segment: &Segment,
    y0: [f64; N],
) -> Option<Counts> {
    let mode = segment.mode;
    let info = &system.modes()[mode];
    assert_eq!(info.states.len(), N, "the floor is compiled for {N} states");
    let n_out = system.output_names().len();
    let guards = info.guards.len();
    let mut out = vec![0.0; n_out + guards];
    let mut before = vec![0.0; guards];
    let mut u = segment.inputs_at_start.clone();
    let mut counts = Counts {
        rates: 1,
        accepted: 0,
        rejected: 0,
        crossings: 0,
    };
    let (mut t, mut y) = (segment.t_start, y0);
    let mut k = [[0.0; N]; 6];
    system.rate(mode, t, &y, &u, &mut k[0]).ok()?;
    system.outputs(mode, t, &y, &k[0], &u, &mut out).ok()?;
    before.copy_from_slice(&out[n_out..]);
    let mut h = 1e-4 * (segment.t_end - segment.t_start);
    while t < segment.t_end {
        h = h.min(segment.t_end - t);
        if !stages(system, segment, (t, &y, h), &mut k, &mut u) {
            return None;
        }
        counts.rates += 5;
        let mut y_new = y;
        let mut sum = 0.0;
        for i in 0..N {
            let (mut kept, mut embedded) = (0.0, 0.0);
            for l in 0..6 {
                kept += FIFTH[l] * k[l][i];
                embedded += FOURTH[l] * k[l][i];
            }
            y_new[i] = y[i] + h * kept;
            let scale = segment.atol + segment.rtol * y[i].abs().max(y_new[i].abs());
            let ratio = h * (kept - embedded) / scale;
            sum += ratio * ratio;
        }
        let err = (sum / N as f64).sqrt();
        let factor = (0.9 * err.powf(-0.2)).clamp(0.2, 10.0);
        if err <= 1.0 {
            t += h;
            y = y_new;
            segment.inputs_at(t, &mut u);
            system.rate(mode, t, &y, &u, &mut k[0]).ok()?;
            system.outputs(mode, t, &y, &k[0], &u, &mut out).ok()?;
            counts.rates += 1;
            counts.accepted += 1;
            for (was, now) in before.iter_mut().zip(&out[n_out..]) {
                counts.crossings += u64::from((*was > 0.0) != (*now > 0.0));
                *was = *now;
            }
        } else if err.is_finite() {
            counts.rejected += 1;
        } else {
            return None;
        }
        h *= factor;
        if h < 1e-14 * segment.t_end.abs().max(1.0) {
            return None;
        }
    }
    Some(counts)
}

/// Below the floor: RKF45's fifth-order solution over the steps that end at `step_ends`
/// (a run's accepted steps, given), with no error estimate, no step-size law and no
/// outputs: the stages' chain alone, each stage waiting for the right-hand side before it.
/// Returns the right-hand sides evaluated, or `None` where the system fails. Never inlined,
/// as [`rkf45`].
#[inline(never)]
pub fn given_steps<S: HybridSystem, const N: usize>(
    system: &mut S,
    segment: &Segment,
    y0: [f64; N],
    step_ends: &[f64],
) -> Option<u64> {
    let mut u = segment.inputs_at_start.clone();
    let (mut t, mut y) = (segment.t_start, y0);
    let mut k = [[0.0; N]; 6];
    system.rate(segment.mode, t, &y, &u, &mut k[0]).ok()?;
    for &end in step_ends {
        let h = end - t;
        if !stages(system, segment, (t, &y, h), &mut k, &mut u) {
            return None;
        }
        for i in 0..N {
            let kept: f64 = (0..6).map(|l| FIFTH[l] * k[l][i]).sum();
            y[i] += h * kept;
        }
        t = end;
        segment.inputs_at(t, &mut u);
        system.rate(segment.mode, t, &y, &u, &mut k[0]).ok()?;
    }
    Some(1 + 6 * step_ends.len() as u64)
}
