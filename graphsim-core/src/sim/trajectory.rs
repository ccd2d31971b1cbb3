//! What a run gives back: samples, events, counts; and what stops it.

use super::SystemError;

/// The outputs at one instant: a view into a run's [`Samples`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Sample<'a> {
    pub t: f64,
    pub mode: usize,
    pub outputs: &'a [f64],
}

/// A run's samples, stored flat: every sample's outputs in one vector, not one
/// allocation per sample (which cost a fifth of a short run with a dense grid).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    /// Outputs per sample, fixed by the first sample stored.
    width: usize,
    times: Vec<f64>,
    modes: Vec<usize>,
    values: Vec<f64>,
}

impl Samples {
    pub fn len(&self) -> usize {
        self.times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    #[inline]
    pub fn get(&self, index: usize) -> Option<Sample<'_>> {
        (index < self.len()).then(|| self.at(index))
    }

    /// Sample `index`, which must be stored.
    #[inline]
    fn at(&self, index: usize) -> Sample<'_> {
        Sample {
            t: self.times[index],
            mode: self.modes[index],
            outputs: &self.values[index * self.width..][..self.width],
        }
    }

    pub fn first(&self) -> Option<Sample<'_>> {
        self.get(0)
    }

    pub fn last(&self) -> Option<Sample<'_>> {
        self.get(self.len().checked_sub(1)?)
    }

    pub fn iter(&self) -> SampleIter<'_> {
        SampleIter {
            samples: self,
            range: 0..self.len(),
        }
    }

    /// The samples' times, in order.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Every sample's outputs in one slice, sample after sample ([`Samples::width`]
    /// each): the samples as a row-major matrix, without a copy.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The outputs each sample has (0 while there is no sample).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Room for `samples` of `width` outputs before the vectors grow.
    pub(super) fn reserve(&mut self, samples: usize, width: usize) {
        self.times.reserve(samples);
        self.modes.reserve(samples);
        self.values.reserve(samples.saturating_mul(width));
    }

    /// Gives back the room reserved beyond the samples stored.
    pub(super) fn shrink_to_fit(&mut self) {
        self.times.shrink_to_fit();
        self.modes.shrink_to_fit();
        self.values.shrink_to_fit();
    }

    #[inline]
    pub(super) fn push(&mut self, t: f64, mode: usize, outputs: &[f64]) {
        if self.is_empty() {
            self.width = outputs.len();
        }
        debug_assert_eq!(outputs.len(), self.width, "samples of one width");
        self.times.push(t);
        self.modes.push(mode);
        // Element by element: a sample of a few outputs costs less than a call to memcpy.
        self.values.extend(outputs.iter().copied());
    }
}

/// The samples of a [`Samples`] in order.
#[derive(Debug, Clone)]
pub struct SampleIter<'a> {
    samples: &'a Samples,
    range: std::ops::Range<usize>,
}

impl<'a> Iterator for SampleIter<'a> {
    type Item = Sample<'a>;

    #[inline]
    fn next(&mut self) -> Option<Sample<'a>> {
        self.range.next().map(|i| self.samples.at(i))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.range.size_hint()
    }
}

impl DoubleEndedIterator for SampleIter<'_> {
    fn next_back(&mut self) -> Option<Self::Item> {
        self.range.next_back().map(|i| self.samples.at(i))
    }
}

impl ExactSizeIterator for SampleIter<'_> {}

impl<'a> IntoIterator for &'a Samples {
    type Item = Sample<'a>;
    type IntoIter = SampleIter<'a>;

    fn into_iter(self) -> SampleIter<'a> {
        self.iter()
    }
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum EventKind {
    /// `element` went from mode `from` to mode `to` of the system.
    Switch {
        element: String,
        from: usize,
        to: usize,
    },
    Stop,
}

#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
    /// The outputs at the event, in the mode before it.
    pub outputs: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Trajectory {
    /// At the start, every accepted step, and both sides of every event.
    pub samples: Samples,
    /// On the fixed output grid, when one was asked for.
    pub grid: Samples,
    pub events: Vec<Event>,
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rate_evaluations: u64,
    /// Jacobian evaluations, each with a factorization of W (implicit methods only).
    pub factorizations: u64,
}

/// The most grid samples a run makes room for before it starts: a run that stops early
/// (its stop rule) must not hold the whole grid's memory for nothing.
const RESERVED_GRID_SAMPLES: u64 = 1 << 16;

/// The step samples a run that stores them makes room for before it starts, and the
/// most values they may hold: a run of a small model then stores its first thousand
/// steps without its vectors moving as they grow (that growth, copies included, was 3 %
/// of the paper-forward run), while a large model's run reserves no more than 128 KiB of
/// values for them. What the run did not use it gives back at its end.
const RESERVED_STEP_SAMPLES: usize = 1024;
const RESERVED_STEP_VALUES: usize = 1 << 14;

