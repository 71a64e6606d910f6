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

    /// The scaled difference (a_m − b_m)/ℓ_m of two rows in column m. The difference is taken
    /// before scaling: a length scale driven towards 0 overflows a scaled input to ±∞, and two of
    /// those would differ by ∞ − ∞; a scaled difference only overflows to ±∞ (distant rows, where
    /// the covariance is 0), and equal values stay 0 (duplicated rows, where it is σ_f²).
    pub(crate) fn scaled_difference(&self, a: &[f64], b: &[f64], m: usize) -> f64 {
        let difference = a[m] - b[m];
        if difference == 0.0 {
            0.0
        } else {
            difference * self.inverse_length_scales[m]
        }
    }

    /// The scaled distance r of two rows: r² = Σ_m (a_m − b_m)²/ℓ_m².
    pub(crate) fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..a.len()).map(|m| self.scaled_difference(a, b, m).powi(2)).sum::<f64>().sqrt()
    }

    /// k as a function of the scaled distance r. Beyond the range of e^{−√3 r} the covariance is
    /// its limit, 0: a length scale driven towards 0 (a bootstrap resample's duplicated rows can
    /// make that the likelihood's optimum) puts distant rows at r = ∞, where (1 + s)·e^{−s} would
    /// read ∞ · 0.
    pub(crate) fn covariance_at(&self, r: f64) -> f64 {
        self.covariance_with_decay(r, decay(r))
    }

    /// k at r from its already computed factor e^{−√3 r} (0 where that underflows).
    pub(crate) fn covariance_with_decay(&self, r: f64, decay: f64) -> f64 {
        if decay == 0.0 {
            return 0.0;
        }
        self.signal_variance * (1.0 + SQRT_3 * r) * decay
    }

    /// The full n×n covariance of the rows of `x` plus `noise_variance` on the diagonal.
    pub(crate) fn training_covariance(&self, x: &Inputs, noise_variance: f64) -> Mat<f64> {
        let (n, d, values) = (x.rows(), x.columns(), x.values());
        let mut v = Mat::<f64>::zeros(n, n);
        for j in 0..n {
            let zj = &values[j * d..(j + 1) * d];
            v[(j, j)] = self.signal_variance + noise_variance;
            for i in j + 1..n {
                let k = self.covariance_at(self.distance(&values[i * d..(i + 1) * d], zj));
                v[(i, j)] = k;
                v[(j, i)] = k;
            }
        }
        v
    }

    /// The m×n cross-covariance k(x_new, x_train).
    pub(crate) fn cross_covariance(&self, new: &Inputs, train: &Inputs) -> Mat<f64> {
        let d = new.columns();
        let (new, train_values) = (new.values(), train.values());
        Mat::from_fn(new.len() / d, train.rows(), |i, j| {
            self.covariance_at(self.distance(&new[i * d..(i + 1) * d], &train_values[j * d..(j + 1) * d]))
        })
    }
}

/// e^{−√3 r}, the factor shared by the kernel's derivatives.
pub(crate) fn decay(r: f64) -> f64 {
    (-SQRT_3 * r).exp()
}

/// The basis matrix H (rows × (1 + d)): a column of ones, then the inputs.
pub(crate) fn linear_basis(x: &Inputs) -> Mat<f64> {
    Mat::from_fn(x.rows(), x.columns() + 1, |i, j| if j == 0 { 1.0 } else { x.row(i)[j - 1] })
}
