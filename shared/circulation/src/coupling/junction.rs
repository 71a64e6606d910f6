//! A junction of any number of segment ends, splitting or merging: conservation of mass
//! Σ_k A_k v_k = 0 and continuity of total pressure p_k + ρv_k²/2 = p_0 + ρv_0²/2, with
//! v_k = ω_k − Ψ_k on each outgoing characteristic (Alastruey et al. 2012, cited by the paper for
//! splitting and merging vessels).
//!
//! Newton on the wave speeds (c_0 … c_{N−1}): for the paper's b = 1 every term is a polynomial
//! in c, so an iteration needs no roots. With m = A v and H = p + ρv²/2,
//! dm/dc = (4/b)(A/c)(v − c) and dH/dc = (4ρ/b)(c − v). The Jacobian is an arrowhead (the mass
//! row and the column of end 0), so each step costs O(N). Warm-started from the previous time
//! step, it usually stops after one step.
//!
//! A junction can choke. When a narrow, collapsing vein drains into a wide one whose outgoing
//! characteristic draws more than the narrow end can deliver at subsonic speed, the narrow end's
//! total pressure has a minimum at the sonic state (v = c, where both dm/dc and dH/dc vanish)
//! that lies above the common total pressure the other ends need: the system has no solution,
//! and Newton circles the fold (found at the superior vena cava's lower inlet of a sampled
//! subject, residual ~10⁻⁵ after 50 iterations). That is the transonic case of the Riemann
//! problem, whose interface state is the sonic one. So when Newton fails, the junction tries each
//! end with outflow as *choked*: held at its sonic state c* (v* = c*, on its own outgoing
//! characteristic), delivering its maximum flow, while the other ends share mass and total
//! pressure among themselves; where one choked end is not enough (two narrow feeders, found at
//! the inferior vena cava's suprahepatic inlet), sets of two and more are tried. A choked solution
//! is accepted only if every choked end's total pressure is at least the others' (a choke loses
//! energy, never gains it). Mass is conserved exactly either way.

use super::{
    Coupling, CouplingDiagnostics, CouplingFailure, EndState, EndTrace, Signals, NEWTON_MAX_ITERATIONS,
    NEWTON_TOLERANCE,
};

/// Per end: m, dm/dc, H, dH/dc.
#[derive(Clone, Copy, Default)]
struct EndResidual {
    mass: f64,
    dmass: f64,
    total_pressure: f64,
    dtotal_pressure: f64,
}

pub(crate) struct Junction {
    wave_speeds: Vec<f64>,
    started: bool,
    /// 1/Σ_k A0_k c0_k and 1/(ρ c0²) of end 0: the residuals' scales.
    inverse_flow_scale: f64,
    inverse_pressure_scale: f64,
    diagnostics: CouplingDiagnostics,
    scratch: Vec<EndResidual>,
    /// The warm start of the current solve, kept for the choked fallback.
    warm_start: Vec<f64>,
    /// The wave speeds before the current Newton step (for halving it).
    before_step: Vec<f64>,
    /// The solution of the solve before the last (the last is `wave_speeds`), once
    /// `solutions ≥ 2`: the warm start is extrapolated linearly from the two.
    previous_wave_speeds: Vec<f64>,
    solutions: u64,
}

impl Junction {
    pub fn new(ends: usize) -> Self {
        Junction {
            wave_speeds: vec![0.0; ends],
            started: false,
            inverse_flow_scale: 0.0,
            inverse_pressure_scale: 0.0,
            diagnostics: CouplingDiagnostics::default(),
            scratch: vec![EndResidual::default(); ends],
            warm_start: vec![0.0; ends],
            before_step: vec![0.0; ends],
            previous_wave_speeds: vec![0.0; ends],
            solutions: 0,
        }
    }

    /// Evaluates every end at the current wave speeds; returns the scaled residual of
    /// Σ m_k + source = 0 (a valve delivering `source` into the node) and of the total pressures
    /// of the ends not in the `choked` set (a bit per end).
    fn evaluate(&mut self, ends: &[EndTrace], density: f64, source: f64, choked: u32) -> f64 {
        for ((slot, end), &c) in self.scratch.iter_mut().zip(ends).zip(&self.wave_speeds) {
            let law = &end.law;
            let area = law.area_at_wave_speed(c);
            let v = end.outgoing - law.characteristic_integral_at_wave_speed(c);
            *slot = EndResidual {
                mass: area * v,
                dmass: law.four_over_b() * area / c * (v - c),
                total_pressure: law.pressure_at_wave_speed(c) + 0.5 * density * v * v,
                dtotal_pressure: law.four_over_b() * density * (c - v),
            };
        }
        let pivot = pivot_end(choked);
        let mut mass = source;
        let mut pressure_mismatch = 0.0f64;
        let h0 = self.scratch[pivot].total_pressure;
        for (k, slot) in self.scratch.iter().enumerate() {
            mass += slot.mass;
            if !is_choked(choked, k) {
                pressure_mismatch = pressure_mismatch.max((slot.total_pressure - h0).abs());
            }
        }
        (mass.abs() * self.inverse_flow_scale).max(pressure_mismatch * self.inverse_pressure_scale)
    }

