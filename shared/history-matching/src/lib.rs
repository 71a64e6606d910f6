//! # history-matching — which knobs of the reconstruction can meet every target at once
//!
//! Brief overview. History matching (Craig et al. 1997; Vernon, Goldstein & Bower 2010) asks not
//! for a best point but for the region of the inputs that the targets do not rule out.
//! - [`design`]: a maximin Latin hypercube on the unit cube ([`maximin_latin_hypercube`]) and a
//!   maximin subset of candidates ([`maximin_subset`], a second wave's points); [`Dimension`]
//!   maps a unit coordinate to a knob's value.
//! - [`emulator`]: one Gaussian process per output over the unit cube (`learn`'s fitrgp-faithful
//!   GP: Matérn 3/2 ARD with a linear basis), and its leave-one-out check with standardised errors
//!   ([`leave_one_out`]).
//! - [`implausibility`]: a [`Target`] band and its stated model discrepancy; the implausibility of
//!   an emulated value is its distance from the band over √(emulator variance + binomial variance
//!   + discrepancy variance).
//! - [`region`]: the largest implausibility over every target at many points of the cube, the
//!   share of the cube where it is ≤ 3 (non-implausible), and the 2-D projections of it for every
//!   pair of knobs ([`PairMap`]: the least implausibility and the non-implausible share per cell).
//! - [`figure`]: those maps as one SVG (the caller rasterises it).
//!
//! No I/O, no clock, no global random state: draws come from `random-streams` keyed by a seed.

pub mod design;
pub mod emulator;
pub mod figure;
pub mod implausibility;
pub mod region;

pub use design::{maximin_latin_hypercube, maximin_subset, Dimension};
pub use emulator::{fit_emulator, leave_one_out, Emulator, EmulatorError, LeaveOneOut};
pub use figure::{implausibility_maps_svg, KnobLabel};
pub use implausibility::{implausibility, Target, NON_IMPLAUSIBLE};
pub use region::{pair_maps, sample_cube, PairMap};

/// A uniform draw in [0, 1) from 53 bits of the generator.
pub(crate) fn uniform(generator: &mut random_streams::Xoshiro256StarStar) -> f64 {
    (generator.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A generator keyed by (seed, purpose).
pub(crate) fn generator(seed: u64, purpose: u64) -> random_streams::Xoshiro256StarStar {
    let mut state = seed ^ purpose.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    random_streams::Xoshiro256StarStar::from_splitmix_seed(&mut state)
}
