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
    let stable = segment_stable_time_steps(network, &settings.bounds);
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
    /// ω at the segment's last step start, and at the one before (once there is one).
    pub outgoing_now: f64,
    pub outgoing_before: Option<f64>,
    /// ∫F* dt (mass, momentum) over the coupling's substeps of the segment's current step.
    pub flux_integral: (f64, f64),
    /// F* at the coupling's last substep, for its AB2 weights.
    pub previous_flux: Option<(f64, f64)>,
}

impl EndExchange {
    /// Records ω at a step start of the segment.
    pub fn record_outgoing(&mut self, outgoing: f64, first: bool) {
        self.outgoing_before = if first { None } else { Some(self.outgoing_now) };
        self.outgoing_now = outgoing;
    }

    /// ω a fraction θ ∈ [0, 1) of the segment's step after its start.
    pub fn extrapolated_outgoing(&self, fraction: f64) -> f64 {
        match self.outgoing_before {
            Some(before) => self.outgoing_now + fraction * (self.outgoing_now - before),
            None => self.outgoing_now,
        }
    }

    /// Adds the coupling's flux over one of its substeps of length `dt`.
    pub fn accumulate(&mut self, flux: (f64, f64), dt: f64) {
        let ((w_now, w_before), previous) = match self.previous_flux {
            Some(previous) => ((1.5 * dt, -0.5 * dt), previous),
            None => ((dt, 0.0), (0.0, 0.0)),
        };
        self.flux_integral.0 += w_now * flux.0 + w_before * previous.0;
        self.flux_integral.1 += w_now * flux.1 + w_before * previous.1;
        self.previous_flux = Some(flux);
    }

    /// The integral so far, reset for the segment's next step.
    pub fn take_integral(&mut self) -> (f64, f64) {
        std::mem::take(&mut self.flux_integral)
    }
}
