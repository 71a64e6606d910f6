//! The time-varying free-wall elastance of a heart chamber, `eq:Efw`:
//!
//!   E_fw(t) = k · (g1/(1 + g1)) · (1/(1 + g2)) + E_min,  g_i = ((t − t_onset)/τ_i)^(m_i),
//!
//! with k chosen per beat so that max E_fw = E_max (the two-Hill function of Mynard et al.
//! 2012). Every beat has its own onset, duration, E_max and τ1, τ2 (the paper's section 3 varies
//! them beat by beat). Elastances in Pa/m³, times in s.

/// The shape constants of one chamber's activation: slopes m1, m2 and τ1, τ2 as fractions of
/// the beat's duration, and the onset relative to the ventricular onset, as a fraction of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActivationShape {
    pub m1: f64,
    pub m2: f64,
    pub tau1_fraction: f64,
    pub tau2_fraction: f64,
    /// Onset = ventricular onset + this × duration (−0.15 for the atria: they contract first).
    pub onset_fraction: f64,
}

impl ActivationShape {
    /// Ventricles: m1 = 1.32, m2 = 27.4, τ1 = 0.269 T, τ2 = 0.452 T (Mynard 2012 / MS2015 values
    /// that agree across public implementations; see docs/model.md).
    pub const VENTRICLE: ActivationShape =
        ActivationShape { m1: 1.32, m2: 27.4, tau1_fraction: 0.269, tau2_fraction: 0.452, onset_fraction: 0.0 };
    /// Atria: m1 = 1.32, m2 = 13.1, τ1 = 0.110 T, τ2 = 0.180 T, onset 0.15 T before the ventricles.
    pub const ATRIUM: ActivationShape =
        ActivationShape { m1: 1.32, m2: 13.1, tau1_fraction: 0.110, tau2_fraction: 0.180, onset_fraction: -0.15 };
}

/// One beat of one chamber.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChamberBeat {
    pub onset_s: f64,
    pub tau1_s: f64,
    pub tau2_s: f64,
    /// k of `eq:Efw`: (E_max − E_min) / max of the unscaled two-Hill function.
    pub scale_pa_m3: f64,
}

/// A chamber's free-wall elastance over a whole run: its beats in time order.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeWallElastance {
    shape: ActivationShape,
    minimum_pa_m3: f64,
    beats: Vec<ChamberBeat>,
}

/// The unscaled two-Hill function h(t) = (g1/(1+g1))·(1/(1+g2)) at time t after onset.
pub fn two_hill(t: f64, tau1: f64, tau2: f64, m1: f64, m2: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    let g1 = (t / tau1).powf(m1);
    let g2 = (t / tau2).powf(m2);
    g1 / (1.0 + g1) / (1.0 + g2)
}

/// The maximum of h over t > 0: h rises then falls once, so a dense scan brackets the peak and
/// golden-section search refines it to round-off.
pub fn two_hill_maximum(tau1: f64, tau2: f64, m1: f64, m2: f64) -> f64 {
    let h = |t: f64| two_hill(t, tau1, tau2, m1, m2);
    let end = 3.0 * tau2.max(tau1);
    let samples = 400;
    let step = end / samples as f64;
    let best = (1..samples).max_by(|&a, &b| h(a as f64 * step).total_cmp(&h(b as f64 * step))).unwrap_or(1);
    let (mut lo, mut hi) = ((best - 1) as f64 * step, (best + 1) as f64 * step);
    let ratio = 0.5 * (5.0f64.sqrt() - 1.0);
    for _ in 0..200 {
        let a = hi - ratio * (hi - lo);
        let b = lo + ratio * (hi - lo);
        if h(a) < h(b) {
            lo = a;
        } else {
            hi = b;
        }
        if hi - lo < 1e-15 * end {
            break;
        }
    }
    h(0.5 * (lo + hi))
}

impl FreeWallElastance {
    /// Beats from (ventricular onset, duration, E_max, τ scale c) for each beat.
    pub fn new(shape: ActivationShape, minimum_pa_m3: f64, beats: &[(f64, f64, f64, f64)]) -> Self {
        let beats = beats
            .iter()
            .map(|&(ventricular_onset, duration, maximum, tau_scale)| {
                let tau1 = shape.tau1_fraction * duration * tau_scale;
                let tau2 = shape.tau2_fraction * duration * tau_scale;
                let peak = two_hill_maximum(tau1, tau2, shape.m1, shape.m2);
                ChamberBeat {
                    onset_s: ventricular_onset + shape.onset_fraction * duration,
                    tau1_s: tau1,
                    tau2_s: tau2,
                    scale_pa_m3: (maximum - minimum_pa_m3) / peak,
                }
            })
            .collect();
        FreeWallElastance { shape, minimum_pa_m3, beats }
    }

    /// E_fw(t): the beat whose onset last passed, evaluated at the time since that onset; before
    /// the first onset, E_min.
    pub fn at(&self, t: f64) -> f64 {
        let index = self.beats.partition_point(|b| b.onset_s <= t);
        if index == 0 {
            return self.minimum_pa_m3;
        }
        let beat = &self.beats[index - 1];
        let h = two_hill(t - beat.onset_s, beat.tau1_s, beat.tau2_s, self.shape.m1, self.shape.m2);
        beat.scale_pa_m3 * h + self.minimum_pa_m3
    }

    pub fn beats(&self) -> &[ChamberBeat] {
        &self.beats
    }

    pub fn minimum_pa_m3(&self) -> f64 {
        self.minimum_pa_m3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_beat_peaks_at_its_own_maximum() {
        let beats = [(0.0, 0.8, 2.5e8, 1.0), (0.8, 0.9, 3.0e8, 1.01), (1.7, 0.7, 2.0e8, 0.99)];
        let e = FreeWallElastance::new(ActivationShape::VENTRICLE, 6.0e6, &beats);
        for (k, &(onset, duration, maximum, _)) in beats.iter().enumerate() {
            let peak = (0..20_000).map(|i| e.at(onset + duration * i as f64 / 20_000.0)).fold(0.0, f64::max);
            assert!((peak - maximum).abs() < 1e-6 * maximum, "beat {k}: {peak} vs {maximum}");
        }
        assert_eq!(e.at(-0.1), 6.0e6);
        // Relaxed by the end of each beat.
        assert!((e.at(0.8 - 1e-9) - 6.0e6) < 0.01 * 2.5e8);
    }

    #[test]
    fn atria_contract_before_the_ventricles() {
        let e = FreeWallElastance::new(ActivationShape::ATRIUM, 1.0e7, &[(0.2, 0.8, 3.0e7, 1.0)]);
        assert!((e.beats()[0].onset_s - (0.2 - 0.12)).abs() < 1e-15);
        assert!(e.at(0.15) > 1.0e7);
    }
}
