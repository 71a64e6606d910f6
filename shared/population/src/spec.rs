//! The population's distributions: every parameter of the paper's section 3 ("Virtual
//! database": "Vascular networks", "Heart functions and valve model parameter", "Vascular
//! beds") with the paper's value as its default, and [`PopulationSpec::problems`], which checks
//! an override before any draw.
//!
//! Notation as the paper's: 𝒩(μ, X %) is the normal with mean μ and standard deviation
//! X/100·μ ([`RelativeNormal`]); 𝒰(a, b) the uniform on [a, b) ([`Uniform`]). Multipliers are
//! dimensionless; the heart rate is per minute (as the paper states it) and σ of the beat
//! durations in seconds.

/// 𝒩(mean, percent %): standard deviation percent/100 · mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelativeNormal {
    pub mean: f64,
    pub percent: f64,
}

impl RelativeNormal {
    /// A multiplier 𝒩(1, percent %).
    pub const fn multiplier(percent: f64) -> RelativeNormal {
        RelativeNormal { mean: 1.0, percent }
    }

    pub fn sd(&self) -> f64 {
        self.percent / 100.0 * self.mean
    }

    fn problems(&self, name: &str) -> Vec<String> {
        let mut problems = Vec::new();
        if !(self.mean.is_finite() && self.mean > 0.0) {
            problems.push(format!("{name}: the mean must be positive and finite, got {}", self.mean));
        }
        if !(self.percent.is_finite() && self.percent >= 0.0) {
            problems.push(format!("{name}: the relative SD must be non-negative and finite, got {} %", self.percent));
        }
        problems
    }
}

/// 𝒰(low, high).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniform {
    pub low: f64,
    pub high: f64,
}

impl Uniform {
    pub fn mean(&self) -> f64 {
        0.5 * (self.low + self.high)
    }

    /// `positive`: the low end must be above 0 (else at least 0).
    fn problems(&self, name: &str, positive: bool) -> Vec<String> {
        let low_ok = if positive { self.low > 0.0 } else { self.low >= 0.0 };
        if self.low.is_finite() && self.high.is_finite() && self.low <= self.high && low_ok {
            Vec::new()
        } else {
            let bound = if positive { "0 < low" } else { "0 ≤ low" };
            vec![format!("{name}: need {bound} ≤ high, both finite, got [{}, {})", self.low, self.high)]
        }
    }
}

/// Every distribution of the virtual population. [`Default`] is the paper's.
#[derive(Clone, Debug, PartialEq)]
pub struct PopulationSpec {
    // Vascular networks: L = L̄ a b_ℓ.
    /// a, common to every segment of a subject ("the height of the subject"): 𝒩(1, 10 %).
    pub length_common: RelativeNormal,
    /// b_ℓ, one per segment: 𝒩(1, 2 %).
    pub length_segment: RelativeNormal,
    /// The radius (D0 ∝ √A0) multiplier common to the aorta (`VesselKind::Aorta`): 𝒩(1, 20 %).
    pub aortic_diameter_common: RelativeNormal,
    /// The radius multiplier common to every other segment: 𝒩(1, 10 %).
    pub diameter_common: RelativeNormal,
    /// The per-segment radius multiplier: 𝒩(1, 2 %).
    pub diameter_segment: RelativeNormal,
    /// α of k1, k3 ∝ (αβ)² (aorta) and α² (other systemic arteries): 𝒩(1, 25 %).
    pub arterial_stiffness: RelativeNormal,
    /// β, the aorta's extra stiffening: 𝒰(1, 2.5).
    pub aortic_stiffening: Uniform,
    /// γ of k1, k3 ∝ γ² in every other vessel: 𝒩(1, 10 %).
    pub other_stiffness: RelativeNormal,
    /// The subject's multiplier of k2 ("the slope k2 is also varied with 5 % variation"):
    /// 𝒩(1, 5 %), one per subject for every segment — MS2015's k2 is one constant
    /// (−900 m⁻¹) for all vessels, and the paper names it beside the subject-level α, β, γ;
    /// the per-segment spread is the separate 1 % on c0.
    pub k2: RelativeNormal,
    /// Per-segment multiplier of c0 ("additional 1 % variation … to the local PWV"): 𝒩(1, 1 %).
    pub wave_speed_segment: RelativeNormal,

