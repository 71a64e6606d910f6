//! The valve model of Mynard et al. (2012) used by the paper: Bernoulli resistance and inertance
//! through an effective orifice, `eq:Bernoulli`, whose opening state ξ ∈ [0, 1] follows
//! `eq:dxi`. SI units: areas m², lengths m, rates K in 1/(Pa·s), flows m³/s.
//!
//! Time integration (per step of length Δt, pressure difference Δp of the step):
//! - flow: `eq:valves_update_q` with the Bernoulli term taken semi-implicitly,
//!   q ← (q + Δt Δp/L) / (1 + Δt B |q| / L). The paper's forward Euler is unstable as the
//!   valve closes (B/L ∝ 1/A_eff grows without bound); this form is consistent and stable.
//! - state: `eq:dxi` integrated exactly for the step's Δp, which keeps ξ in [0, 1]:
//!   ξ ← 1 − (1 − ξ) e^(−K_vo Δp Δt) when opening, ξ ← ξ e^(K_vc Δp Δt) when closing.

/// A valve's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValveSpec {
    pub max_area_m2: f64,
    pub min_area_m2: f64,
    pub effective_length_m: f64,
    pub opening_rate_per_pa_s: f64,
    pub closing_rate_per_pa_s: f64,
}

impl ValveSpec {
    /// Everything wrong with the constants.
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.max_area_m2) {
            problems.push(format!("the open area must be positive, got {} m²", self.max_area_m2));
        }
        if !(self.min_area_m2.is_finite() && self.min_area_m2 >= 0.0 && self.min_area_m2 < self.max_area_m2) {
            problems.push(format!("the closed area must be in [0, open area), got {} m²", self.min_area_m2));
        }
        if !positive(self.effective_length_m) {
            problems.push(format!("the effective length must be positive, got {} m", self.effective_length_m));
        }
        if !positive(self.opening_rate_per_pa_s) || !positive(self.closing_rate_per_pa_s) {
            problems.push("the opening and closing rates must be positive".to_string());
        }
        problems
    }
}

/// A valve's state: flow and opening.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValveState {
    pub flow_m3_s: f64,
    pub opening: f64,
}

impl ValveState {
    pub const CLOSED: ValveState = ValveState { flow_m3_s: 0.0, opening: 0.0 };

    /// A_eff = (A_max − A_min) ξ + A_min.
    pub fn effective_area(&self, spec: &ValveSpec) -> f64 {
        (spec.max_area_m2 - spec.min_area_m2) * self.opening + spec.min_area_m2
    }

    /// One step with pressure difference Δp = p_in − p_out.
    pub fn advance(&mut self, spec: &ValveSpec, density: f64, pressure_difference: f64, dt: f64) {
        let area = self.effective_area(spec);
        // Below 10⁻¹² of the open area the valve is shut: the orifice terms would only produce
        // 0/0 as A_eff reaches the subnormal numbers.
        if area > 1e-12 * spec.max_area_m2 {
            // Δt/L = Δt A/(ρ l) and Δt B|q|/L = Δt |q|/(2 l A), written so that nothing
            // overflows as A → 0 (B = ρ/(2A²) would).
            let length = spec.effective_length_m;
            self.flow_m3_s = (self.flow_m3_s + dt * pressure_difference * area / (density * length))
                / (1.0 + dt * self.flow_m3_s.abs() / (2.0 * length * area));
        } else {
            self.flow_m3_s = 0.0;
        }
        self.opening = if pressure_difference >= 0.0 {
            1.0 - (1.0 - self.opening) * (-spec.opening_rate_per_pa_s * pressure_difference * dt).exp()
        } else {
            self.opening * (spec.closing_rate_per_pa_s * pressure_difference * dt).exp()
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn aortic() -> ValveSpec {
        ValveSpec {
            max_area_m2: 5.0e-4,
            min_area_m2: 0.0,
            effective_length_m: 0.015,
            opening_rate_per_pa_s: 0.12,
            closing_rate_per_pa_s: 0.12,
        }
    }

    #[test]
    fn a_steady_pressure_drop_gives_the_bernoulli_flow() {
        // Fully open, Δp = B q²: q = A √(2Δp/ρ).
        let spec = aortic();
        let mut state = ValveState { flow_m3_s: 0.0, opening: 1.0 };
        for _ in 0..200_000 {
            state.advance(&spec, 1060.0, 500.0, 1e-5);
        }
        let expected = 5.0e-4 * (2.0 * 500.0 / 1060.0f64).sqrt();
        assert!((state.flow_m3_s - expected).abs() < 1e-9, "{} vs {expected}", state.flow_m3_s);
        assert!(state.opening > 0.999_999);
    }

    #[test]
    fn a_reversed_pressure_closes_the_valve_and_stops_the_flow() {
        let spec = aortic();
        let mut state = ValveState { flow_m3_s: 3.0e-4, opening: 1.0 };
        for _ in 0..100_000 {
            state.advance(&spec, 1060.0, -1000.0, 1e-5);
            assert!((0.0..=1.0).contains(&state.opening));
            assert!(state.flow_m3_s.is_finite());
        }
        assert!(state.opening < 1e-50);
        assert!(state.flow_m3_s.abs() < 1e-9, "{}", state.flow_m3_s);
    }
}
