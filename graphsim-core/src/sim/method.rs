//! The integration methods, by the names scenarios, flags and the API give them.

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
}

impl Method {
    pub const ALL: [Method; 3] = [Method::Rkf45, Method::Dopri5, Method::Ros2];

    /// The method's name in model files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rkf45 => "rkf45",
            Method::Dopri5 => "dopri5",
            Method::Ros2 => "ros2",
        }
    }

    pub fn named(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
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