impl Trajectory {
    /// An empty trajectory with room for a grid of `points` samples of `width` outputs,
    /// so that sampling it does not grow the vectors step by step, and, where the run
    /// stores `step_samples`, for its first steps' samples.
    pub(super) fn with_room(points: u64, width: usize, step_samples: bool) -> Trajectory {
        let mut trajectory = Trajectory::default();
        let points = points.min(RESERVED_GRID_SAMPLES) as usize;
        trajectory.grid.reserve(points, width);
        if step_samples {
            let steps = (RESERVED_STEP_VALUES / width.max(1)).clamp(1, RESERVED_STEP_SAMPLES);
            trajectory.samples.reserve(steps, width);
        }
        trajectory
    }

    pub fn last(&self) -> Sample<'_> {
        self.samples
            .last()
            .expect("a trajectory starts with a sample")
    }

    /// The samples a report or a file shows: the grid when there is one, else every
    /// sample.
    pub fn rows(&self) -> &Samples {
        if self.grid.is_empty() {
            &self.samples
        } else {
            &self.grid
        }
    }
}

/// A run that could not start or could not go on, with where it stood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error("the step size fell below {h:e} at t = {t} in mode {mode}, state {state:?}")]
    StepUnderflow {
        t: f64,
        h: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error("the state became non-finite at t = {t} in mode {mode}, state {state:?}")]
    NonFinite {
        t: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error(
        "more than {steps} steps were needed; stopped at t = {t} in mode {mode}, state {state:?}"
    )]
    TooManySteps {
        steps: u64,
        t: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error("the mass matrix is singular at t = {t} in mode {mode}, state {state:?}")]
    SingularMass {
        t: f64,
        mode: String,
        state: Vec<f64>,
    },
    #[error(
        "chattering at t = {t}: {switches} mode switches without time advancing, last into mode {mode}, state {state:?}; \
         both sides of the switching surface push back"
    )]
    Chattering {
        t: f64,
        switches: usize,
        mode: String,
        state: Vec<f64>,
    },
    #[error("mode {0} does not exist")]
    NoSuchMode(usize),
    #[error("the initial state has {got} values for the {expected} states of mode {mode}")]
    InitialState {
        mode: String,
        expected: usize,
        got: usize,
    },
    #[error("the run ends at t = {t_end} before it starts at t = {t_start}")]
    TimeSpan { t_start: f64, t_end: f64 },
    #[error(
        "input `{input}`'s table covers t = {first} to {last}, but the run goes from t = {t_start} to {t_end}; \
         hold its end values (`extrapolation = \"hold\"`) or run within it"
    )]
    BeyondTable {
        input: String,
        first: f64,
        last: f64,
        t_start: f64,
        t_end: f64,
    },
    #[error("the output step {0} must be a positive number")]
    BadOutputStep(f64),
    #[error("tolerances must be positive")]
    Tolerance { rtol: f64, atol: f64 },
    #[error("no mode has {element} in mode {to} with the other elements as in mode {from}")]
    NoTargetMode {
        element: String,
        to: String,
        from: String,
    },
    #[error("state {state} of mode {mode} is not among the outputs")]
    StateNotAnOutput { state: String, mode: String },
    /// A size the run would reach is over its limit (the output grid's points, the values
    /// stored, the steps asked for).
    #[error("{0}")]
    OverLimit(#[from] crate::OverLimit),
    /// The method needs what the system does not give (ROS2 without Jacobians).
    #[error("{method} cannot run this system: {source}")]
    Unsupported {
        method: super::Method,
        #[source]
        source: SystemError,
    },
    /// The system failed where the integrator cannot retry with a smaller step.
    #[error("at t = {t} in mode {mode}: {source}")]
    System {
        t: f64,
        mode: String,
        #[source]
        source: SystemError,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_samples_give_back_each_sample_as_stored() {
        let mut samples = Samples::default();
        assert!(samples.first().is_none() && samples.last().is_none());
        let stored: Vec<(f64, usize, [f64; 3])> = (0..5)
            .map(|i| {
                (
                    0.1 * i as f64,
                    i % 2,
                    [i as f64, -(i as f64), 1.0 / (1.0 + i as f64)],
                )
            })
            .collect();
        for (t, mode, outputs) in &stored {
            samples.push(*t, *mode, outputs);
        }
        assert_eq!(samples.len(), stored.len());
        let forward: Vec<_> = samples.iter().collect();
        let backward: Vec<_> = samples.iter().rev().collect();
        for (k, (t, mode, outputs)) in stored.iter().enumerate() {
            let expected = Sample {
                t: *t,
                mode: *mode,
                outputs,
            };
            assert_eq!(samples.get(k), Some(expected));
            assert_eq!(forward[k], expected);
            assert_eq!(backward[stored.len() - 1 - k], expected);
        }
        assert_eq!(samples.get(stored.len()), None);
        assert_eq!(samples.iter().len(), stored.len());
        assert_eq!(
            samples.times(),
            stored.iter().map(|s| s.0).collect::<Vec<_>>()
        );
    }
}
