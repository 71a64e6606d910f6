//! Local time stepping: segments whose stable step is shorter than the network's take several
//! substeps per network step, and so do the couplings at their ends (a coupling steps with its
//! fastest segment). Substep counts are powers of two, so every entity's steps nest.
//!
//! Where a coupling steps faster than one of its segments, the two exchange through the
//! segment end in both directions ([`EndExchange`]):
//! - the coupling sees the slow segment's outgoing characteristic ω extrapolated linearly in time
//!   from the segment's last two steps (second order, as AB2 itself extrapolates its right-hand
//!   side);
//! - the slow segment receives the coupling's upwind flux F* integrated over the coupling's
//!   substeps with the coupling's own AB2 weights, δ(3/2 F_j − 1/2 F_{j−1}), added to its end
//!   element's coefficients at the end of its own step. The fast segments at that coupling
//!   integrate their fluxes with the same weights, so mass at the coupling is conserved to
//!   round-off whatever the rates.
//!
//! With one rate for all (every count 1) nothing here is used and a step is the paper's.

use crate::multistep::{StepWeights, TimeScheme};
use crate::network::Network;
use crate::stability::{segment_stable_time_steps, substeps_for, StabilityBounds};

/// Local time stepping as a setting: the estimate's bounds, and the most substeps any
/// segment may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalTimeStepping {
    pub bounds: StabilityBounds,
    /// A power of two, 1–64.
    pub max_substeps: u32,
}

/// The substeps of every segment for network step `time_step_s`, or the problem.
pub(crate) fn segment_substeps(
    network: &Network,
    time_step_s: f64,
    scheme: TimeScheme,
    settings: Option<&LocalTimeStepping>,
) -> Result<Vec<u32>, String> {
    let Some(settings) = settings else {
        return Ok(vec![1; network.segments.len()]);
    };
    let problems = settings.bounds.problems();
    if !problems.is_empty() {
        return Err(format!("local time stepping: {}", problems.join("; ")));
    }
    if !(settings.max_substeps.is_power_of_two() && settings.max_substeps <= 64) {
        return Err(format!(
            "local time stepping: max_substeps {} — expected a power of two, 1–64",
            settings.max_substeps
        ));
    }
    let stable = segment_stable_time_steps(network, &settings.bounds, scheme);
    let mut substeps = Vec::with_capacity(stable.len());
    for (segment, &stable_s) in network.segments.iter().zip(&stable) {
        let r = substeps_for(time_step_s, stable_s);
        if r > settings.max_substeps {
            return Err(format!(
                "segment {} is stable only up to Δt = {stable_s:.3e} s: a step of {time_step_s:.3e} s needs {r} \
                 substeps there, more than the {} allowed",
                segment.name, settings.max_substeps
            ));
        }
        substeps.push(r);
    }
    Ok(substeps)
}

/// What passes through one segment end whose coupling steps faster than its segment.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct EndExchange {
    /// The coupling steps faster than the segment.
    pub multirate: bool,
    /// ω at the segment's last three step starts, newest first, and how many of them are
    /// known since the scheme (re)started.
    pub outgoing: [f64; 3],
    pub known: usize,
    /// ∫F* dt (mass, momentum) over the coupling's substeps of the segment's current step.
    pub flux_integral: (f64, f64),
    /// F* at the coupling's last two substeps, newest first, for its multistep weights.
    pub previous_fluxes: [(f64, f64); 2],
}

impl EndExchange {
    /// Records ω at a step start of the segment (`first`: the first since the scheme started).
    pub fn record_outgoing(&mut self, outgoing: f64, first: bool) {
        self.outgoing = [outgoing, self.outgoing[0], self.outgoing[1]];
        self.known = if first { 1 } else { (self.known + 1).min(3) };
    }

    /// ω a fraction θ ∈ [0, 1) of the segment's step after its start, extrapolated by the
    /// polynomial through the known values up to the scheme's order − 1 (linear for AB2,
    /// quadratic for AB3): the interface then errs at the scheme's own order.
    pub fn extrapolated_outgoing(&self, fraction: f64, scheme: TimeScheme) -> f64 {
        let [now, before, earlier] = self.outgoing;
        match (self.known.min(scheme.order()), scheme) {
            (0 | 1, _) => now,
            (2, _) | (_, TimeScheme::AdamsBashforth2) => now + fraction * (now - before),
            _ => now + fraction * (now - before) + 0.5 * fraction * (fraction + 1.0) * (now - 2.0 * before + earlier),
        }
    }

    /// Adds the coupling's flux over one of its substeps, with the coupling's weights.
    pub fn accumulate(&mut self, flux: (f64, f64), weights: &StepWeights) {
        let [previous, earlier] = self.previous_fluxes;
        self.flux_integral.0 += weights.increment(flux.0, previous.0, earlier.0);
        self.flux_integral.1 += weights.increment(flux.1, previous.1, earlier.1);
        self.previous_fluxes = [flux, previous];
    }

    /// The integral so far, reset for the segment's next step.
    pub fn take_integral(&mut self) -> (f64, f64) {
        std::mem::take(&mut self.flux_integral)
    }
}
