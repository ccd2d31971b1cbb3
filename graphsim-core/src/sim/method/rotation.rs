//! The test system the methods' tests step: a rotation with a mass matrix that moves
//! with the state, for the explicit methods (its rate) and the implicit ones (M, f and
//! the Jacobians) alike.

use super::Problem;
use crate::domain::VariableKind;
use crate::equations::StateVariable;
use crate::sim::{HybridSystem, ImplicitSystem, ModeInfo, SystemError};

/// The rotation q = (cos t, −sin t) written as M(q) q̇ = f(q) with a mass matrix that
/// moves with the state, M = diag(1 + q₀², 2): the stages must see M where they are.
pub(super) struct Rotation {
    modes: Vec<ModeInfo>,
}

impl Rotation {
    fn new() -> Rotation {
        let states = ["a", "b"]
            .map(|n| StateVariable::new(n, n, VariableKind::Across))
            .to_vec();
        let mode = ModeInfo::new("only", Vec::new(), states, Vec::new()).with_patterns(
            vec![(0, 0), (1, 1)],
            vec![(0, 0), (0, 1), (1, 0)],
            vec![(0, 0)],
        );
        Rotation { modes: vec![mode] }
    }
}

impl HybridSystem for Rotation {
    fn modes(&self) -> &[ModeInfo] {
        &self.modes
    }
    fn parameter_names(&self) -> &[String] {
        &[]
    }
    fn parameters(&self) -> &[f64] {
        &[]
    }
    fn set_parameters(&mut self, _values: &[f64]) -> Result<(), SystemError> {
        Ok(())
    }
    fn output_names(&self) -> &[String] {
        &[]
    }
    fn input_names(&self) -> &[String] {
        &[]
    }
    fn rate(
        &mut self,
        _mode: usize,
        _t: f64,
        q: &[f64],
        _u: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), SystemError> {
        qdot[0] = q[1];
        qdot[1] = -q[0];
        Ok(())
    }
    fn outputs(
        &mut self,
        _mode: usize,
        _t: f64,
        _q: &[f64],
        _qdot: &[f64],
        _u: &[f64],
        _out: &mut [f64],
    ) -> Result<(), SystemError> {
        Ok(())
    }
    fn implicit(&mut self) -> Option<&mut dyn ImplicitSystem> {
        Some(self)
    }
}

impl ImplicitSystem for Rotation {
    fn mass_and_rhs(
        &mut self,
        _mode: usize,
        _t: f64,
        q: &[f64],
        _u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
    ) -> Result<(), SystemError> {
        m.copy_from_slice(&[1.0 + q[0] * q[0], 2.0]);
        f.copy_from_slice(&[m[0] * q[1], -2.0 * q[0]]);
        Ok(())
    }
    fn jacobians(
        &mut self,
        _mode: usize,
        _t: f64,
        q: &[f64],
        qdot: &[f64],
        _u: &[f64],
        df: &mut [f64],
        dmv: &mut [f64],
    ) -> Result<(), SystemError> {
        df.copy_from_slice(&[2.0 * q[0] * q[1], 1.0 + q[0] * q[0], -2.0]);
        dmv[0] = 2.0 * q[0] * qdot[0];
        Ok(())
    }
}

/// `f` run on a problem of the rotation, without inputs.
pub(super) fn on_rotation<R>(f: impl FnOnce(&mut Problem<'_, '_, Rotation>) -> R) -> R {
    let mut system = Rotation::new();
    let no_inputs = |_t: f64, _u: &mut [f64]| {};
    let mut problem = Problem::new(&mut system, &no_inputs, None);
    f(&mut problem)
}
