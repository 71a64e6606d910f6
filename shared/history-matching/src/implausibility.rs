//! Implausibility: how far an emulated output lies from its target band, in standard deviations
//! of everything that separates the emulator's mean from what the model would give at the paper's
//! scale.

/// The conventional cut-off (Pukelsheim's three-sigma rule, which holds for any unimodal
/// distribution at 95 %): a point whose largest implausibility is above it is ruled out.
pub const NON_IMPLAUSIBLE: f64 = 3.0;

/// The band an output must lie in, and the uncertainties beside the emulator's.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    pub output: String,
    /// Either end may be infinite (a one-sided band).
    pub low: f64,
    pub high: f64,
    /// The stated model discrepancy (a standard deviation, in the output's unit): what the
    /// emulated model may differ from the modelled one by beyond the band itself.
    pub discrepancy_sd: f64,
    /// For an output that is a percentage of a sample of subjects: the sample's size. Its
    /// binomial variance, 100² p(1 − p)/n, separates the sample's share from the population's.
    pub subjects: Option<u64>,
}

impl Target {
    /// The binomial variance of a percentage `mean` of the target's subjects (0 for other outputs);
    /// p is kept half a subject from 0 and 1, so a share of none still has a variance.
    pub fn binomial_variance(&self, mean: f64) -> f64 {
        match self.subjects {
            Some(n) if n > 0 => {
                let n = n as f64;
                let p = (mean / 100.0).clamp(0.5 / n, 1.0 - 0.5 / n);
                1e4 * p * (1.0 - p) / n
            }
            _ => 0.0,
        }
    }

    /// The distance of `value` from the band (0 inside it).
    pub fn distance(&self, value: f64) -> f64 {
        if value < self.low {
            self.low - value
        } else if value > self.high {
            value - self.high
        } else {
            0.0
        }
    }
}

/// The implausibility of an emulated value (mean and sd) against its target: the distance from
/// the band over √(emulator variance + binomial variance + discrepancy variance).
pub fn implausibility(target: &Target, mean: f64, emulator_sd: f64) -> f64 {
    let variance = emulator_sd.powi(2) + target.binomial_variance(mean) + target.discrepancy_sd.powi(2);
    target.distance(mean) / variance.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn accepted() -> Target {
        Target { output: "accepted".into(), low: 47.0, high: 57.0, discrepancy_sd: 1.0, subjects: Some(200) }
    }

    #[test]
    fn inside_the_band_nothing_is_implausible_and_outside_it_grows_with_the_distance() {
        let t = accepted();
        assert_eq!(implausibility(&t, 50.0, 5.0), 0.0);
        // 40 % of 200: binomial variance 100² · 0.4 · 0.6 / 200 = 12; with sd 2 and discrepancy 1,
        // the distance 7 over √17.
        let i = implausibility(&t, 40.0, 2.0);
        assert!((i - 7.0 / 17f64.sqrt()).abs() < 1e-12, "{i}");
        assert!(implausibility(&t, 30.0, 2.0) > i);
        assert!(implausibility(&t, 60.0, 2.0) > 0.0);
    }

    #[test]
    fn a_one_sided_band_and_a_share_of_none_keep_a_variance() {
        let sbp = Target {
            output: "sbp".into(),
            low: f64::NEG_INFINITY,
            high: 1.0,
            discrepancy_sd: 0.3,
            subjects: Some(200),
        };
        assert_eq!(implausibility(&sbp, 0.0, 0.1), 0.0);
        assert!(sbp.binomial_variance(0.0) > 0.0);
        let drop =
            Target { output: "drop".into(), low: f64::NEG_INFINITY, high: 5.0, discrepancy_sd: 1.0, subjects: None };
        assert_eq!(drop.binomial_variance(20.0), 0.0);
        assert!((implausibility(&drop, 20.0, 0.0) - 15.0).abs() < 1e-12);
    }
}