    // Heart.
    /// HR (per minute): 𝒩(75, 35 %), redrawn while below `minimum_heart_rate_per_min`.
    pub heart_rate_per_min: RelativeNormal,
    pub minimum_heart_rate_per_min: f64,
    /// σ of the beat durations, in seconds: 𝒩(0.07 s, 2 %). Seconds because the paper gives σ²
    /// as the variance of T_c (in s) and writes every relative spread as a percentage; 70 ms
    /// is a normal short-term SDNN (5-minute resting records: about 30–90 ms), whereas read as
    /// a coefficient of variation it would be 56 ms at 75/min. Note that at high HR the same
    /// 70 ms is a larger fraction of the beat (17 % at 150/min).
    pub beat_duration_sd_s: RelativeNormal,
    /// Beats per subject (the paper simulates 11 and analyses the last).
    pub beats: usize,
    /// P (percent): the beat-to-beat relative SD of E_max, 𝒰(0, 15) per subject.
    pub contractility_percent: Uniform,
    /// c, the factor on τ1 and τ2 per beat: 𝒩(1, 1 %).
    pub activation_time: RelativeNormal,
    /// A_eff,max, A_eff,min, l_eff, K_vo, K_vc of each valve: 𝒩(1, 10 %) each.
    pub valve: RelativeNormal,

    // Vascular beds.
    /// Compliances: 𝒩(C̄, 5 %), as a multiplier: two per terminal, one on the bed's C_art and
    /// one on its C_ven.
    pub bed_compliance: RelativeNormal,
    /// Reference resistances: 𝒩(1.2 R̄0, 20 %), as a multiplier of R̄0 (mean 1.2) drawn
    /// independently per terminal. R̄0 is the calibrated baseline's resistance ÷ 1.2
    /// ([`crate::sampler::PAPER_RESISTANCE_FACTOR`]): the paper raises MS2015's R̄0 by 1.2 to
    /// reach physiological pressures, and our baseline is already calibrated to them, so the
    /// population's mean bed is the baseline's. Independent draws average out over the 42
    /// systemic beds: their parallel resistance varies by only ≈ 5 % between subjects (mean
    /// ≈ 0.96 × baseline, as E[1/f] ≈ 1 + 0.2²). In a coronary bed the factor is the paper's
    /// R_0,m: it scales the layers' R_m, while R1 and R2 take only their own 10 %.
    pub bed_resistance: RelativeNormal,
    /// Coronary R1, R2, V0,1, V0,2 of every layer: 𝒩(1, 10 %).
    pub coronary_layer: RelativeNormal,
}

impl Default for PopulationSpec {
    fn default() -> Self {
        PopulationSpec {
            length_common: RelativeNormal::multiplier(10.0),
            length_segment: RelativeNormal::multiplier(2.0),
            aortic_diameter_common: RelativeNormal::multiplier(20.0),
            diameter_common: RelativeNormal::multiplier(10.0),
            diameter_segment: RelativeNormal::multiplier(2.0),
            arterial_stiffness: RelativeNormal::multiplier(25.0),
            aortic_stiffening: Uniform { low: 1.0, high: 2.5 },
            other_stiffness: RelativeNormal::multiplier(10.0),
            k2: RelativeNormal::multiplier(5.0),
            wave_speed_segment: RelativeNormal::multiplier(1.0),
            heart_rate_per_min: RelativeNormal { mean: 75.0, percent: 35.0 },
            minimum_heart_rate_per_min: 50.0,
            beat_duration_sd_s: RelativeNormal { mean: 0.07, percent: 2.0 },
            beats: 11,
            contractility_percent: Uniform { low: 0.0, high: 15.0 },
            activation_time: RelativeNormal::multiplier(1.0),
            valve: RelativeNormal::multiplier(10.0),
            bed_compliance: RelativeNormal::multiplier(5.0),
            bed_resistance: RelativeNormal { mean: 1.2, percent: 20.0 },
            coronary_layer: RelativeNormal::multiplier(10.0),
        }
    }
}

