//! Sparse solves of `M x = f` for models too large for a dense mass matrix.
//!
//! The pattern of M is known when the equations are derived, so the fill of its
//! factorization is worked out once ([`SparseLu::new`]) and every solve after that is
//! numeric only, without allocation. There is no pivoting: a mass matrix built from
//! kinetic energy is symmetric positive definite, for which elimination in any order
//! is stable (it is Cholesky in another scaling), and the rows come signed with a
//! positive diagonal. A zero or non-finite pivot makes the solve report failure.

use super::SingularMatrix;

/// LU factors of one sparsity pattern, stored row by row (compressed rows), with a
/// dense work row for the rows that eliminate.
#[derive(Debug, Clone)]
pub struct SparseLu {
    n: usize,
    /// Row i's factor entries are `start[i]..start[i + 1]`, columns increasing.
    start: Vec<usize>,
    columns: Vec<usize>,
    values: Vec<f64>,
    /// Where each row's diagonal sits in `columns`.
    diagonal: Vec<usize>,
    /// Where each entry of M (in input order) goes in `values`.
    places: Vec<usize>,
    /// Every entry is on the diagonal (a chain's masses, a ladder's capacitances):
    /// then solving is dividing.
    diagonal_only: bool,
    /// Whether `values` holds the factors of the last matrix given.
    factored: bool,
    work: Vec<f64>,
}

impl SparseLu {
    /// Analyses the pattern of an n × n matrix (entries as (row, column), any order).
    pub fn new(n: usize, pattern: &[(usize, usize)]) -> SparseLu {
        let mut rows: Vec<std::collections::BTreeSet<usize>> =
            (0..n).map(|i| std::iter::once(i).collect()).collect();
        for &(i, j) in pattern {
            rows[i].insert(j);
        }
        // Row i takes the upper part of every earlier row it eliminates with, fill included.
        let mut start = vec![0];
        let mut columns: Vec<usize> = Vec::new();
        let mut diagonal = Vec::with_capacity(n);
        for (i, row) in rows.iter_mut().enumerate() {
            let mut row = std::mem::take(row);
            let mut k = row.first().copied().filter(|&k| k < i);
            while let Some(pivot) = k {
                row.extend(
                    columns[diagonal[pivot] + 1..start[pivot + 1]]
                        .iter()
                        .copied(),
                );
                k = row.range(pivot + 1..i).next().copied();
            }
            let first = columns.len();
            columns.extend(row);
            diagonal.push(
                first
                    + columns[first..]
                        .binary_search(&i)
                        .expect("the diagonal is in every row"),
            );
            start.push(columns.len());
        }
        let places = pattern
            .iter()
            .map(|&(i, j)| {
                start[i]
                    + columns[start[i]..start[i + 1]]
                        .binary_search(&j)
                        .expect("in the pattern")
            })
            .collect();
        SparseLu {
            n,
            diagonal_only: columns.len() == n,
            factored: false,
            values: vec![0.0; columns.len()],
            start,
            columns,
            diagonal,
            places,
            work: vec![0.0; n],
        }
    }

    /// The number of stored factor entries (the pattern's plus the fill).
    pub fn factor_entries(&self) -> usize {
        self.columns.len()
    }

    /// Factors M given by its entry values (in the order of the pattern) and solves
    /// `M x = f`, x overwriting f; an error if a pivot is zero or not finite.
    pub fn solve(&mut self, entries: &[f64], f: &mut [f64]) -> Result<(), SingularMatrix> {
        self.factor(entries)?;
        self.substitute(f)
    }

