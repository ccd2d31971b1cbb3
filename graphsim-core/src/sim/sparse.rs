//! Sparse solves of `M x = f` for models too large for a dense mass matrix.
//!
//! The pattern of M is known when the equations are derived, so the fill of its
//! factorization is worked out once ([`SparseLu::new`]) and every solve after that is
//! numeric only, without allocation. There is no pivoting: a mass matrix built from
//! kinetic energy is symmetric positive definite, for which elimination in any order
//! is stable (it is Cholesky in another scaling), and the rows come signed with a
//! positive diagonal. A zero or non-finite pivot makes the solve report failure.

/// LU factors of one sparsity pattern, row by row, with a dense work row.
#[derive(Debug, Clone)]
pub struct SparseLu {
    n: usize,
    /// For each entry of M in input order: its row, and its place in that factor row.
    places: Vec<(usize, usize)>,
    /// Columns of each factor row, increasing; the diagonal is always present.
    columns: Vec<Vec<usize>>,
    /// Where the diagonal sits in `columns[i]`.
    diagonal: Vec<usize>,
    values: Vec<Vec<f64>>,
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
        let mut columns: Vec<Vec<usize>> = Vec::with_capacity(n);
        for (i, row) in rows.iter_mut().enumerate() {
            let mut row = std::mem::take(row);
            let mut k = row.first().copied().filter(|&k| k < i);
            while let Some(pivot) = k {
                let upper: Vec<usize> = columns[pivot]
                    .iter()
                    .copied()
                    .filter(|&j| j > pivot)
                    .collect();
                row.extend(upper);
                k = row.range(pivot + 1..i).next().copied();
            }
            columns.push(row.into_iter().collect());
        }
        let diagonal = columns
            .iter()
            .enumerate()
            .map(|(i, c)| c.binary_search(&i).expect("the diagonal is in every row"))
            .collect();
        let values = columns.iter().map(|c| vec![0.0; c.len()]).collect();
        let places = pattern
            .iter()
            .map(|&(i, j)| (i, columns[i].binary_search(&j).expect("in the pattern")))
            .collect();
        SparseLu {
            n,
            places,
            columns,
            diagonal,
            values,
            work: vec![0.0; n],
        }
    }

    /// The number of stored factor entries (the pattern's plus the fill).
    pub fn factor_entries(&self) -> usize {
        self.columns.iter().map(Vec::len).sum()
    }

    /// Factors M given by its entry values (in the order of the pattern) and solves
    /// `M x = f`, x overwriting f. False if a pivot is zero or not finite.
    pub fn solve(&mut self, entries: &[f64], f: &mut [f64]) -> bool {
        if entries.len() != self.places.len() || f.len() != self.n {
            return false;
        }
        let work = &mut self.work;
        for values in &mut self.values {
            values.fill(0.0);
        }
        for (&(i, place), &v) in self.places.iter().zip(entries) {
            self.values[i][place] += v;
        }
        for i in 0..self.n {
            let columns = &self.columns[i];
            for (&j, &v) in columns.iter().zip(&self.values[i]) {
                work[j] = v;
            }
            for &k in &columns[..self.diagonal[i]] {
                let l = work[k] / self.values[k][self.diagonal[k]];
                work[k] = l;
                let start = self.diagonal[k] + 1;
                for (&j, &u) in self.columns[k][start..]
                    .iter()
                    .zip(&self.values[k][start..])
                {
                    work[j] -= l * u;
                }
            }
            let pivot = work[i];
            if pivot == 0.0 || !pivot.is_finite() {
                return false;
            }
            for (value, &j) in self.values[i].iter_mut().zip(columns) {
                *value = work[j];
            }
        }
        // L y = f (unit diagonal), then U x = y.
        for i in 0..self.n {
            let d = self.diagonal[i];
            let sum: f64 = self.columns[i][..d]
                .iter()
                .zip(&self.values[i][..d])
                .map(|(&k, &l)| l * f[k])
                .sum();
            f[i] -= sum;
        }
        for i in (0..self.n).rev() {
            let d = self.diagonal[i];
            let sum: f64 = self.columns[i][d + 1..]
                .iter()
                .zip(&self.values[i][d + 1..])
                .map(|(&j, &u)| u * f[j])
                .sum();
            f[i] = (f[i] - sum) / self.values[i][d];
        }
        f.iter().all(|x| x.is_finite())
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
            assert!(lu.solve(&values, &mut x));
            for i in 0..n {
                assert!(
                    (x[i] - expected[i]).abs() < 1e-13,
                    "x[{i}] = {} vs {}",
                    x[i],
                    expected[i]
                );
            }
        }
    }

    #[test]
    fn a_zero_pivot_is_reported() {
        let mut lu = SparseLu::new(2, &[(0, 1), (1, 0)]);
        let mut f = [1.0, 2.0];
        assert!(!lu.solve(&[1.0, 1.0], &mut f));
    }
}
