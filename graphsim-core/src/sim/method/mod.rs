//! The integration methods: the list of them by name ([`Method`]), and each behind one
//! trait ([`Stepper`]) that takes one step of a problem ([`Problem`]: the system with its
//! inputs), apart from everything a run does between steps.

mod explicit;
mod rosenbrock;
#[cfg(test)]
mod rotation;
mod step_matrix;

pub use crate::vocabulary::Method;

use super::{HybridSystem, InputSlopes, SystemError};

/// Work to do with a method's stepper, whichever type it is: a run is compiled for each
/// stepper, so that its many calls into the stepper a step are direct and inlined.
pub(crate) trait WithStepper {
    type Output;
    fn with<St: Stepper>(self, stepper: St) -> Self::Output;
}

impl Method {
    /// `work` with a stepper of this method for `n` states, in a run whose modes have
    /// at most `widest`.
    pub(crate) fn with_stepper<W: WithStepper>(
        self,
        n: usize,
        widest: usize,
        work: W,
    ) -> W::Output {
        match self {
            Method::Rkf45 => explicit::with_explicit::<explicit::Rkf45, W>(n, widest, work),
            Method::Dopri5 => explicit::with_explicit::<explicit::Dopri5, W>(n, widest, work),
            Method::Ros2 => work.with(rosenbrock::Rosenbrock::new(&rosenbrock::ROS2, n)),
            Method::Ros34pw2 => work.with(rosenbrock::Rosenbrock::new(&rosenbrock::ROS34PW2, n)),
        }
    }
}

/// What a method steps: a system with its inputs as functions of time. `S` is the
/// system's own type where the caller knows it (generated code), so that a run is
/// compiled with its right-hand side inlined into the stages; or `dyn HybridSystem`.
pub(crate) struct Problem<'s, 'i, S: ?Sized> {
    pub(crate) system: &'s mut S,
    inputs: &'i dyn Fn(f64, &mut [f64]),
    /// Where given, the inputs are affine between breakpoints with these slopes.
    slopes: Option<&'i InputSlopes>,
    /// The inputs at the time last asked for.
    pub(crate) u: Vec<f64>,
    /// That time (the inputs are functions of time alone, so asking again is free).
    u_time: f64,
    /// The inputs and their slopes where the segment begins, when they are affine.
    u_start: Vec<f64>,
    du: Vec<f64>,
    segment_start: f64,
    /// Every slope is zero: `u` holds the segment's inputs, set where it begins.
    held: bool,
    /// The next breakpoint: inputs asked for at or after it take their value just
    /// before it, so that a step ending on a jump sees none of it.
    pub(crate) segment_end: f64,
}

impl<'s, 'i, S: HybridSystem + ?Sized> Problem<'s, 'i, S> {
    pub(crate) fn new(
        system: &'s mut S,
        inputs: &'i dyn Fn(f64, &mut [f64]),
        slopes: Option<&'i InputSlopes>,
    ) -> Problem<'s, 'i, S> {
        let n = system.input_names().len();
        Problem {
            system,
            inputs,
            slopes,
            u: vec![0.0; n],
            u_time: f64::NAN,
            u_start: vec![0.0; n],
            du: vec![0.0; n],
            segment_start: f64::NAN,
            held: false,
            segment_end: f64::INFINITY,
        }
    }
}

impl<S: HybridSystem + ?Sized> Problem<'_, '_, S> {
    /// q̇ at (t, y), with the inputs at t.
    #[inline]
    pub(crate) fn rate(
        &mut self,
        mode: usize,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        self.evaluate_inputs(t);
        self.system.rate(mode, t, y, &self.u, out)
    }

    /// A segment between breakpoints begins at `t` and ends at `end`. Affine inputs are
    /// evaluated here once, with their slopes, for the whole segment.
    pub(crate) fn start_segment(&mut self, t: f64, end: f64) {
        self.segment_end = end;
        self.u_time = f64::NAN;
        if let Some(slopes) = self.slopes {
            self.segment_start = t;
            (self.inputs)(t, &mut self.u_start);
            slopes.evaluate(t, &mut self.du);
            self.held = self.du.iter().all(|&slope| slope == 0.0);
            if self.held {
                self.u.copy_from_slice(&self.u_start);
            }
        }
    }