    /// Factors M given by its entry values (in the order of the pattern), for
    /// [`SparseLu::substitute`] to use as often as it is asked (a mass matrix of the
    /// parameters alone is factored once per parameter set). An error if a pivot is
    /// zero or not finite (or the values do not fit the pattern).
    pub fn factor(&mut self, entries: &[f64]) -> Result<(), SingularMatrix> {
        self.factored = false;
        if entries.len() != self.places.len() {
            return Err(SingularMatrix);
        }
        self.values.fill(0.0);
        for (&place, &v) in self.places.iter().zip(entries) {
            self.values[place] += v;
        }
        if self.diagonal_only {
            self.factored = self.values.iter().all(|&m| m != 0.0 && m.is_finite());
            return if self.factored {
                Ok(())
            } else {
                Err(SingularMatrix)
            };
        }
        for i in 0..self.n {
            let (first, d, end) = (self.start[i], self.diagonal[i], self.start[i + 1]);
            // A row with nothing left of its diagonal (all of a diagonal M) is done.
            if first < d {
                for k in first..end {
                    self.work[self.columns[k]] = self.values[k];
                }
                for k in first..d {
                    let pivot_row = self.columns[k];
                    let l = self.work[pivot_row] / self.values[self.diagonal[pivot_row]];
                    self.work[pivot_row] = l;
                    for m in self.diagonal[pivot_row] + 1..self.start[pivot_row + 1] {
                        self.work[self.columns[m]] -= l * self.values[m];
                    }
                }
                for k in first..end {
                    self.values[k] = self.work[self.columns[k]];
                }
            }
            let pivot = self.values[d];
            if pivot == 0.0 || !pivot.is_finite() {
                return Err(SingularMatrix);
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves `M x = f` with the last factorization, x overwriting f; an error if there
    /// is none or the solution is not finite.
    pub fn substitute(&self, f: &mut [f64]) -> Result<(), SingularMatrix> {
        if !self.factored || f.len() != self.n {
            return Err(SingularMatrix);
        }
        if self.diagonal_only {
            for (x, &m) in f.iter_mut().zip(&self.values) {
                *x /= m;
            }
            return finite(f);
        }
        // L y = f (unit diagonal), then U x = y.
        for i in 0..self.n {
            let mut sum = 0.0;
            for k in self.start[i]..self.diagonal[i] {
                sum += self.values[k] * f[self.columns[k]];
            }
            f[i] -= sum;
        }
        for i in (0..self.n).rev() {
            let d = self.diagonal[i];
            let mut sum = 0.0;
            for k in d + 1..self.start[i + 1] {
                sum += self.values[k] * f[self.columns[k]];
            }
            f[i] = (f[i] - sum) / self.values[d];
        }
        finite(f)
    }
}

fn finite(x: &[f64]) -> Result<(), SingularMatrix> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SingularMatrix)
    }
}

#[cfg(test)]
mod tests {
    use super::SparseLu;

    /// Against a dense solve, on a banded SPD matrix whose factors fill in, with the
    /// entries given out of order.
    #[test]
    fn solves_like_a_dense_factorization() {
        let n = 7;
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i, 4.0 + i as f64));
            if i + 2 < n {
                entries.push((i, i + 2, 1.0 + 0.1 * i as f64));
                entries.push((i + 2, i, 1.0 + 0.1 * i as f64));
            }
        }
        entries.push((0, n - 1, 0.5));
        entries.push((n - 1, 0, 0.5));
        entries.reverse();
        let pattern: Vec<(usize, usize)> = entries.iter().map(|&(i, j, _)| (i, j)).collect();
        let values: Vec<f64> = entries.iter().map(|e| e.2).collect();
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        for &(i, j, v) in &entries {
            dense[(i, j)] += v;
        }
        let f: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 1.0).collect();
        let expected = dense
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_vec(f.clone()))
            .unwrap();
        let mut lu = SparseLu::new(n, &pattern);
        assert!(lu.factor_entries() > pattern.len(), "the pattern fills in");
        for _ in 0..2 {
            let mut x = f.clone();
            assert!(lu.solve(&values, &mut x).is_ok());
            crate::sim::assert_solution(&x, expected.as_slice(), 1e-13);
        }
    }

    #[test]
    fn a_zero_pivot_is_reported() {
        let mut lu = SparseLu::new(2, &[(0, 1), (1, 0)]);
        let mut f = [1.0, 2.0];
        assert!(lu.solve(&[1.0, 1.0], &mut f).is_err());
    }
}
