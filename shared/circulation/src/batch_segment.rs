//! One segment of a batch of subjects in lockstep ([`crate::BatchSimulation`]): the subjects'
//! meshes and states side by side, the lane (subject) innermost, so that one element of four
//! subjects fills a 256-bit vector without a gather.
//!
//! Layout, with `L` lanes: a coefficient (element e, mode i, lane k) at `(e·M + i)·L + k`; a
//! quadrature-point constant (e, q, k) at `(e·Q + q)·L + k`; an element trace (e, k) at
//! `e·L + k`; an interface value (j, k) at `j·L + k`, j = 0 … elements.
//!
//! The lanes may have different element counts (each subject keeps the paper's ⌈0.5 L⌉ of its
//! own lengths): the batch holds the most of any lane, and a lane with fewer has padding
//! elements beyond its last. The vector kernels compute the padding too (its numbers are never
//! read, and count in no health check); the scalar ones skip it; a lane's outlet is at its own
//! last element and interface.
//!
//! Every lane performs exactly the operations of the single-subject kernels of
//! [`crate::segment`], in the same order (the scalar ones call the same element function, the
//! vector ones mirror it as `kernel_avx2` does): a lane's numbers are bit-for-bit those of its
//! subject run alone. No lane reads another's data.

use crate::multistep::StepWeights;
use crate::network::End;
use crate::segment::{
    interface_flux, volume_element, BasisTables, ElementWall, KernelConstants, PowHalfB, SegmentMesh, SegmentState,
    SqrtLaw, MAX_MODES,
};
use crate::tube_law::{TubeLaw, TubeLawExponent};

/// Bit k set: lane k failed the check.
pub(crate) type LaneMask = u64;

/// The most lanes a batch holds (one bit each in a [`LaneMask`]).
pub const MAX_LANES: usize = 64;

/// The interleaved meshes and states of one segment over a batch's lanes.
#[derive(Clone, Debug)]
pub(crate) struct BatchSegment {
    pub lanes: usize,
    /// The most elements of any lane (the rows held).
    pub elements: usize,
    /// Each lane's own elements.
    pub lane_elements: Vec<usize>,
    pub exponent: TubeLawExponent,
    pub basis: BasisTables,
    // The meshes.
    pub inverse_area0: Vec<f64>,
    pub stiffness: Vec<f64>,
    pub pressure0: Vec<f64>,
    /// h/2 of each lane.
    pub half_length: Vec<f64>,
    /// (2i + 1)/h at `i·L + k`.
    pub mode_scale: Vec<f64>,
    pub interface_laws: Vec<TubeLaw>,
    pub interface_area0: Vec<f64>,
    pub interface_inverse_area0: Vec<f64>,
    pub interface_wave_speed0: Vec<f64>,
    pub interface_inverse_wave_speed0: Vec<f64>,
    pub interface_pressure0: Vec<f64>,
    pub interface_stiffness: Vec<f64>,
    // The states.
    pub area: Vec<f64>,
    pub velocity: Vec<f64>,
    pub rhs_area: Vec<f64>,
    pub rhs_velocity: Vec<f64>,
    pub previous_rhs_area: Vec<f64>,
    pub previous_rhs_velocity: Vec<f64>,
    pub earlier_rhs_area: Vec<f64>,
    pub earlier_rhs_velocity: Vec<f64>,
    pub left_area: Vec<f64>,
    pub left_velocity: Vec<f64>,
    pub right_area: Vec<f64>,
    pub right_velocity: Vec<f64>,
    pub flux_mass: Vec<f64>,
    pub flux_momentum: Vec<f64>,
}

/// `values[(outer·L + k)]` ← `lane[outer]` for every outer index.
fn interleave_into(values: &mut [f64], lanes: usize, k: usize, lane: &[f64]) {
    for (outer, &v) in lane.iter().enumerate() {
        values[outer * lanes + k] = v;
    }
}

fn deinterleave_from(values: &[f64], lanes: usize, k: usize, lane: &mut [f64]) {
    for (outer, v) in lane.iter_mut().enumerate() {
        *v = values[outer * lanes + k];
    }
}

