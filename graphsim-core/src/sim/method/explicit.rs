//! Embedded explicit Runge-Kutta pairs, from their tableaux.
// Stage sums read as the tableau writes them, with indices.
#![allow(clippy::needless_range_loop)]

use super::{Problem, Stepper};
use crate::sim::SystemError;

pub(super) struct Tableau {
    c: &'static [f64],
    a: &'static [&'static [f64]],
    /// Weights of the solution kept.
    b: &'static [f64],
    /// Weights of the error estimate (kept minus embedded).
    e: &'static [f64],
    /// The last stage is f at the new point (first same as last).
    fsal: bool,
}

pub(super) const RKF45: Tableau = Tableau {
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
};

pub(super) const DOPRI5: Tableau = Tableau {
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
};

/// An explicit pair's step: stages from its tableau, the kept solution and the error
/// estimate as the tableau's weights.
pub(super) struct ExplicitRk {
    tableau: &'static Tableau,
    /// The stages' rates; `k[0]` is q̇ at the step's start.
    k: Vec<Vec<f64>>,
    stage: Vec<f64>,
    y_new: Vec<f64>,
    error: Vec<f64>,
}

impl ExplicitRk {
    pub(super) fn new(tableau: &'static Tableau, n: usize) -> ExplicitRk {
        ExplicitRk {
            tableau,
            k: vec![vec![0.0; n]; tableau.c.len()],
            stage: vec![0.0; n],
            y_new: vec![0.0; n],
            error: vec![0.0; n],
        }
    }
}

impl Stepper for ExplicitRk {
    fn evaluations(&self) -> u64 {
        self.tableau.c.len() as u64 - 1
    }

    fn error_exponent(&self) -> f64 {
        // Both pairs estimate their error at order 4.
        0.2
    }

    fn resize(&mut self, n: usize) {
        for k in &mut self.k {
            k.resize(n, 0.0);
        }
        self.stage.resize(n, 0.0);
        self.y_new.resize(n, 0.0);
        self.error.resize(n, 0.0);
    }

    fn start_rate(&self) -> &[f64] {
        &self.k[0]
    }

    fn start_rate_mut(&mut self) -> &mut [f64] {
        &mut self.k[0]
    }

    /// Leaves the new state in `y_new`, the error estimate in `error`, and for FSAL
    /// pairs f(t+h, y_new) in the last stage.
    fn step(
        &mut self,
        problem: &mut Problem<'_, '_>,
        mode: usize,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<(), SystemError> {
        let n = y.len();
        let tableau = self.tableau;
        for i in 1..tableau.c.len() {
            for j in 0..n {
                let mut acc = 0.0;
                for (l, a) in tableau.a[i].iter().enumerate() {
                    acc += a * self.k[l][j];
                }
                self.stage[j] = y[j] + h * acc;
            }
            problem.rate(mode, t + tableau.c[i] * h, &self.stage, &mut self.k[i])?;
        }
        for j in 0..n {
            let (mut acc, mut err) = (0.0, 0.0);
            for (l, k) in self.k.iter().enumerate() {
                acc += tableau.b[l] * k[j];
                err += tableau.e[l] * k[j];
            }
            self.y_new[j] = y[j] + h * acc;
            self.error[j] = h * err;
        }
        Ok(())
    }

    fn y_new(&self) -> &[f64] {
        &self.y_new
    }

    fn error(&self) -> &[f64] {
        &self.error
    }

    fn end_rate(&self) -> Option<&[f64]> {
        self.tableau
            .fsal
            .then(|| self.k[self.tableau.c.len() - 1].as_slice())
    }
}
