//! Small dense solves without allocation, for mass matrices of a handful of states.
// Matrix kernels read as the textbook writes them, with indices.
#![allow(clippy::needless_range_loop)]

use crate::vocabulary::SingularMatrix;

impl From<SingularMatrix> for super::SystemError {
    fn from(_: SingularMatrix) -> super::SystemError {
        super::SystemError::SingularMass
    }
}

/// Solves M x = f in place (x overwrites f) by Cholesky; M must be symmetric positive
/// definite, which a mass matrix built from kinetic energy is.
pub fn cholesky_solve<const N: usize>(
    m: &mut [[f64; N]; N],
    f: &mut [f64; N],
) -> Result<(), SingularMatrix> {
    cholesky_factor(m)?;
    cholesky_substitute(m, f);
    Ok(())
}

/// Overwrites the lower triangle of a symmetric positive definite M with its Cholesky
/// factor L (M = L Lᵀ); an error if M is not positive definite. A mass matrix that depends
/// on the parameters alone is factored once per parameter set this way.
pub fn cholesky_factor<const N: usize>(m: &mut [[f64; N]; N]) -> Result<(), SingularMatrix> {
    for j in 0..N {
        let mut d = m[j][j];
        for k in 0..j {
            d -= m[j][k] * m[j][k];
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(SingularMatrix);
        }
        let d = d.sqrt();
        m[j][j] = d;
        for i in j + 1..N {
            let mut s = m[i][j];
            for k in 0..j {
                s -= m[i][k] * m[j][k];
            }
            m[i][j] = s / d;
        }
    }
    Ok(())
}

/// Solves L Lᵀ x = f in place with the factor [`cholesky_factor`] left in `l`.
pub fn cholesky_substitute<const N: usize>(l: &[[f64; N]; N], f: &mut [f64; N]) {
    for i in 0..N {
        let mut s = f[i];
        for k in 0..i {
            s -= l[i][k] * f[k];
        }
        f[i] = s / l[i][i];
    }
    for i in (0..N).rev() {
        let mut s = f[i];
        for k in i + 1..N {
            s -= l[k][i] * f[k];
        }
        f[i] = s / l[i][i];
    }
}

/// Solves M x = f in place by LU with complete pivoting, for mass matrices that are not
/// symmetric.
pub fn lu_solve<const N: usize>(
    m: &mut [[f64; N]; N],
    f: &mut [f64; N],
) -> Result<(), SingularMatrix> {
    let mut columns = [0usize; N];
    for (i, c) in columns.iter_mut().enumerate() {
        *c = i;
    }
    for k in 0..N {
        let (mut pr, mut pc, mut best) = (k, k, 0.0);
        for (r, row) in m.iter().enumerate().skip(k) {
            for (c, value) in row.iter().enumerate().skip(k) {
                if value.abs() > best {
                    (pr, pc, best) = (r, c, value.abs());
                }
            }
        }
        if best == 0.0 || !best.is_finite() {
            return Err(SingularMatrix);
        }
        m.swap(k, pr);
        f.swap(k, pr);
        for row in m.iter_mut() {
            row.swap(k, pc);
        }
        columns.swap(k, pc);
        for r in k + 1..N {
            let factor = m[r][k] / m[k][k];
            for c in k..N {
                m[r][c] -= factor * m[k][c];
            }
            f[r] -= factor * f[k];
        }
    }
    let mut x = [0.0; N];
    for k in (0..N).rev() {
        let mut s = f[k];
        for c in k + 1..N {
            s -= m[k][c] * x[c];
        }
        x[k] = s / m[k][k];
    }
    for (k, &c) in columns.iter().enumerate() {
        f[c] = x[k];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_solvers_solve_the_torque_converters_mass_matrix() {
        let m = [
            [0.106, 0.0, 0.0, 0.252],
            [0.0, 0.89, 0.0, 0.84],
            [0.0, 0.0, 0.05, 0.84],
            [0.252, 0.84, 0.84, 67200.0],
        ];
        let x = [3.0, -2.0, 0.5, 0.01];
        let mut f = [0.0; 4];
        for i in 0..4 {
            f[i] = (0..4).map(|j| m[i][j] * x[j]).sum();
        }
        for solve in [cholesky_solve::<4>, lu_solve::<4>] {
            let (mut a, mut b) = (m, f);
            assert!(solve(&mut a, &mut b).is_ok());
            for i in 0..4 {
                assert!((b[i] - x[i]).abs() <= 1e-13 * x[i].abs(), "{b:?}");
            }
        }
        let mut singular = [[1.0, 2.0], [2.0, 4.0]];
        assert!(lu_solve(&mut singular, &mut [1.0, 1.0]).is_err());
        let mut indefinite = [[1.0, 2.0], [2.0, 1.0]];
        assert!(cholesky_solve(&mut indefinite, &mut [1.0, 1.0]).is_err());
    }
}