impl BatchSegment {
    /// The segment's meshes side by side (they must share order and exponent: the caller
    /// checked), the states zero until [`BatchSegment::gather`].
    pub fn new(meshes: &[&SegmentMesh]) -> Self {
        let lanes = meshes.len();
        let first = meshes[0];
        let n = meshes.iter().map(|mesh| mesh.elements).max().unwrap_or(first.elements);
        let (m, q) = (first.modes(), first.basis.points);
        let interleaved = |per_lane: &dyn Fn(&SegmentMesh) -> &[f64], len: usize| {
            let mut values = vec![0.0; len * lanes];
            for (k, mesh) in meshes.iter().enumerate() {
                interleave_into(&mut values, lanes, k, per_lane(mesh));
            }
            values
        };
        let mut mode_scale = vec![0.0; m * lanes];
        // A lane's padding interfaces take its outlet's law (their numbers are never read).
        let mut interface_laws = Vec::with_capacity((n + 1) * lanes);
        for j in 0..=n {
            interface_laws.extend(meshes.iter().map(|mesh| mesh.interface_laws[j.min(mesh.elements)]));
        }
        for (k, mesh) in meshes.iter().enumerate() {
            interleave_into(&mut mode_scale, lanes, k, &mesh.mode_scale[..m]);
        }
        let coefficients = vec![0.0; n * m * lanes];
        let traces = vec![0.0; n * lanes];
        let fluxes = vec![0.0; (n + 1) * lanes];
        BatchSegment {
            lanes,
            elements: n,
            lane_elements: meshes.iter().map(|mesh| mesh.elements).collect(),
            exponent: first.exponent,
            basis: first.basis.clone(),
            inverse_area0: interleaved(&|mesh| &mesh.inverse_area0, n * q),
            stiffness: interleaved(&|mesh| &mesh.stiffness, n * q),
            pressure0: interleaved(&|mesh| &mesh.pressure0, n * q),
            half_length: meshes.iter().map(|mesh| 0.5 * mesh.element_length_m).collect(),
            mode_scale,
            interface_laws,
            interface_area0: interleaved(&|mesh| &mesh.interface_area0, n + 1),
            interface_inverse_area0: interleaved(&|mesh| &mesh.interface_inverse_area0, n + 1),
            interface_wave_speed0: interleaved(&|mesh| &mesh.interface_wave_speed0, n + 1),
            interface_inverse_wave_speed0: interleaved(&|mesh| &mesh.interface_inverse_wave_speed0, n + 1),
            interface_pressure0: interleaved(&|mesh| &mesh.interface_pressure0, n + 1),
            interface_stiffness: interleaved(&|mesh| &mesh.interface_stiffness, n + 1),
            area: coefficients.clone(),
            velocity: coefficients.clone(),
            rhs_area: coefficients.clone(),
            rhs_velocity: coefficients.clone(),
            previous_rhs_area: coefficients.clone(),
            previous_rhs_velocity: coefficients.clone(),
            earlier_rhs_area: coefficients.clone(),
            earlier_rhs_velocity: coefficients,
            left_area: traces.clone(),
            left_velocity: traces.clone(),
            right_area: traces.clone(),
            right_velocity: traces,
            flux_mass: fluxes.clone(),
            flux_momentum: fluxes,
        }
    }

    pub fn modes(&self) -> usize {
        self.basis.modes
    }

    /// Lane k's mesh is replaced by `mesh` (the same order and exponent, at most
    /// `self.elements` elements).
    pub fn set_mesh(&mut self, k: usize, mesh: &SegmentMesh) {
        let lanes = self.lanes;
        self.lane_elements[k] = mesh.elements;
        interleave_into(&mut self.inverse_area0, lanes, k, &mesh.inverse_area0);
        interleave_into(&mut self.stiffness, lanes, k, &mesh.stiffness);
        interleave_into(&mut self.pressure0, lanes, k, &mesh.pressure0);
        self.half_length[k] = 0.5 * mesh.element_length_m;
        let m = self.modes();
        interleave_into(&mut self.mode_scale, lanes, k, &mesh.mode_scale[..m]);
        for j in 0..=self.elements {
            self.interface_laws[j * lanes + k] = mesh.interface_laws[j.min(mesh.elements)];
        }
        interleave_into(&mut self.interface_area0, lanes, k, &mesh.interface_area0);
        interleave_into(&mut self.interface_inverse_area0, lanes, k, &mesh.interface_inverse_area0);
        interleave_into(&mut self.interface_wave_speed0, lanes, k, &mesh.interface_wave_speed0);
        interleave_into(&mut self.interface_inverse_wave_speed0, lanes, k, &mesh.interface_inverse_wave_speed0);
        interleave_into(&mut self.interface_pressure0, lanes, k, &mesh.interface_pressure0);
        interleave_into(&mut self.interface_stiffness, lanes, k, &mesh.interface_stiffness);
    }

