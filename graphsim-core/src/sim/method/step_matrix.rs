//! The linear systems of the linearly implicit methods, `W = M − γh J` with
//! `J = ∂f/∂q − ∂(M q̇)/∂q`, kept in the sparse pattern the mode gives for M and the
//! Jacobians.
//!
//! W is not symmetric (J is not), so it is factored with row pivoting: faer's sparse LU,
//! with a COLAMD fill-reducing column order. The pattern is a mode's, so its symbolic
//! analysis is done once per mode entered; each step refactors numerically into buffers
//! sized once, and the solves allocate nothing. The pivot-free [`crate::sim::sparse`]
//! solver is enough for M alone (positive definite) but not for W at large steps.

use crate::sim::{Pattern, SystemError, expect_len};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

/// W of one mode: its compressed columns, where each entry of M and the Jacobians adds
/// into them, and the factorization's symbolic part, numeric part and work space.
pub(super) struct StepMatrix {
    n: usize,
    column_starts: Vec<usize>,
    rows: Vec<usize>,
    values: Vec<f64>,
    /// For each entry of M, ∂f/∂q and ∂(M v)/∂q (in their patterns' order), its place
    /// in `values`.
    places: [Vec<usize>; 3],
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    work: MemBuffer,
    factored: bool,
}

impl std::fmt::Debug for StepMatrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StepMatrix")
            .field("n", &self.n)
            .field("entries", &self.rows.len())
            .finish_non_exhaustive()
    }
}

