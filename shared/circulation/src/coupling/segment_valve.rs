//! A valve from the outlet of one segment into a node joining one or more segment inlets: the
//! aortic valve from the lvot into the aortic root and the coronary ostia, the pulmonary valve
//! from the rvot into the main pulmonary artery. The valve's flow q is the prescribed outflow of
//! the upstream segment ("For the outlet of the ventricular outflow tracks, we specify the
//! outflow condition") and the inflow of the node behind it, which shares it among its segments
//! like a junction (mass and total pressure). The static pressures on both sides — upstream end
//! and the first downstream end — drive the valve's own dynamics.
//! Ends: [upstream outlet, downstream inlets…].

use super::junction::Junction;
use super::{
    newton_on_wave_speed, Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals, WarmStart,
};
use crate::lumped_models::{ValveSpec, ValveState};
use crate::multistep::StepWeights;

pub(crate) struct SegmentValve {
    spec: ValveSpec,
    state: ValveState,
    density: f64,
    pressure_difference: f64,
    last_upstream_wave_speed: WarmStart,
    node: Junction,
    diagnostics: CouplingDiagnostics,
}

impl SegmentValve {
    pub fn new(spec: ValveSpec, density: f64, downstream_ends: usize) -> Self {
        SegmentValve {
            spec,
            state: ValveState::CLOSED,
            density,
            pressure_difference: 0.0,
            last_upstream_wave_speed: WarmStart::default(),
            node: Junction::new(downstream_ends),
            diagnostics: CouplingDiagnostics::default(),
        }
    }
}

impl Coupling for SegmentValve {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        _signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        let q = self.state.flow_m3_s;
        let upstream = &ends[0];
        let law = upstream.law;
        let reference = *law.reference();
        let guess = self.last_upstream_wave_speed.guess().unwrap_or(reference.wave_speed_m_s);
        let (c, iterations) = newton_on_wave_speed(guess, reference.area_m2 * reference.wave_speed_m_s, |c| {
            let area = law.area_at_wave_speed(c);
            let v = upstream.outgoing - law.characteristic_integral_at_wave_speed(c);
            (area * v - q, law.four_over_b() * area / c * (v - c))
        })
        .map_err(|failure| {
            // No state of the upstream outlet carries q when q exceeds its sonic outflow: the
            // valve's inertia draws more than the tract delivers (seen with a ventricle's source
            // resistance near 0, whose outflow tract then rings against the valve; docs/model.md).
            let largest = upstream.largest_outflow();
            if q > largest {
                CouplingFailure {
                    iterations: failure.iterations,
                    residual: q - largest,
                    reason: "the valve's flow exceeds the largest outflow the upstream segment's outlet can \
                             deliver (its sonic state): the segment chokes; the residual is the excess, m³/s",
                }
            } else {
                failure
            }
        })?;
        self.last_upstream_wave_speed.record(c);
        self.diagnostics.newton_iterations += iterations as u64;
        states[0] = EndState::at_wave_speed(upstream, c);
        self.node.solve_with_source(&ends[1..], &mut states[1..], q)?;
        let downstream = &states[1];
        let p_out = ends[1].law.pressure(downstream.area);
        self.pressure_difference = law.pressure_at_wave_speed(c) - p_out;
        self.diagnostics.solves += 1;
        Ok(())
    }

    fn advance(&mut self, weights: &StepWeights, _states: &[EndState]) {
        // The valve's own scheme (`lumped_models/valve.rs`), on the coupling's step weights.
        self.state.advance(&self.spec, self.density, self.pressure_difference, weights);
    }

    fn is_boundary(&self) -> bool {
        false
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }

    fn lumped_values(&self, out: &mut Vec<(&'static str, f64)>) {
        out.push(("flow_m3_s", self.state.flow_m3_s));
        out.push(("opening", self.state.opening));
        out.push(("pressure_difference_pa", self.pressure_difference));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DENSITY: f64 = 1060.0;

    fn end(area0: f64, wave_speed0: f64, outgoing: f64) -> EndTrace {
        crate::coupling::test_end(area0, wave_speed0, 10_665.0, outgoing)
    }

    fn aortic() -> ValveSpec {
        ValveSpec {
            max_area_m2: 6.5e-4,
            min_area_m2: 0.0,
            effective_length_m: 0.015,
            opening_rate_per_pa_s: 0.12,
            closing_rate_per_pa_s: 0.12,
        }
    }

    /// The lvot's outlet of point 6's baseline subject with the left ventricle's K_s at 0, where
    /// the run failed (t = 7.5068 s, fast-train): the outgoing characteristic ω ≈ −2.39 m/s, the
    /// valve carrying 623 mL/s; and the aortic root and both coronary ostia at rest behind it.
    fn choked_lvot() -> [EndTrace; 4] {
        [
            end(6.941921523367765e-4, 4.6038310831953035, -2.394970254408314),
            end(9.3e-4, 4.6, -0.3),
            end(1.2e-5, 7.0, -0.05),
            end(1.0e-5, 7.0, -0.05),
        ]
    }

    #[test]
    fn the_largest_outflow_is_the_sonic_state_and_no_other_state_carries_more() {
        let trace = choked_lvot()[0];
        let largest = trace.largest_outflow();
        let sonic = trace.sonic_wave_speed().unwrap();
        let state = EndState::at_wave_speed(&trace, sonic);
        assert!((state.outward_velocity - sonic).abs() < 1e-12 * sonic, "v = c at the sonic state");
        assert!((state.outflow() - largest).abs() <= 1e-15, "{} against {largest}", state.outflow());
        let reference = trace.law.reference().wave_speed_m_s;
        for k in 1..2000 {
            let c = reference * 3.0 * k as f64 / 2000.0;
            let flow = EndState::at_wave_speed(&trace, c).outflow();
            assert!(flow <= largest * (1.0 + 1e-12), "c {c}: {flow} above the sonic {largest}");
        }
        // An outgoing characteristic so negative that even c → 0 gives inflow allows no outflow.
        let starved = end(6.9e-4, 4.6, -30.0);
        assert_eq!(starved.sonic_wave_speed(), None);
        assert_eq!(starved.largest_outflow(), 0.0);
    }

    #[test]
    fn a_valve_flow_above_the_tracts_sonic_outflow_fails_naming_the_choke_and_the_excess() {
        let ends = choked_lvot();
        let largest = ends[0].largest_outflow();
        assert!(largest < 6.23e-4, "the recorded case chokes: {largest}");
        let mut valve = SegmentValve::new(aortic(), DENSITY, 3);
        valve.state = ValveState::new(6.2319e-4, 0.85);
        let mut states = [EndState::default(); 4];
        let failure = valve.solve(7.5068, &ends, &mut states, &mut Signals::default()).unwrap_err();
        assert!(failure.reason.contains("chokes"), "{}", failure.reason);
        assert!((failure.residual - (6.2319e-4 - largest)).abs() < 1e-15, "{} m³/s", failure.residual);

        // Just below the sonic outflow the same tract carries it, subsonic.
        let mut valve = SegmentValve::new(aortic(), DENSITY, 3);
        valve.state = ValveState::new(0.98 * largest, 0.85);
        valve.solve(7.5068, &ends, &mut states, &mut Signals::default()).unwrap();
        assert!((states[0].outflow() - 0.98 * largest).abs() < 1e-12 * largest);
        let sonic = ends[0].sonic_wave_speed().unwrap();
        assert!(states[0].outward_velocity < sonic, "subsonic: {} m/s", states[0].outward_velocity);
    }
}