/// One field of a [`PopulationSpec`], to read or replace: what [`PopulationSpec::fields_mut`]
/// lists.
#[derive(Debug)]
pub enum FieldMut<'a> {
    Normal(&'a mut RelativeNormal),
    /// A uniform; `positive`: its low end must be above 0 (else at least 0).
    Uniform {
        distribution: &'a mut Uniform,
        positive: bool,
    },
    Number(&'a mut f64),
}

impl PopulationSpec {
    /// Every field that a study may set, by its name: the one list that the checks below and a
    /// study file's `[population]` overrides read, so that a field cannot be checked and not
    /// settable, or the reverse. (`beats` is the study's own field, not the population's.)
    pub fn fields_mut(&mut self) -> Vec<(&'static str, FieldMut<'_>)> {
        use FieldMut::{Normal, Number};
        vec![
            ("length_common", Normal(&mut self.length_common)),
            ("length_segment", Normal(&mut self.length_segment)),
            ("aortic_diameter_common", Normal(&mut self.aortic_diameter_common)),
            ("diameter_common", Normal(&mut self.diameter_common)),
            ("diameter_segment", Normal(&mut self.diameter_segment)),
            ("arterial_stiffness", Normal(&mut self.arterial_stiffness)),
            // β multiplies a stiffness, so it must be positive; P is a percentage.
            ("aortic_stiffening", FieldMut::Uniform { distribution: &mut self.aortic_stiffening, positive: true }),
            ("other_stiffness", Normal(&mut self.other_stiffness)),
            ("k2", Normal(&mut self.k2)),
            ("wave_speed_segment", Normal(&mut self.wave_speed_segment)),
            ("heart_rate_per_min", Normal(&mut self.heart_rate_per_min)),
            ("minimum_heart_rate_per_min", Number(&mut self.minimum_heart_rate_per_min)),
            ("beat_duration_sd_s", Normal(&mut self.beat_duration_sd_s)),
            (
                "contractility_percent",
                FieldMut::Uniform { distribution: &mut self.contractility_percent, positive: false },
            ),
            ("activation_time", Normal(&mut self.activation_time)),
            ("valve", Normal(&mut self.valve)),
            ("bed_compliance", Normal(&mut self.bed_compliance)),
            ("bed_resistance", Normal(&mut self.bed_resistance)),
            ("coronary_layer", Normal(&mut self.coronary_layer)),
        ]
    }

    /// Every problem of the spec, each naming its field; empty when it can be sampled.
    pub fn problems(&self) -> Vec<String> {
        let mut copy = self.clone();
        let mut problems = Vec::new();
        for (name, field) in copy.fields_mut() {
            match field {
                FieldMut::Normal(d) => problems.extend(d.problems(name)),
                FieldMut::Uniform { distribution, positive } => problems.extend(distribution.problems(name, positive)),
                FieldMut::Number(n) => {
                    if !(n.is_finite() && *n >= 0.0) {
                        problems.push(format!("{name} must be non-negative and finite, got {n}"));
                    }
                }
            }
        }
        if self.beats < 2 {
            problems.push(format!("beats: a subject needs at least two beats, got {}", self.beats));
        } else if self.beats > anatomy::MAX_BEATS {
            problems.push(format!("beats: at most {} beats per subject, got {}", anatomy::MAX_BEATS, self.beats));
        }
        problems
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_s_spec_has_no_problems() {
        assert!(PopulationSpec::default().problems().is_empty());
        assert!((PopulationSpec::default().heart_rate_per_min.sd() - 26.25).abs() < 1e-12);
    }

    #[test]
    fn every_bad_override_is_reported_at_once() {
        let spec = PopulationSpec {
            length_common: RelativeNormal { mean: 1.0, percent: -3.0 },
            heart_rate_per_min: RelativeNormal { mean: f64::NAN, percent: 35.0 },
            aortic_stiffening: Uniform { low: 2.5, high: 1.0 },
            contractility_percent: Uniform { low: -1.0, high: 15.0 },
            beats: 1,
            ..PopulationSpec::default()
        };
        let problems = spec.problems();
        assert_eq!(problems.len(), 5, "{problems:#?}");
        for field in ["length_common", "heart_rate_per_min", "aortic_stiffening", "contractility_percent", "beats"] {
            assert!(problems.iter().any(|p| p.starts_with(field)), "{field} missing from {problems:#?}");
        }
        // Bounds read as people write them, not as 300-digit floats.
        assert!(problems.contains(&"aortic_stiffening: need 0 < low ≤ high, both finite, got [2.5, 1)".to_string()));
        assert!(problems.iter().all(|p| p.len() < 120), "{problems:#?}");
    }
}
