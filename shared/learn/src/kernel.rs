//! The ARD Matérn 3/2 covariance (fitrgp's `ardmatern32`): k(z, z') = σ_f²(1 + √3 r) e^{−√3 r}
//! with one Euclidean distance r² = Σ_m (z_m − z'_m)²/ℓ_m² (not a product of 1-D Matérns), and the
//! linear basis h(z) = [1, z].

use crate::Inputs;
use faer::Mat;

const SQRT_3: f64 = 1.732_050_807_568_877_2;

/// The kernel at given length scales ℓ and signal standard deviation σ_f.
#[derive(Clone, Debug)]
pub(crate) struct MaternArd {
    inverse_length_scales: Vec<f64>,
    signal_variance: f64,
}

impl MaternArd {
    pub(crate) fn new(length_scales: &[f64], signal_sd: f64) -> MaternArd {
        MaternArd {
            inverse_length_scales: length_scales.iter().map(|l| 1.0 / l).collect(),
            signal_variance: signal_sd * signal_sd,
        }
    }

    pub(crate) fn signal_variance(&self) -> f64 {
        self.signal_variance
    }

    /// The inputs divided column by column by ℓ, row-major: distances are then plain Euclidean.
    pub(crate) fn scale(&self, x: &Inputs) -> Vec<f64> {
        let d = x.columns();
        x.values().iter().enumerate().map(|(k, v)| v * self.inverse_length_scales[k % d]).collect()
    }

    /// k as a function of the scaled distance r.
    pub(crate) fn covariance_at(&self, r: f64) -> f64 {
        let s = SQRT_3 * r;
        self.signal_variance * (1.0 + s) * (-s).exp()
    }

    /// The full n×n covariance of the rows of `x` plus `noise_variance` on the diagonal.
    pub(crate) fn training_covariance(&self, x: &Inputs, noise_variance: f64) -> Mat<f64> {
        let scaled = self.scale(x);
        let (n, d) = (x.rows(), x.columns());
        let mut v = Mat::<f64>::zeros(n, n);
        for j in 0..n {
            let zj = &scaled[j * d..(j + 1) * d];
            v[(j, j)] = self.signal_variance + noise_variance;
            for i in j + 1..n {
                let k = self.covariance_at(distance(&scaled[i * d..(i + 1) * d], zj));
                v[(i, j)] = k;
                v[(j, i)] = k;
            }
        }
        v
    }

    /// The m×n cross-covariance k(x_new, x_train) from already scaled rows.
    pub(crate) fn cross_covariance(&self, scaled_new: &[f64], scaled_train: &[f64], d: usize) -> Mat<f64> {
        let (m, n) = (scaled_new.len() / d, scaled_train.len() / d);
        Mat::from_fn(m, n, |i, j| {
            self.covariance_at(distance(&scaled_new[i * d..(i + 1) * d], &scaled_train[j * d..(j + 1) * d]))
        })
    }
}

/// Euclidean distance of two scaled rows.
pub(crate) fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt()
}

/// e^{−√3 r}, the factor shared by the kernel's derivatives.
pub(crate) fn decay(r: f64) -> f64 {
    (-SQRT_3 * r).exp()
}

/// The basis matrix H (rows × (1 + d)): a column of ones, then the inputs.
pub(crate) fn linear_basis(x: &Inputs) -> Mat<f64> {
    Mat::from_fn(x.rows(), x.columns() + 1, |i, j| if j == 0 { 1.0 } else { x.row(i)[j - 1] })
}