    /// Lane k takes over a single subject's state (every array: coefficients, right-hand
    /// sides, traces, fluxes).
    pub fn gather(&mut self, k: usize, state: &SegmentState) {
        let lanes = self.lanes;
        for (values, lane) in [
            (&mut self.area, &state.area),
            (&mut self.velocity, &state.velocity),
            (&mut self.rhs_area, &state.rhs_area),
            (&mut self.rhs_velocity, &state.rhs_velocity),
            (&mut self.previous_rhs_area, &state.previous_rhs_area),
            (&mut self.previous_rhs_velocity, &state.previous_rhs_velocity),
            (&mut self.earlier_rhs_area, &state.earlier_rhs_area),
            (&mut self.earlier_rhs_velocity, &state.earlier_rhs_velocity),
            (&mut self.left_area, &state.traces.left_area),
            (&mut self.left_velocity, &state.traces.left_velocity),
            (&mut self.right_area, &state.traces.right_area),
            (&mut self.right_velocity, &state.traces.right_velocity),
            (&mut self.flux_mass, &state.flux_mass),
            (&mut self.flux_momentum, &state.flux_momentum),
        ] {
            interleave_into(values, lanes, k, lane);
        }
    }

    /// Lane k's state written back into a single subject's (the inverse of `gather`).
    pub fn scatter(&self, k: usize, state: &mut SegmentState) {
        let lanes = self.lanes;
        for (values, lane) in [
            (&self.area, &mut state.area),
            (&self.velocity, &mut state.velocity),
            (&self.rhs_area, &mut state.rhs_area),
            (&self.rhs_velocity, &mut state.rhs_velocity),
            (&self.previous_rhs_area, &mut state.previous_rhs_area),
            (&self.previous_rhs_velocity, &mut state.previous_rhs_velocity),
            (&self.earlier_rhs_area, &mut state.earlier_rhs_area),
            (&self.earlier_rhs_velocity, &mut state.earlier_rhs_velocity),
            (&self.left_area, &mut state.traces.left_area),
            (&self.left_velocity, &mut state.traces.left_velocity),
            (&self.right_area, &mut state.traces.right_area),
            (&self.right_velocity, &mut state.traces.right_velocity),
            (&self.flux_mass, &mut state.flux_mass),
            (&self.flux_momentum, &mut state.flux_momentum),
        ] {
            deinterleave_from(values, lanes, k, lane);
        }
    }

    /// Lane k's trace at one end of the segment: A and the outward velocity σU there (the inlet
    /// at the left of element 0, the outlet at the right of the lane's own last element).
    #[inline(always)]
    pub fn end_trace(&self, k: usize, end: End) -> (f64, f64) {
        match end {
            End::Inlet => (self.left_area[k], -self.left_velocity[k]),
            End::Outlet => {
                let last = (self.lane_elements[k] - 1) * self.lanes + k;
                (self.right_area[last], self.right_velocity[last])
            }
        }
    }

    /// Where lane k's end interface is in the interface arrays: x_0, or its own x_n.
    #[inline(always)]
    pub fn end_interface(&self, k: usize, end: End) -> usize {
        match end {
            End::Inlet => k,
            End::Outlet => self.lane_elements[k] * self.lanes + k,
        }
    }

    /// Lane k's fluxes F* at the inlet (x_0) and the outlet (its own x_n).
    pub fn set_end_fluxes(&mut self, k: usize, inlet: (f64, f64), outlet: (f64, f64)) {
        for (end, (mass, momentum)) in [(End::Inlet, inlet), (End::Outlet, outlet)] {
            let at = self.end_interface(k, end);
            self.flux_mass[at] = mass;
            self.flux_momentum[at] = momentum;
        }
    }

    /// Adds ∫F* dt at one end of lane k to its end element, as `add_end_flux_integral` of the
    /// single-subject step does.
    pub fn add_end_flux_integral(&mut self, k: usize, end: End, integral: (f64, f64)) {
        let (m, lanes) = (self.modes(), self.lanes);
        let (element, inlet) = match end {
            End::Inlet => (0, true),
            End::Outlet => (self.lane_elements[k] - 1, false),
        };
        for i in 0..m {
            let weight = crate::segment::end_flux_sign(inlet, i) * self.mode_scale[i * lanes + k];
            let at = (element * m + i) * lanes + k;
            self.area[at] += weight * integral.0;
            self.velocity[at] += weight * integral.1;
        }
    }
}

