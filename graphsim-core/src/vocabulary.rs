//! The vocabulary every layer shares: small types with no behaviour beyond their names,
//! kept at the bottom so that the modules read one way (model → format → check → graph →
//! equations → sim → fmi) and none imports a module above it for a word.

use serde::{Deserialize, Serialize};

/// An adaptive integration method. The enum is the one list of methods: the model
/// file's `solver.method` reads it through serde, the command line's `--method` through
/// clap (feature `clap`), and [`Method::name`] spells it for both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Method {
    /// Runge-Kutta-Fehlberg 4(5), the paper's method (the fifth-order solution is kept).
    Rkf45,
    /// Dormand-Prince 5(4).
    Dopri5,
    /// ROS2, a linearly implicit Rosenbrock-W method (order 2, L-stable, embedded order 1)
    /// through the system's Jacobians and mass matrix: for stiff models.
    Ros2,
    /// ROS34PW2, a Rosenbrock-W method of order 3 (embedded order 2, L-stable, stiffly
    /// accurate, four stages): for stiff models at tighter tolerances.
    Ros34pw2,
}

impl Method {
    /// Every method; a new one goes at the end, since an FMU numbers its methods in this
    /// order.
    pub const ALL: [Method; 4] = [
        Method::Rkf45,
        Method::Dopri5,
        Method::Ros2,
        Method::Ros34pw2,
    ];

    /// The method's name in model files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rkf45 => "rkf45",
            Method::Dopri5 => "dopri5",
            Method::Ros2 => "ros2",
            Method::Ros34pw2 => "ros34pw2",
        }
    }

    pub fn named(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Which way a guard expression must cross zero to fire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Rising,
    Falling,
}

/// A matrix that could not be factored: singular, or not positive definite where
/// Cholesky was asked for, or with a non-finite entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the matrix is singular (or, for Cholesky, not positive definite)")]
pub struct SingularMatrix;