    /// One Newton step of the arrowhead system over the free ends (the choked ones' flows count
    /// as sources); false if it is singular.
    fn newton_step(&mut self, source: f64, choked: u32) -> bool {
        let pivot = pivot_end(choked);
        let first = self.scratch[pivot];
        let mut mass = source;
        let mut coefficient = first.dmass;
        let mut right_side = 0.0;
        for (k, r) in self.scratch.iter().enumerate() {
            mass += r.mass;
            if k == pivot || is_choked(choked, k) {
                continue;
            }
            coefficient += first.dtotal_pressure * r.dmass / r.dtotal_pressure;
            right_side += r.dmass * (r.total_pressure - first.total_pressure) / r.dtotal_pressure;
        }
        let step0 = (-mass + right_side) / coefficient;
        if !step0.is_finite() {
            return false;
        }
        for (k, (c, r)) in self.wave_speeds.iter_mut().zip(&self.scratch).enumerate() {
            let step = if k == pivot {
                step0
            } else if is_choked(choked, k) {
                continue;
            } else {
                (first.total_pressure - r.total_pressure + first.dtotal_pressure * step0) / r.dtotal_pressure
            };
            // Keep c > 0: at worst halve it (never reached in physiological flows).
            *c = if *c + step > 0.0 { *c + step } else { 0.5 * *c };
        }
        true
    }

    /// Newton from the current wave speeds until converged; the iterations, or why it failed.
    /// A step that does not reduce the residual is halved (up to eight times) before it is
    /// taken: near a choke the full step can throw the iterate far off (residuals of 10⁴¹ were
    /// seen), while converging iterations never trigger it.
    fn iterate(&mut self, ends: &[EndTrace], source: f64, choked: u32) -> Result<usize, CouplingFailure> {
        let density = ends[0].law.density_kg_m3();
        let mut iterations = 0;
        let mut residual = self.evaluate(ends, density, source, choked);
        loop {
            iterations += 1;
            if !residual.is_finite() {
                return Err(CouplingFailure { iterations, residual, reason: "non-finite residual" });
            }
            if residual <= NEWTON_TOLERANCE {
                return Ok(iterations);
            }
            if iterations >= NEWTON_MAX_ITERATIONS {
                return Err(CouplingFailure { iterations, residual, reason: "Newton did not converge" });
            }
            self.before_step.copy_from_slice(&self.wave_speeds);
            if !self.newton_step(source, choked) {
                return Err(CouplingFailure { iterations, residual, reason: "singular Newton step" });
            }
            let mut next = self.evaluate(ends, density, source, choked);
            let mut halvings = 0;
            while !(next < residual) && halvings < 8 {
                for (c, before) in self.wave_speeds.iter_mut().zip(&self.before_step) {
                    *c = 0.5 * (*c + before);
                }
                next = self.evaluate(ends, density, source, choked);
                halvings += 1;
            }
            residual = next;
        }
    }

