//! How large a time step a network allows, segment by segment, and the plan that uses it: one
//! step Δt for the network, and for each segment the number of substeps (a power of two) it
//! takes within it (local time stepping, `simulation.rs`).
//!
//! An Adams–Bashforth scheme with upwind modal DG of order p on elements of length h is stable
//! for λΔt/h ≤ ν_p, λ = c + |U| the fastest characteristic speed, ν_p the scheme's Courant
//! limit ([`TimeScheme::courant_limit`]); above it the growth per step jumps to O(1).
//!
//! The wave speed rises with pressure: for the tube law `eq:ptoArelationship`,
//! c² = c0² + b(p − P0)/(2ρ). A segment's fastest speed is taken at the [`StabilityBounds`]' peak
//! pressure and speed at whichever end has the larger c0 (the narrower end of a taper).

use crate::multistep::TimeScheme;
use crate::network::Network;

/// What the estimate assumes of the flow, and how much of the limit it uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityBounds {
    /// The highest pressure any segment reaches, Pa.
    pub peak_pressure_pa: f64,
    /// The highest blood speed |U| in any segment, m/s.
    pub peak_velocity_m_s: f64,
    /// The fraction of the AB2 limit used, in (0, 1].
    pub safety_factor: f64,
}

impl StabilityBounds {
    /// Every problem with the bounds, each naming its field.
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        if !(self.peak_pressure_pa.is_finite() && self.peak_pressure_pa > 0.0) {
            problems.push(format!("peak_pressure_pa: {} — expected a positive pressure", self.peak_pressure_pa));
        }
        if !(self.peak_velocity_m_s.is_finite() && self.peak_velocity_m_s >= 0.0) {
            problems.push(format!("peak_velocity_m_s: {} — expected a speed ≥ 0", self.peak_velocity_m_s));
        }
        if !(self.safety_factor > 0.0 && self.safety_factor <= 1.0) {
            problems.push(format!("safety_factor: {} — expected a fraction in (0, 1]", self.safety_factor));
        }
        problems
    }
}

/// The largest stable Δt of every segment under `bounds` for `scheme`, in the network's order.
pub fn segment_stable_time_steps(network: &Network, bounds: &StabilityBounds, scheme: TimeScheme) -> Vec<f64> {
    let density = network.fluid.density_kg_m3;
    network
        .segments
        .iter()
        .map(|segment| {
            let b = segment.tube_law_exponent;
            let rise = (bounds.peak_pressure_pa - segment.reference_pressure_pa).max(0.0);
            let fastest = [0.0, 1.0]
                .iter()
                .map(|&s| {
                    let c0 = segment.wall.reference_wave_speed(segment.radius_at(s), s, density);
                    (c0 * c0 + b * rise / (2.0 * density)).sqrt()
                })
                .fold(0.0f64, f64::max)
                + bounds.peak_velocity_m_s;
            let h = segment.length_m / segment.elements as f64;
            bounds.safety_factor * scheme.courant_limit(segment.order) * h / fastest
        })
        .collect()
}

/// The substeps of a segment whose stable step is `stable_s` within a network step `step_s`:
/// the smallest power of two r with step_s / r ≤ stable_s.
pub fn substeps_for(step_s: f64, stable_s: f64) -> u32 {
    let mut substeps = 1u32;
    // The tolerance keeps a step planned as exactly r × stable_s at r substeps.
    while step_s / substeps as f64 > stable_s * (1.0 + 1e-12) && substeps < (1 << 20) {
        substeps *= 2;
    }
    substeps
}

/// The largest network step, at most `largest_step_s`, at which every segment is stable with
/// the given substeps (in the network's order): min(largest, min_s r_s · stable_s). What a
/// subject of a batch in lockstep runs at — the substeps are the batch's, the step its own.
/// `None` if the substeps do not match the network or the step is not positive.
pub fn time_step_for_substeps(
    network: &Network,
    bounds: &StabilityBounds,
    scheme: TimeScheme,
    substeps: &[u32],
    largest_step_s: f64,
) -> Option<f64> {
    if substeps.len() != network.segments.len() || !(largest_step_s > 0.0) {
        return None;
    }
    let stable = segment_stable_time_steps(network, bounds, scheme);
    let step = stable.iter().zip(substeps).map(|(&s, &r)| s * r as f64).fold(largest_step_s, f64::min);
    (step > 0.0 && step.is_finite()).then_some(step)
}

/// A network step and the substeps of each segment within it.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeStepPlan {
    pub time_step_s: f64,
    /// Per segment, in the network's order: a power of two.
    pub substeps: Vec<u32>,
    /// Element-steps per simulated second.
    pub element_steps_per_s: f64,
    /// Segment-steps per simulated second.
    pub segment_steps_per_s: f64,
}

/// What one segment-step costs beyond its elements, in element-steps: the segment's passes,
/// its ends' characteristics and its share of the coupling solves. Fitted to the whole
/// circulation's time per network step over five plans of fast-train (22 ns per element-step,
/// 391 ns per segment-step, BENCHMARKS.md); element-steps alone mispredicted the cheapest
/// plan by 9 %.
pub const SEGMENT_STEP_COST: f64 = 18.0;

impl TimeStepPlan {
    /// The plan's cost: element-steps per simulated second plus [`SEGMENT_STEP_COST`] per
    /// segment-step.
    pub fn cost(&self) -> f64 {
        self.element_steps_per_s + SEGMENT_STEP_COST * self.segment_steps_per_s
    }
}

/// The cheapest plan with a network step of at most `largest_step_s` and at most
/// `max_substeps` substeps in any segment (a power of two; 1 plans one step for all). The
/// candidates are every segment's stable step times a power of two; the cost is
/// [`TimeStepPlan::cost`]. `None` if `largest_step_s` is not positive.
pub fn plan_time_steps(
    network: &Network,
    bounds: &StabilityBounds,
    scheme: TimeScheme,
    largest_step_s: f64,
    max_substeps: u32,
) -> Option<TimeStepPlan> {
    if !(largest_step_s > 0.0 && largest_step_s.is_finite()) {
        return None;
    }
    let stable = segment_stable_time_steps(network, bounds, scheme);
    let plan_for = |step: f64| {
        let mut step = step;
        let mut substeps: Vec<u32> = stable.iter().map(|&s| substeps_for(step, s)).collect();
        // The same plan with every count halved and half the step, while all are even: the
        // network step is that of the slowest segment.
        while substeps.iter().all(|&r| r % 2 == 0) {
            substeps.iter_mut().for_each(|r| *r /= 2);
            step *= 0.5;
        }
        if substeps.iter().any(|&r| r > max_substeps.max(1)) {
            return None;
        }
        let work: f64 =
            network.segments.iter().zip(&substeps).map(|(s, &r)| (s.elements as u64 * r as u64) as f64).sum();
        let segment_steps: f64 = substeps.iter().map(|&r| r as f64).sum();
        Some(TimeStepPlan {
            time_step_s: step,
            element_steps_per_s: work / step,
            segment_steps_per_s: segment_steps / step,
            substeps,
        })
    };
    let mut candidates = vec![largest_step_s];
    for &s in &stable {
        let mut r = 1u32;
        while r <= max_substeps.max(1) {
            let step = s * r as f64;
            if step <= largest_step_s {
                candidates.push(step);
            }
            r *= 2;
        }
    }
    candidates
        .into_iter()
        .filter_map(plan_for)
        .min_by(|a, b| a.cost().total_cmp(&b.cost()).then(b.time_step_s.total_cmp(&a.time_step_s)))
}