impl StepMatrix {
    /// The structure of W for a mode with these patterns of M, ∂f/∂q and ∂(M v)/∂q
    /// (each n × n), its diagonal always included so that W = M at h = 0 stays
    /// structurally regular whatever M's pattern says.
    pub(super) fn new(n: usize, patterns: [&Pattern; 3]) -> Result<StepMatrix, SystemError> {
        for pattern in patterns {
            let outside = pattern.entries.iter().any(|&(r, c)| r >= n || c >= n);
            if pattern.rows != n || pattern.columns != n || outside {
                return Err(SystemError::Length {
                    what: "a sparsity pattern of the implicit method's matrices",
                    expected: n,
                    got: pattern.rows.max(pattern.columns),
                });
            }
        }
        // Column-major order, as the compressed columns store them.
        let mut entries: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
        for pattern in patterns {
            entries.extend(pattern.entries.iter().map(|&(r, c)| (c, r)));
        }
        entries.sort_unstable();
        entries.dedup();
        let mut column_starts = Vec::with_capacity(n + 1);
        column_starts.push(0);
        for (place, &(c, _)) in entries.iter().enumerate() {
            while column_starts.len() <= c {
                column_starts.push(place);
            }
        }
        column_starts.resize(n + 1, entries.len());
        let rows: Vec<usize> = entries.iter().map(|&(_, r)| r).collect();
        let places = patterns.map(|pattern| {
            pattern
                .entries
                .iter()
                .map(|&(r, c)| {
                    entries
                        .binary_search(&(c, r))
                        .expect("every pattern's entry is in W's")
                })
                .collect()
        });
        let structure = SymbolicSparseColMatRef::new_checked(n, n, &column_starts, None, &rows);
        let symbolic = factorize_symbolic_lu(structure, Default::default())
            .map_err(|_| SystemError::Unsupported("memory for the sparse LU's analysis"))?;
        let work = MemBuffer::try_new(
            symbolic
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default())
                .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)),
        )
        .map_err(|_| SystemError::Unsupported("memory for the sparse LU's work space"))?;
        Ok(StepMatrix {
            n,
            values: vec![0.0; rows.len()],
            column_starts,
            rows,
            places,
            symbolic,
            numeric: NumericLu::new(),
            work,
            factored: false,
        })
    }

    /// Assembles W = M − γh (∂f/∂q − ∂(M v)/∂q) from the three matrices' entry values
    /// and factors it; an error if a value is not finite or W is singular, which the
    /// integrator answers with a smaller step (W tends to M as h does).
    pub(super) fn factor(
        &mut self,
        matrices: [&[f64]; 3],
        gamma_h: f64,
    ) -> Result<(), SystemError> {
        self.factored = false;
        for (values, places) in matrices.iter().zip(&self.places) {
            expect_len(
                "the implicit method's matrix entries",
                values.len(),
                places.len(),
            )?;
            if values.iter().any(|v| !v.is_finite()) {
                return Err(SystemError::SingularMass);
            }
        }
        self.values.fill(0.0);
        let weights = [1.0, -gamma_h, gamma_h];
        for ((values, places), weight) in matrices.iter().zip(&self.places).zip(weights) {
            for (&place, &v) in places.iter().zip(values.iter()) {
                self.values[place] += weight * v;
            }
        }
        let structure = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.column_starts,
            None,
            &self.rows,
        );
        let matrix = SparseColMatRef::new(structure, &self.values);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                matrix,
                Par::Seq,
                MemStack::new(&mut self.work),
                Default::default(),
            )
            .map_err(|_| SystemError::SingularMass)?;
        self.factored = true;
        Ok(())
    }

    /// Solves W x = b with the last factorization, x overwriting b; an error if there is
    /// none or x is not finite (a singular W shows there, as pivots of zero).
    pub(super) fn solve(&mut self, b: &mut [f64]) -> Result<(), SystemError> {
        if !self.factored {
            return Err(SystemError::SingularMass);
        }
        crate::sim::expect_len("the implicit method's right-hand side", b.len(), self.n)?;
        let lu = faer::sparse::linalg::lu::LuRef::new_unchecked(&self.symbolic, &self.numeric);
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(b, self.n, 1),
            Par::Seq,
            MemStack::new(&mut self.work),
        );
        if b.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SystemError::SingularMass)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::StepMatrix;
    use crate::sim::Pattern;
    use nalgebra::{DMatrix, DVector};

    /// A nonsymmetric W whose leading entry vanishes, so that elimination without row
    /// exchanges would divide by zero: the sparse LU solves it as a dense pivoted LU does.
    #[test]
    fn solves_a_matrix_that_needs_row_exchanges_as_a_dense_lu_does() {
        let n = 5;
        let mass = Pattern::new(n, n, (1..n).map(|i| (i, i)).collect::<Vec<_>>());
        let mut jacobian_entries = vec![(0, 1), (1, 0), (0, 0)];
        for i in 1..n - 1 {
            jacobian_entries.extend([(i, i + 1), (i + 1, i)]);
        }
        jacobian_entries.push((n - 1, 0));
        let jacobian = Pattern::new(n, n, jacobian_entries);
        let none = Pattern::new(n, n, Vec::new());
        let m_values: Vec<f64> = (1..n).map(|i| 1.0 + i as f64).collect();
        let j_values: Vec<f64> = (0..jacobian.len())
            .map(|k| {
                if k == 2 {
                    0.0
                } else {
                    (k as f64 * 0.9).sin() + 0.3
                }
            })
            .collect();
        let gamma_h = 0.7;
        let dense = DMatrix::from_row_slice(n, n, &mass.dense(&m_values))
            - DMatrix::from_row_slice(n, n, &jacobian.dense(&j_values)) * gamma_h;
        assert_eq!(dense[(0, 0)], 0.0, "the first pivot needs an exchange");
        let b: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64).cos()).collect();
        let expected = dense.lu().solve(&DVector::from_vec(b.clone())).unwrap();
        let mut w = StepMatrix::new(n, [&mass, &jacobian, &none]).unwrap();
        for _ in 0..2 {
            w.factor([&m_values, &j_values, &[]], gamma_h).unwrap();
            let mut x = b.clone();
            w.solve(&mut x).unwrap();
            crate::sim::assert_solution(&x, expected.as_slice(), 1e-13);
        }
    }

    #[test]
    fn a_singular_or_non_finite_matrix_is_an_error_not_a_panic() {
        let n = 2;
        let full = Pattern::new(n, n, vec![(0, 0), (0, 1), (1, 0), (1, 1)]);
        let none = Pattern::new(n, n, Vec::new());
        let mut w = StepMatrix::new(n, [&full, &none, &none]).unwrap();
        let mut x = [1.0, 1.0];
        assert!(w.solve(&mut x).is_err(), "no factorization yet");
        let singular = w.factor([&[1.0, 2.0, 2.0, 4.0], &[], &[]], 0.1);
        assert!(singular.is_err() || w.solve(&mut x).is_err());
        assert!(
            w.factor([&[1.0, f64::NAN, 0.0, 1.0], &[], &[]], 0.1)
                .is_err()
        );
        let outside = Pattern::new(n, n, vec![(2, 0)]);
        assert!(StepMatrix::new(n, [&outside, &none, &none]).is_err());
    }
}