    /// After Newton failed: the solution with some ends choked at their sonic outflow, from the
    /// solve's warm start. Sets of one choked end are tried first, nearest to sonic first, then
    /// of two, and so on, always leaving one end free. Leaves the wave speeds at the accepted
    /// solution and returns its iterations; `None` if no set gives a consistent one.
    fn solve_choked(&mut self, ends: &[EndTrace], source: f64) -> Option<usize> {
        if ends.len() < 2 || ends.len() > 16 {
            return None;
        }
        // (closeness to sonic at the warm start, end, sonic wave speed) of the ends with outflow.
        let mut candidates: Vec<(f64, usize, f64)> = Vec::new();
        for (k, (end, &c)) in ends.iter().zip(&self.warm_start).enumerate() {
            if let Some(sonic) = end.sonic_wave_speed() {
                let v = end.outgoing - end.law.characteristic_integral_at_wave_speed(c);
                candidates.push(((v - c).abs() / c, k, sonic));
            }
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Subsets of the candidates by size, then by their members' ranks.
        let mut subsets: Vec<u32> = (1u32..(1 << candidates.len())).collect();
        subsets.sort_by_key(|&subset| (subset.count_ones(), subset));
        let slack = NEWTON_TOLERANCE / self.inverse_pressure_scale;
        for subset in subsets {
            let mut choked = 0u32;
            self.wave_speeds.copy_from_slice(&self.warm_start);
            for (rank, &(_, k, sonic)) in candidates.iter().enumerate() {
                if subset & (1 << rank) != 0 {
                    choked |= 1 << k;
                    self.wave_speeds[k] = sonic;
                }
            }
            if choked.count_ones() as usize >= ends.len() {
                continue;
            }
            let Ok(iterations) = self.iterate(ends, source, choked) else { continue };
            let common_total_pressure = self.scratch[pivot_end(choked)].total_pressure;
            let consistent = (0..ends.len())
                .filter(|&k| is_choked(choked, k))
                .all(|k| self.scratch[k].total_pressure + slack >= common_total_pressure);
            if consistent {
                return Some(iterations);
            }
        }
        None
    }

    /// The node's states when `source` (m³/s) flows into the node from elsewhere (a valve);
    /// zero for a plain junction.
    pub fn solve_with_source(
        &mut self,
        ends: &[EndTrace],
        states: &mut [EndState],
        source: f64,
    ) -> Result<(), CouplingFailure> {
        if !self.started {
            for (c, end) in self.wave_speeds.iter_mut().zip(ends) {
                *c = end.law.reference().wave_speed_m_s;
            }
            let flow_scale: f64 =
                ends.iter().map(|e| e.law.reference().area_m2 * e.law.reference().wave_speed_m_s).sum();
            let c0 = ends[0].law.reference().wave_speed_m_s;
            self.inverse_flow_scale = 1.0 / flow_scale;
            self.inverse_pressure_scale = 1.0 / (ends[0].law.density_kg_m3() * c0 * c0);
            self.started = true;
        }
        // The warm start: the last solution extrapolated along the last change (the solution
        // moves smoothly from step to step), where that keeps every wave speed positive.
        let extrapolate = self.solutions >= 2
            && self.wave_speeds.iter().zip(&self.previous_wave_speeds).all(|(c, p)| 2.0 * c - p > 0.5 * c);
        for (c, p) in self.wave_speeds.iter_mut().zip(self.previous_wave_speeds.iter_mut()) {
            let last = *c;
            if extrapolate {
                *c = 2.0 * last - *p;
            }
            *p = last;
        }
        self.warm_start.copy_from_slice(&self.wave_speeds);
        let iterations = match self.iterate(ends, source, 0) {
            Ok(iterations) => iterations,
            Err(failure) => match self.solve_choked(ends, source) {
                Some(choked_iterations) => {
                    self.diagnostics.choked_solves += 1;
                    failure.iterations + choked_iterations
                }
                None => {
                    return Err(CouplingFailure {
                        reason: "no solution: Newton did not converge, and no set of ends at their sonic outflow \
                                 (choked flow) is consistent; the flow here is beyond what the 1D model represents",
                        ..failure
                    })
                }
            },
        };
        self.solutions += 1;
        self.diagnostics.newton_iterations += iterations as u64;
        self.diagnostics.solves += 1;
        let mut net = source;
        let mut total = source.abs();
        for ((state, end), &c) in states.iter_mut().zip(ends).zip(&self.wave_speeds) {
            *state = EndState::at_wave_speed(end, c);
            net += state.outflow();
            total += state.outflow().abs();
        }
        let diagnostics = &mut self.diagnostics;
        diagnostics.max_net_outflow_m3_s = diagnostics.max_net_outflow_m3_s.max(net.abs());
        diagnostics.max_throughput_m3_s = diagnostics.max_throughput_m3_s.max(0.5 * total);
        Ok(())
    }
}

/// Whether end `k` is in the `choked` set.
fn is_choked(choked: u32, k: usize) -> bool {
    choked & (1 << k) != 0
}

/// The end whose total pressure the others are compared with: the first free end.
fn pivot_end(choked: u32) -> usize {
    (!choked).trailing_zeros() as usize
}

impl Coupling for Junction {
    fn solve(
        &mut self,
        _time: f64,
        ends: &[EndTrace],
        states: &mut [EndState],
        _signals: &mut Signals,
    ) -> Result<(), CouplingFailure> {
        self.solve_with_source(ends, states, 0.0)
    }

    fn is_boundary(&self) -> bool {
        false
    }

