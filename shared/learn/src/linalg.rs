//! The few dense operations the Gaussian process needs, each one call into faer with an explicit
//! parallelism (never faer's global setting, which other fits in the same process share).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::linalg::triangular_solve;
use faer::{Mat, Par};

/// The lower Cholesky factor L (LLᵀ = matrix) with its upper triangle zeroed, or the pivot where
/// the matrix stopped being numerically positive definite.
pub(crate) fn cholesky_lower(mut matrix: Mat<f64>, par: Par) -> Result<Mat<f64>, usize> {
    let n = matrix.nrows();
    let mut buffer = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()));
    let outcome = llt::factor::cholesky_in_place(
        matrix.as_mut(),
        Default::default(),
        par,
        MemStack::new(&mut buffer),
        Default::default(),
    );
    match outcome {
        Ok(_) => {
            for j in 1..n {
                for i in 0..j {
                    matrix[(i, j)] = 0.0;
                }
            }
            Ok(matrix)
        }
        Err(llt::factor::LltError::NonPositivePivot { index }) => Err(index),
    }
}

/// L⁻¹ B in place of B.
pub(crate) fn solve_lower(factor: &Mat<f64>, rhs: &mut Mat<f64>, par: Par) {
    triangular_solve::solve_lower_triangular_in_place(factor.as_ref(), rhs.as_mut(), par);
}

/// L⁻ᵀ B in place of B.
pub(crate) fn solve_lower_transpose(factor: &Mat<f64>, rhs: &mut Mat<f64>, par: Par) {
    triangular_solve::solve_upper_triangular_in_place(factor.transpose(), rhs.as_mut(), par);
}

/// (LLᵀ)⁻¹, both triangles filled.
pub(crate) fn inverse_from_factor(factor: &Mat<f64>, par: Par) -> Mat<f64> {
    let n = factor.nrows();
    let mut inverse = Mat::<f64>::zeros(n, n);
    let mut buffer = MemBuffer::new(llt::inverse::inverse_scratch::<f64>(n, par));
    llt::inverse::inverse(inverse.as_mut(), factor.as_ref(), par, MemStack::new(&mut buffer));
    for j in 1..n {
        for i in 0..j {
            inverse[(i, j)] = inverse[(j, i)];
        }
    }
    inverse
}

/// A column vector as an n×1 matrix.
pub(crate) fn column(values: &[f64]) -> Mat<f64> {
    Mat::from_fn(values.len(), 1, |i, _| values[i])
}

/// A·B (or Aᵀ·B with `transpose_left`) at the given parallelism.
pub(crate) fn product(left: &Mat<f64>, transpose_left: bool, right: &Mat<f64>, par: Par) -> Mat<f64> {
    let lhs = if transpose_left { left.transpose() } else { left.as_ref() };
    let mut out = Mat::<f64>::zeros(lhs.nrows(), right.ncols());
    faer::linalg::matmul::matmul(out.as_mut(), faer::Accum::Replace, lhs, right.as_ref(), 1.0, par);
    out
}
