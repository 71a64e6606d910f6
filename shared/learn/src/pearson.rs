//! Pearson's correlation coefficient, the paper's figure of merit (predictions against truth on
//! the test set).

use crate::LearnError;

/// Pearson's r of paired values: Σ(a−ā)(b−b̄) / √(Σ(a−ā)² Σ(b−b̄)²), with the deviations
/// normalised before the product (as scipy.stats.pearsonr does) so large values cannot overflow.
/// At least three pairs: through two points every line fits, so r = ±1 says nothing and is
/// refused rather than reported.
pub fn pearson(a: &[f64], b: &[f64]) -> Result<f64, LearnError> {
    if a.len() != b.len() {
        return Err(LearnError::ShapeMismatch {
            what: "pearson: second vector length",
            expected: a.len(),
            found: b.len(),
        });
    }
    if a.len() < 3 {
        return Err(LearnError::TooFewRows { what: "pearson", rows: a.len(), needed: 3 });
    }
    check_finite("pearson: first vector", a)?;
    check_finite("pearson: second vector", b)?;
    let da =
        normalised_deviations(a).ok_or(LearnError::ConstantValues { what: "pearson: first vector", column: None })?;
    let db =
        normalised_deviations(b).ok_or(LearnError::ConstantValues { what: "pearson: second vector", column: None })?;
    let r: f64 = da.iter().zip(&db).map(|(x, y)| x * y).sum();
    Ok(r.clamp(-1.0, 1.0))
}

fn check_finite(what: &'static str, values: &[f64]) -> Result<(), LearnError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(row) => Err(LearnError::NonFinite { what, row, column: 0 }),
        None => Ok(()),
    }
}

/// (v − v̄)/‖v − v̄‖, or None when every value equals the mean.
fn normalised_deviations(values: &[f64]) -> Option<Vec<f64>> {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let deviations: Vec<f64> = values.iter().map(|v| v - mean).collect();
    let norm = deviations.iter().map(|d| d * d).sum::<f64>().sqrt();
    if norm == 0.0 || !norm.is_finite() {
        return None;
    }
    Some(deviations.into_iter().map(|d| d / norm).collect())
}
