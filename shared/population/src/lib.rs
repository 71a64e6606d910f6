//! # population — the virtual subjects of Huttunen et al. (2019), section 3
//!
//! Brief overview. A [`PopulationSpec`] holds every distribution of the paper's "Virtual
//! database" section (vascular networks, heart and valves, vascular beds), the paper's values
//! by default, and lists its own problems. A [`Sampler`] checks a spec once and turns (study
//! seed, subject index) into a [`VirtualSubject`]: an [`anatomy::Subject`] — the baseline adult
//! with per-segment and per-bed scalings, valves and eleven beats — and the
//! [`SampledVariables`] (HR, σ, a, α, β, γ, P, …) the database stores beside it.
//! [`sample_subject`] does both in one call.
//!
//! Underneath: [`random`] is the generator (SplitMix64 keys, xoshiro256** streams, exact
//! inverse-CDF normals, all bit-identical across machines, no external crate);
//! [`pink_noise`] the 1/f beat-duration sequence. (The sensors' path lengths, which check the
//! length distribution against the paper's distances, are `anatomy`'s `Subject::path_length_m`
//! at `ppg_sensors`' positions: the population's tests read them there.)
//!
//! Decisions where the paper is silent or ambiguous, each documented where it is made:
//! σ of the beat durations is in seconds; the sample of durations is rescaled to exactly the
//! drawn mean and SD; E_max and τ factors are shared by the four chambers of a beat; k2 has one
//! factor per subject; the 1 % on c0 is (1 + ε)² on k1 and k3; non-physical draws are redrawn.
//!
//! No I/O, no clock, no environment, no global random state.

pub mod pink_noise;
pub mod random;
mod sampler;
mod spec;

pub use sampler::{
    sample_subject, SampledVariables, Sampler, SamplingError, VirtualSubject, MAX_ATTEMPTS, PINK_NOISE_HISTORY,
};
pub use spec::{FieldMut, PopulationSpec, RelativeNormal, Uniform};