    /// Sets `u` to the inputs at t (from the left at the segment's end), and remembers t.
    #[inline]
    pub(crate) fn evaluate_inputs(&mut self, t: f64) {
        if self.held {
            return;
        }
        let from_the_left = if t >= self.segment_end {
            self.segment_end.next_down()
        } else {
            t
        };
        if from_the_left == self.u_time {
            return;
        }
        self.u_time = from_the_left;
        if self.slopes.is_some() {
            let dt = from_the_left - self.segment_start;
            for ((u, start), slope) in self.u.iter_mut().zip(&self.u_start).zip(&self.du) {
                *u = start + dt * slope;
            }
        } else {
            (self.inputs)(from_the_left, &mut self.u);
        }
    }

    /// The outputs and guards at (t, y) with q̇ given, with the inputs at t.
    #[inline]
    pub(crate) fn outputs(
        &mut self,
        mode: usize,
        t: f64,
        y: &[f64],
        qdot: &[f64],
        out: &mut [f64],
    ) -> Result<(), SystemError> {
        self.evaluate_inputs(t);
        self.system.outputs(mode, t, y, qdot, &self.u, out)
    }
}

/// One adaptive method: a step with its error estimate, its buffers sized once per mode.
pub(crate) trait Stepper {
    /// Rate evaluations the last step made besides the one at its start.
    fn evaluations(&self) -> u64;
    /// Jacobian evaluations and factorizations of W the last step made (one each, or
    /// none, for the implicit methods).
    fn factorizations(&self) -> u64 {
        0
    }
    /// The step-size controller's exponent, 1/(order of the error estimate + 1).
    fn error_exponent(&self) -> f64;
    /// The weight of the last accepted step's error in the step-size law (β k).
    fn control_memory(&self) -> f64 {
        super::control::GUSTAFSSON_MEMORY
    }
    /// The size of the step after an accepted one of size `h`, for which the control
    /// proposes `proposed`: a method whose next step is cheaper at the same size may hold it.
    fn next_size(&self, _h: f64, proposed: f64) -> f64 {
        proposed
    }
    /// Sizes the buffers for `n` states (a mode switch changes the count).
    fn resize(&mut self, n: usize);
    /// q̇ at the start of the next step, which the integrator provides.
    fn start_rate(&self) -> &[f64];
    fn start_rate_mut(&mut self) -> &mut [f64];
    /// A step of size `h` from (t, y); leaves the new state and the error estimate.
    fn step<S: HybridSystem + ?Sized>(
        &mut self,
        problem: &mut Problem<'_, '_, S>,
        mode: usize,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<(), SystemError>;
    fn y_new(&self) -> &[f64];
    fn error(&self) -> &[f64];
    /// q̇ at the step's end where the method has it for free (first same as last).
    fn end_rate(&self) -> Option<&[f64]>;
    /// The state at t + θh inside the step just taken: the method's own interpolant
    /// where it has one, else the cubic Hermite one through the step's ends (its end
    /// the stepper's own `y_new`). Mutable, so that a method may prepare its interpolant
    /// once per step for the many points a grid or an event search asks of it: so it is
    /// asked only between a step and the writing of the next step's start rate, which a
    /// method's own interpolant may read as the step's f₀.
    fn dense_state(&mut self, step: &StepEnds<'_>, theta: f64, out: &mut [f64]) {
        hermite(step, self.y_new(), theta, out)
    }
    /// Whether the method can step this system at all (an implicit method needs M and
    /// the Jacobians).
    fn supports<S: HybridSystem + ?Sized>(&self, _system: &mut S) -> Result<(), SystemError> {
        Ok(())
    }
}

/// An accepted step's ends as the integrator holds them: y and q̇ at its start, q̇ at
/// its end, and its size (y at its end is the stepper's).
pub(crate) struct StepEnds<'a> {
    pub(crate) y0: &'a [f64],
    pub(crate) f0: &'a [f64],
    pub(crate) f1: &'a [f64],
    pub(crate) h: f64,
}

/// Cubic Hermite interpolation between a step's ends, at θ·h.
// The four vectors are read at the same index, as the formula writes them.
#[allow(clippy::needless_range_loop)]
pub(crate) fn hermite(step: &StepEnds<'_>, y1: &[f64], theta: f64, out: &mut [f64]) {
    let (t2, t3) = (theta * theta, theta * theta * theta);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + theta;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    let h = step.h;
    for j in 0..out.len() {
        out[j] = h00 * step.y0[j] + h10 * h * step.f0[j] + h01 * y1[j] + h11 * h * step.f1[j];
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::Method;

    #[test]
    fn serde_reads_every_method_by_its_name() {
        #[derive(serde::Deserialize)]
        struct Wrapper {
            method: Method,
        }
        for method in Method::ALL {
            let read: Wrapper = toml::from_str(&format!("method = \"{}\"", method.name()))
                .expect("serde reads the name");
            assert_eq!(read.method, method);
        }
    }
}