    fn diagnostics(&self) -> CouplingDiagnostics {
        self.diagnostics.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DENSITY: f64 = 1060.0;

    fn end(area0: f64, wave_speed0: f64, outgoing: f64) -> EndTrace {
        crate::coupling::test_end(area0, wave_speed0, 666.611937075, outgoing)
    }

    fn total_pressure(trace: &EndTrace, state: &EndState) -> f64 {
        trace.law.pressure(state.area) + 0.5 * DENSITY * state.outward_velocity * state.outward_velocity
    }

    /// The superior vena cava's lower inlet of subject 44 of seed 777 at t = 0.1632 s (Δt 10⁻⁵ s):
    /// a narrow collapsing vein (end 0) and a tributary drain into the vena cava (end 2), whose
    /// outgoing characteristic draws more than end 0 can deliver subsonically.
    fn choking_vena_cava() -> [EndTrace; 3] {
        [
            end(5.679328548028589e-5, 0.9609928744123335, 0.3744817677597643),
            end(3.7491473024312217e-4, 0.8749495196335988, -0.05302503709393319),
            end(4.092262465776248e-4, 0.8791836003643066, -0.18343331304521246),
        ]
    }

    #[test]
    fn a_choking_junction_has_no_subsonic_solution_and_is_solved_with_its_narrow_end_sonic() {
        let ends = choking_vena_cava();
        // Plain Newton (after a first solve has set the residuals' scales) cannot converge from
        // the reference state: no state has equal total pressures.
        let mut junction = Junction::new(3);
        let _ = junction.solve_with_source(&ends, &mut [EndState::default(); 3], 0.0);
        junction.wave_speeds = ends.iter().map(|e| e.law.reference().wave_speed_m_s).collect();
        assert!(junction.iterate(&ends, 0.0, 0).is_err(), "the unchoked system should have no solution");

        let mut states = [EndState::default(); 3];
        let mut junction = Junction::new(3);
        junction.solve_with_source(&ends, &mut states, 0.0).expect("the choked solution is found");
        assert_eq!(junction.diagnostics().choked_solves, 1);
        // Mass to round-off.
        let net: f64 = states.iter().map(EndState::outflow).sum();
        let throughput: f64 = states.iter().map(|s| s.outflow().abs()).sum();
        assert!(net.abs() <= 1e-13 * throughput, "net {net:e} of {throughput:e}");
        // The narrow end leaves at the speed of sound, on its own characteristic.
        let c = ends[0].law.wave_speed(states[0].area);
        assert!((states[0].outward_velocity - c).abs() < 1e-12 * c, "v {} c {c}", states[0].outward_velocity);
        assert!(states[0].outflow() > 0.0);
        // The others share one total pressure, at most the choked end's (the choke loses energy).
        let common = total_pressure(&ends[1], &states[1]);
        assert!((total_pressure(&ends[2], &states[2]) - common).abs() < 1e-9 * common);
        assert!(total_pressure(&ends[0], &states[0]) >= common - 1e-9);
    }

    /// The inferior vena cava's suprahepatic inlet of subject 19 of seed 777 at t = 0.699 s
    /// (Δt 10⁻⁵ s), warm-started where the run had it: the hepatic vein (end 1) at its sonic
    /// outflow. Newton's full steps threw the iterate to a residual of 10⁴¹ and the run failed.
    #[test]
    fn a_junction_next_to_a_choke_is_solved_from_a_far_warm_start() {
        let ends = [
            end(2.5250189992835295e-4, 0.8307485127854208, 0.1083986293232087),
            end(1.1282847468498247e-4, 0.8371251662947663, 0.29715897417224424),
            end(2.7388016573605726e-4, 0.8303584312581679, -0.7039927473901526),
        ];
        let mut junction = Junction::new(3);
        let _ = junction.solve_with_source(&ends, &mut [EndState::default(); 3], 0.0);
        junction.wave_speeds = vec![0.8004574352928155, 0.7291319281550576, 0.7727707896894633];
        junction.solutions = 0;
        let mut states = [EndState::default(); 3];
        junction.solve_with_source(&ends, &mut states, 0.0).expect("solved");
        let net: f64 = states.iter().map(EndState::outflow).sum();
        let throughput: f64 = states.iter().map(|s| s.outflow().abs()).sum();
        assert!(net.abs() <= 1e-12 * throughput, "net {net:e} of {throughput:e}");
    }

    #[test]
    fn a_subsonic_junction_is_solved_without_choking() {
        let ends = [end(4e-4, 5.0, 0.3), end(2e-4, 5.5, -0.1), end(2e-4, 5.5, -0.12)];
        let mut states = [EndState::default(); 3];
        let mut junction = Junction::new(3);
        junction.solve_with_source(&ends, &mut states, 0.0).unwrap();
        assert_eq!(junction.diagnostics().choked_solves, 0);
        let common = total_pressure(&ends[0], &states[0]);
        for (trace, state) in ends.iter().zip(&states) {
            assert!((total_pressure(trace, state) - common).abs() < 1e-9 * common);
        }
    }
}