/// The volume pass of every lane; the lanes whose traces are non-finite or have A ≤ 0.
pub(crate) fn volume_pass(segment: &mut BatchSegment, constants: KernelConstants) -> LaneMask {
    match (segment.modes(), segment.exponent) {
        (2, TubeLawExponent::One) => sqrt_law_volume::<2, 3>(segment, constants),
        (3, TubeLawExponent::One) => sqrt_law_volume::<3, 4>(segment, constants),
        (4, TubeLawExponent::One) => sqrt_law_volume::<4, 5>(segment, constants),
        (5, TubeLawExponent::One) => sqrt_law_volume::<5, 6>(segment, constants),
        (6, TubeLawExponent::One) => sqrt_law_volume::<6, 8>(segment, constants),
        (2, e) => volume_lanes::<2, 3, _>(segment, constants, e, 0),
        (3, e) => volume_lanes::<3, 4, _>(segment, constants, e, 0),
        (4, e) => volume_lanes::<4, 5, _>(segment, constants, e, 0),
        (5, e) => volume_lanes::<5, 6, _>(segment, constants, e, 0),
        (6, e) => volume_lanes::<6, 8, _>(segment, constants, e, 0),
        (modes, _) => unreachable!("{modes} modes were rejected by validation"),
    }
}

#[inline(always)]
fn sqrt_law_volume<const M: usize, const Q: usize>(segment: &mut BatchSegment, constants: KernelConstants) -> LaneMask {
    #[cfg(target_arch = "x86_64")]
    if constants.vector_kernels {
        // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
        let (done, failed) = unsafe { crate::kernel_avx2::batch_volume::<M, Q>(segment, constants) };
        return failed | volume_lanes::<M, Q, SqrtLaw>(segment, constants, SqrtLaw, done);
    }
    volume_lanes::<M, Q, SqrtLaw>(segment, constants, SqrtLaw, 0)
}

/// The scalar volume pass of lanes `first_lane..` (the vector kernel did those before).
#[inline(always)]
fn volume_lanes<const M: usize, const Q: usize, L: PowHalfB>(
    segment: &mut BatchSegment,
    constants: KernelConstants,
    law: L,
    first_lane: usize,
) -> LaneMask {
    let lanes = segment.lanes;
    let mut failed: LaneMask = 0;
    for k in first_lane..lanes {
        let half_h = segment.half_length[k];
        let scale: [f64; M] = std::array::from_fn(|i| segment.mode_scale[i * lanes + k]);
        for e in 0..segment.lane_elements[k] {
            let a: [f64; M] = std::array::from_fn(|i| segment.area[(e * M + i) * lanes + k]);
            let u: [f64; M] = std::array::from_fn(|i| segment.velocity[(e * M + i) * lanes + k]);
            let at = |values: &[f64], q: usize| values[(e * Q + q) * lanes + k];
            let wall: ElementWall<Q> = ElementWall {
                inverse_area0: std::array::from_fn(|q| at(&segment.inverse_area0, q)),
                stiffness: std::array::from_fn(|q| at(&segment.stiffness, q)),
                pressure0: std::array::from_fn(|q| at(&segment.pressure0, q)),
            };
            let out = volume_element::<M, Q, _>(&segment.basis, &a, &u, &wall, half_h, &scale, constants, law);
            for i in 0..M {
                segment.rhs_area[(e * M + i) * lanes + k] = out.rhs_area[i];
                segment.rhs_velocity[(e * M + i) * lanes + k] = out.rhs_velocity[i];
            }
            if !out.healthy() {
                failed |= 1 << k;
            }
            segment.left_area[e * lanes + k] = out.left_area;
            segment.left_velocity[e * lanes + k] = out.left_velocity;
            segment.right_area[e * lanes + k] = out.right_area;
            segment.right_velocity[e * lanes + k] = out.right_velocity;
        }
    }
    failed
}

/// The interior upwind fluxes of every lane (the end fluxes are set after them: a shorter
/// lane's outlet lies among the longer lanes' interior interfaces). The lanes with an interior
/// interface that has no state.
pub(crate) fn interior_fluxes(segment: &mut BatchSegment, constants: KernelConstants) -> LaneMask {
    let lanes = segment.lanes;
    let (mut first_lane, mut failed): (usize, LaneMask) = (0, 0);
    #[cfg(target_arch = "x86_64")]
    if constants.vector_kernels && segment.exponent == TubeLawExponent::One {
        // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
        (first_lane, failed) = unsafe { crate::kernel_avx2::batch_interfaces(segment, constants) };
    }
    for k in first_lane..lanes {
        for j in 1..segment.lane_elements[k] {
            let (before, here) = ((j - 1) * lanes + k, j * lanes + k);
            let left = (segment.right_area[before], segment.right_velocity[before]);
            let right = (segment.left_area[here], segment.left_velocity[here]);
            let flux = interface_flux(&segment.interface_laws[here], left, right, constants.inverse_density)
                .unwrap_or_else(|| {
                    failed |= 1 << k;
                    (f64::NAN, f64::NAN)
                });
            segment.flux_mass[here] = flux.0;
            segment.flux_momentum[here] = flux.1;
        }
    }
    failed
}

/// rhs_{e,i,k} += (2i+1)/h_k · ((−1)^i F*_{e,k} − F*_{e+1,k}), as the single-subject pass, once
/// every flux is set.
pub(crate) fn distribute_fluxes(segment: &mut BatchSegment, constants: KernelConstants) {
    let mut first_lane = 0;
    #[cfg(target_arch = "x86_64")]
    if constants.vector_kernels {
        // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
        first_lane = unsafe { crate::kernel_avx2::batch_distribute(segment) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = constants;
    let (m, lanes) = (segment.modes(), segment.lanes);
    debug_assert!(m <= MAX_MODES);
    let BatchSegment { rhs_area, rhs_velocity, flux_mass, flux_momentum, mode_scale, .. } = segment;
    for e in 0..segment.elements {
        let (left_mass, right_mass) =
            (&flux_mass[e * lanes..(e + 1) * lanes], &flux_mass[(e + 1) * lanes..(e + 2) * lanes]);
        let (left_momentum, right_momentum) =
            (&flux_momentum[e * lanes..(e + 1) * lanes], &flux_momentum[(e + 1) * lanes..(e + 2) * lanes]);
        for i in 0..m {
            let row = (e * m + i) * lanes..(e * m + i + 1) * lanes;
            let scale = &mode_scale[i * lanes..(i + 1) * lanes];
            let even = i % 2 == 0;
            for (k, (ra, ru)) in
                rhs_area[row.clone()].iter_mut().zip(&mut rhs_velocity[row]).enumerate().skip(first_lane)
            {
                let (mass, momentum) = if even {
                    (left_mass[k] - right_mass[k], left_momentum[k] - right_momentum[k])
                } else {
                    (-left_mass[k] - right_mass[k], -left_momentum[k] - right_momentum[k])
                };
                *ra += scale[k] * mass;
                *ru += scale[k] * momentum;
            }
        }
    }
}

/// Adams–Bashforth with each lane's own weights (its own Δt and step count), then the
/// right-hand sides move one step back: `segment::adams_bashforth_update` lane by lane.
pub(crate) fn adams_bashforth_update(
    segment: &mut BatchSegment,
    weights: &[StepWeights],
    scaled: &mut [Vec<f64>; 3],
    constants: KernelConstants,
) {
    let lanes = segment.lanes;
    let BatchSegment {
        area,
        velocity,
        rhs_area,
        rhs_velocity,
        previous_rhs_area,
        previous_rhs_velocity,
        earlier_rhs_area,
        earlier_rhs_velocity,
        ..
    } = segment;
    // `StepWeights::increment` lane by lane: two terms where the lane's third weight is zero
    // (AB2, or AB3's first steps), three otherwise. Where all lanes take the same form, whole
    // blocks of four lanes go in vectors.
    let two_terms = weights.iter().filter(|w| w.scaled[2] == 0.0).count();
    for (j, row) in scaled.iter_mut().enumerate() {
        row.clear();
        row.extend(weights.iter().map(|w| w.scaled[j]));
    }
    let w = &*scaled;
    for (coefficients, rhs, previous, earlier) in [
        (area, &*rhs_area, &*previous_rhs_area, &*earlier_rhs_area),
        (velocity, &*rhs_velocity, &*previous_rhs_velocity, &*earlier_rhs_velocity),
    ] {
        let mut first_lane = 0;
        #[cfg(target_arch = "x86_64")]
        if constants.vector_kernels && (two_terms == lanes || two_terms == 0) {
            let three_terms = two_terms == 0;
            let weights = [&w[0][..], &w[1][..], &w[2][..]];
            // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
            first_lane = unsafe {
                crate::kernel_avx2::batch_adams_bashforth(
                    coefficients,
                    rhs,
                    previous,
                    earlier,
                    weights,
                    three_terms,
                    lanes,
                )
            };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (constants, two_terms);
        for row in (0..coefficients.len()).step_by(lanes) {
            for k in first_lane..lanes {
                let at = row + k;
                coefficients[at] += weights[k].increment(rhs[at], previous[at], earlier[at]);
            }
        }
    }
    std::mem::swap(&mut segment.earlier_rhs_area, &mut segment.previous_rhs_area);
    std::mem::swap(&mut segment.earlier_rhs_velocity, &mut segment.previous_rhs_velocity);
    std::mem::swap(&mut segment.rhs_area, &mut segment.previous_rhs_area);
    std::mem::swap(&mut segment.rhs_velocity, &mut segment.previous_rhs_velocity);
}
