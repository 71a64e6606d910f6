//! The element kernel of [`crate::segment`] for the paper's b = 1, four elements at a time in
//! the lanes of 256-bit vectors (AVX2), chosen at run time where the processor has it.
//!
//! Every lane performs exactly the operations of the scalar kernel, in the same order, with no
//! fused multiply–add: the results are bit-for-bit those of the scalar kernel, so a run gives
//! the same numbers on every x86-64 machine (`tests/kernels.rs` checks this).

#![cfg(target_arch = "x86_64")]

use std::arch::x86_64::*;

use crate::batch_segment::{BatchSegment, LaneMask};
use crate::segment::{KernelConstants, SegmentMesh, SegmentState};

/// Whether this processor can run the vector kernel.
pub(crate) fn available() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

/// Four lanes gathered from `values[base + k·stride]`, k = 0 … 3.
#[inline(always)]
unsafe fn gather(values: &[f64], base: usize, stride: usize) -> __m256d {
    _mm256_set_pd(values[base + 3 * stride], values[base + 2 * stride], values[base + stride], values[base])
}

#[inline(always)]
unsafe fn scatter(values: &mut [f64], base: usize, stride: usize, lanes: __m256d) {
    let mut out = [0.0; 4];
    _mm256_storeu_pd(out.as_mut_ptr(), lanes);
    for (k, v) in out.iter().enumerate() {
        values[base + k * stride] = *v;
    }
}

/// The volume pass of a b = 1 segment in blocks of four elements; a last partial block is done
/// as the four last elements, overlapping the block before it (recomputing an element writes the
/// same values). Returns how many elements it did — all of them, or none for segments of fewer
/// than four — and whether all their traces are healthy.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn volume_blocks<const M: usize, const Q: usize>(
    mesh: &SegmentMesh,
    state: &mut SegmentState,
    constants: KernelConstants,
) -> (usize, bool) {
    let basis = &mesh.basis;
    let h = mesh.element_length_m;
    let half_h = _mm256_set1_pd(0.5 * h);
    let one = _mm256_set1_pd(1.0);
    let half = _mm256_set1_pd(0.5);
    let zero = _mm256_setzero_pd();
    let inverse_density = _mm256_set1_pd(constants.inverse_density);
    let friction = _mm256_set1_pd(-constants.friction_over_density);
    let n = mesh.elements;
    if n < 4 {
        return (0, true);
    }
    let mut healthy = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
    let SegmentState { area, velocity, rhs_area, rhs_velocity, traces, .. } = state;
    for block in 0..n.div_ceil(4) {
        let e = (4 * block).min(n - 4);
        let mut a = [zero; M];
        let mut u = [zero; M];
        for i in 0..M {
            a[i] = gather(area, e * M + i, M);
            u[i] = gather(velocity, e * M + i, M);
        }
        let mut mass_flux = [zero; Q];
        let mut momentum_flux = [zero; Q];
        let mut source = [zero; Q];
        for q in 0..Q {
            let mut aq = zero;
            let mut uq = zero;
            for i in 0..M {
                let phi = _mm256_set1_pd(basis.phi_by_mode[i][q]);
                aq = _mm256_add_pd(aq, _mm256_mul_pd(phi, a[i]));
                uq = _mm256_add_pd(uq, _mm256_mul_pd(phi, u[i]));
            }
            let inverse_area0 = gather(&mesh.inverse_area0, e * Q + q, Q);
            let stiffness = gather(&mesh.stiffness, e * Q + q, Q);
            let pressure0 = gather(&mesh.pressure0, e * Q + q, Q);
            let root = _mm256_sqrt_pd(_mm256_mul_pd(aq, inverse_area0));
            let pressure = _mm256_add_pd(pressure0, _mm256_mul_pd(stiffness, _mm256_sub_pd(root, one)));
            mass_flux[q] = _mm256_mul_pd(aq, uq);
            momentum_flux[q] =
                _mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(half, uq), uq), _mm256_mul_pd(pressure, inverse_density));
            source[q] = _mm256_div_pd(_mm256_mul_pd(friction, uq), aq);
        }
        let mut ra = [zero; M];
        let mut ru = [zero; M];
        for q in 0..Q {
            for i in 0..M {
                let dphi = _mm256_set1_pd(basis.weighted_dphi[q][i]);
                let wphi = _mm256_set1_pd(basis.weighted_phi[q][i]);
                ra[i] = _mm256_add_pd(ra[i], _mm256_mul_pd(dphi, mass_flux[q]));
                let flux_term = _mm256_mul_pd(dphi, momentum_flux[q]);
                let source_term = _mm256_mul_pd(_mm256_mul_pd(half_h, wphi), source[q]);
                ru[i] = _mm256_add_pd(ru[i], _mm256_add_pd(flux_term, source_term));
            }
        }
        for i in 0..M {
            let scale = _mm256_set1_pd(mesh.mode_scale[i]);
            scatter(rhs_area, e * M + i, M, _mm256_mul_pd(scale, ra[i]));
            scatter(rhs_velocity, e * M + i, M, _mm256_mul_pd(scale, ru[i]));
        }
        let (mut a_right, mut u_right, mut a_left, mut u_left) = (zero, zero, zero, zero);
        for i in 0..M {
            let sign = _mm256_set1_pd(if i % 2 == 0 { 1.0 } else { -1.0 });
            a_right = _mm256_add_pd(a_right, a[i]);
            u_right = _mm256_add_pd(u_right, u[i]);
            a_left = _mm256_add_pd(a_left, _mm256_mul_pd(sign, a[i]));
            u_left = _mm256_add_pd(u_left, _mm256_mul_pd(sign, u[i]));
        }
        // A > 0 on both sides and U finite (x − x = 0 only for finite x).
        let velocity_sum = _mm256_add_pd(u_left, u_right);
        let finite = _mm256_cmp_pd::<_CMP_EQ_OQ>(_mm256_sub_pd(velocity_sum, velocity_sum), zero);
        let positive =
            _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(a_left, zero), _mm256_cmp_pd::<_CMP_GT_OQ>(a_right, zero));
        healthy = _mm256_and_pd(healthy, _mm256_and_pd(finite, positive));
        scatter(&mut traces.left_area, e, 1, a_left);
        scatter(&mut traces.left_velocity, e, 1, u_left);
        scatter(&mut traces.right_area, e, 1, a_right);
        scatter(&mut traces.right_velocity, e, 1, u_right);
    }
    (n, _mm256_movemask_pd(healthy) == 0b1111)
}

/// The interior interface fluxes F*_j, j = 1 … n − 1, four interfaces at a time (the last block
/// overlapping the one before it); returns the first j not done — n, or 1 for segments with
/// fewer than four interior interfaces — and whether all states were physical. Mirrors
/// `segment::interface_flux` operation for operation (b = 1).
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn interface_blocks(
    mesh: &SegmentMesh,
    state: &mut SegmentState,
    constants: KernelConstants,
) -> (usize, bool) {
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_pd(1.0);
    let half = _mm256_set1_pd(0.5);
    let four = _mm256_set1_pd(4.0);
    let inverse_density = _mm256_set1_pd(constants.inverse_density);
    let interior = mesh.elements - 1;
    if interior < 4 {
        return (1, true);
    }
    let mut healthy = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
    let SegmentState { traces, flux_mass, flux_momentum, .. } = state;
    for block in 0..interior.div_ceil(4) {
        let j = 1 + (4 * block).min(interior - 4);
        let load = |values: &[f64], at: usize| _mm256_loadu_pd(values[at..at + 4].as_ptr());
        let area0 = load(&mesh.interface_area0, j);
        let inverse_area0 = load(&mesh.interface_inverse_area0, j);
        let c0 = load(&mesh.interface_wave_speed0, j);
        let inverse_c0 = load(&mesh.interface_inverse_wave_speed0, j);
        let pressure0 = load(&mesh.interface_pressure0, j);
        let stiffness = load(&mesh.interface_stiffness, j);
        let (left_area, left_velocity) = (load(&traces.right_area, j - 1), load(&traces.right_velocity, j - 1));
        let (right_area, right_velocity) = (load(&traces.left_area, j), load(&traces.left_velocity, j));
        // Ψ = 4(c − c0) with c = c0 (A/A0)^(1/4).
        let psi = |area: __m256d| {
            let c = _mm256_mul_pd(c0, _mm256_sqrt_pd(_mm256_sqrt_pd(_mm256_mul_pd(area, inverse_area0))));
            _mm256_mul_pd(four, _mm256_sub_pd(c, c0))
        };
        let forward = _mm256_add_pd(left_velocity, psi(left_area));
        let backward = _mm256_sub_pd(right_velocity, psi(right_area));
        let wave_speed = _mm256_add_pd(c0, _mm256_div_pd(_mm256_mul_pd(half, _mm256_sub_pd(forward, backward)), four));
        healthy = _mm256_and_pd(healthy, _mm256_cmp_pd::<_CMP_GT_OQ>(wave_speed, zero));
        let velocity = _mm256_mul_pd(half, _mm256_add_pd(forward, backward));
        let s = _mm256_mul_pd(wave_speed, inverse_c0);
        let s2 = _mm256_mul_pd(s, s);
        let area = _mm256_mul_pd(area0, _mm256_mul_pd(s2, s2));
        let pressure = _mm256_add_pd(pressure0, _mm256_mul_pd(stiffness, _mm256_sub_pd(_mm256_mul_pd(s, s), one)));
        let mass = _mm256_mul_pd(area, velocity);
        let momentum = _mm256_add_pd(
            _mm256_mul_pd(_mm256_mul_pd(half, velocity), velocity),
            _mm256_mul_pd(pressure, inverse_density),
        );
        _mm256_storeu_pd(flux_mass[j..j + 4].as_mut_ptr(), mass);
        _mm256_storeu_pd(flux_momentum[j..j + 4].as_mut_ptr(), momentum);
    }
    (mesh.elements, _mm256_movemask_pd(healthy) == 0b1111)
}

/// The volume pass of a batch ([`crate::batch_segment`]) in blocks of four lanes of one element
/// — lanes `0 … done`, `done` the lanes rounded down to a multiple of four — mirroring
/// [`volume_blocks`] operation for operation (b = 1). Returns `done` and the lanes whose traces
/// are unhealthy.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn batch_volume<const M: usize, const Q: usize>(
    segment: &mut BatchSegment,
    constants: KernelConstants,
) -> (usize, LaneMask) {
    let lanes = segment.lanes;
    let done = lanes - lanes % 4;
    let one = _mm256_set1_pd(1.0);
    let half = _mm256_set1_pd(0.5);
    let zero = _mm256_setzero_pd();
    let inverse_density = _mm256_set1_pd(constants.inverse_density);
    let friction = _mm256_set1_pd(-constants.friction_over_density);
    let load = |values: &[f64], at: usize| _mm256_loadu_pd(values[at..at + 4].as_ptr());
    let mut failed: LaneMask = 0;
    let BatchSegment {
        basis,
        inverse_area0,
        stiffness,
        pressure0,
        half_length,
        mode_scale,
        area,
        velocity,
        rhs_area,
        rhs_velocity,
        left_area,
        left_velocity,
        right_area,
        right_velocity,
        ..
    } = segment;
    let lane_elements = &segment.lane_elements;
    for k in (0..done).step_by(4) {
        let half_h = load(half_length, k);
        // Lanes whose element e is real (not padding): only they count in the health check.
        let counts = _mm256_set_epi64x(
            lane_elements[k + 3] as i64,
            lane_elements[k + 2] as i64,
            lane_elements[k + 1] as i64,
            lane_elements[k] as i64,
        );
        let mut unhealthy = zero;
        for e in 0..segment.elements {
            let real = _mm256_castsi256_pd(_mm256_cmpgt_epi64(counts, _mm256_set1_epi64x(e as i64)));
            let mut a = [zero; M];
            let mut u = [zero; M];
            for i in 0..M {
                a[i] = load(area, (e * M + i) * lanes + k);
                u[i] = load(velocity, (e * M + i) * lanes + k);
            }
            let mut mass_flux = [zero; Q];
            let mut momentum_flux = [zero; Q];
            let mut source = [zero; Q];
            for q in 0..Q {
                let mut aq = zero;
                let mut uq = zero;
                for i in 0..M {
                    let phi = _mm256_set1_pd(basis.phi_by_mode[i][q]);
                    aq = _mm256_add_pd(aq, _mm256_mul_pd(phi, a[i]));
                    uq = _mm256_add_pd(uq, _mm256_mul_pd(phi, u[i]));
                }
                let at = (e * Q + q) * lanes + k;
                let root = _mm256_sqrt_pd(_mm256_mul_pd(aq, load(inverse_area0, at)));
                let pressure =
                    _mm256_add_pd(load(pressure0, at), _mm256_mul_pd(load(stiffness, at), _mm256_sub_pd(root, one)));
                mass_flux[q] = _mm256_mul_pd(aq, uq);
                momentum_flux[q] =
                    _mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(half, uq), uq), _mm256_mul_pd(pressure, inverse_density));
                source[q] = _mm256_div_pd(_mm256_mul_pd(friction, uq), aq);
            }
            let mut ra = [zero; M];
            let mut ru = [zero; M];
            for q in 0..Q {
                for i in 0..M {
                    let dphi = _mm256_set1_pd(basis.weighted_dphi[q][i]);
                    let wphi = _mm256_set1_pd(basis.weighted_phi[q][i]);
                    ra[i] = _mm256_add_pd(ra[i], _mm256_mul_pd(dphi, mass_flux[q]));
                    let flux_term = _mm256_mul_pd(dphi, momentum_flux[q]);
                    let source_term = _mm256_mul_pd(_mm256_mul_pd(half_h, wphi), source[q]);
                    ru[i] = _mm256_add_pd(ru[i], _mm256_add_pd(flux_term, source_term));
                }
            }
            for i in 0..M {
                let scale = load(mode_scale, i * lanes + k);
                let at = (e * M + i) * lanes + k;
                _mm256_storeu_pd(rhs_area[at..at + 4].as_mut_ptr(), _mm256_mul_pd(scale, ra[i]));
                _mm256_storeu_pd(rhs_velocity[at..at + 4].as_mut_ptr(), _mm256_mul_pd(scale, ru[i]));
            }
            let (mut a_right, mut u_right, mut a_left, mut u_left) = (zero, zero, zero, zero);
            for i in 0..M {
                let sign = _mm256_set1_pd(if i % 2 == 0 { 1.0 } else { -1.0 });
                a_right = _mm256_add_pd(a_right, a[i]);
                u_right = _mm256_add_pd(u_right, u[i]);
                a_left = _mm256_add_pd(a_left, _mm256_mul_pd(sign, a[i]));
                u_left = _mm256_add_pd(u_left, _mm256_mul_pd(sign, u[i]));
            }
            let velocity_sum = _mm256_add_pd(u_left, u_right);
            let finite = _mm256_cmp_pd::<_CMP_EQ_OQ>(_mm256_sub_pd(velocity_sum, velocity_sum), zero);
            let positive =
                _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(a_left, zero), _mm256_cmp_pd::<_CMP_GT_OQ>(a_right, zero));
            unhealthy = _mm256_or_pd(unhealthy, _mm256_andnot_pd(_mm256_and_pd(finite, positive), real));
            let at = e * lanes + k;
            _mm256_storeu_pd(left_area[at..at + 4].as_mut_ptr(), a_left);
            _mm256_storeu_pd(left_velocity[at..at + 4].as_mut_ptr(), u_left);
            _mm256_storeu_pd(right_area[at..at + 4].as_mut_ptr(), a_right);
            _mm256_storeu_pd(right_velocity[at..at + 4].as_mut_ptr(), u_right);
        }
        failed |= (_mm256_movemask_pd(unhealthy) as LaneMask) << k;
    }
    (done, failed)
}

/// The interior interface fluxes of a batch's lanes `0 … done` (`done` the lanes rounded down to
/// a multiple of four), four lanes of one interface at a time, mirroring [`interface_blocks`]
/// (b = 1). Returns `done` and the lanes with an interface whose state is unphysical.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn batch_interfaces(segment: &mut BatchSegment, constants: KernelConstants) -> (usize, LaneMask) {
    let lanes = segment.lanes;
    let done = lanes - lanes % 4;
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_pd(1.0);
    let half = _mm256_set1_pd(0.5);
    let four = _mm256_set1_pd(4.0);
    let inverse_density = _mm256_set1_pd(constants.inverse_density);
    let load = |values: &[f64], at: usize| _mm256_loadu_pd(values[at..at + 4].as_ptr());
    let mut failed: LaneMask = 0;
    let lane_elements = &segment.lane_elements;
    for k in (0..done).step_by(4) {
        // Lanes whose interface j is interior (below their own outlet): only they count.
        let counts = _mm256_set_epi64x(
            lane_elements[k + 3] as i64,
            lane_elements[k + 2] as i64,
            lane_elements[k + 1] as i64,
            lane_elements[k] as i64,
        );
        let mut unhealthy = zero;
        for j in 1..segment.elements {
            let interior = _mm256_castsi256_pd(_mm256_cmpgt_epi64(counts, _mm256_set1_epi64x(j as i64)));
            let (at, before) = (j * lanes + k, (j - 1) * lanes + k);
            let area0 = load(&segment.interface_area0, at);
            let inverse_area0 = load(&segment.interface_inverse_area0, at);
            let c0 = load(&segment.interface_wave_speed0, at);
            let inverse_c0 = load(&segment.interface_inverse_wave_speed0, at);
            let pressure0 = load(&segment.interface_pressure0, at);
            let stiffness = load(&segment.interface_stiffness, at);
            let (left_area, left_velocity) = (load(&segment.right_area, before), load(&segment.right_velocity, before));
            let (right_area, right_velocity) = (load(&segment.left_area, at), load(&segment.left_velocity, at));
            let psi = |area: __m256d| {
                let c = _mm256_mul_pd(c0, _mm256_sqrt_pd(_mm256_sqrt_pd(_mm256_mul_pd(area, inverse_area0))));
                _mm256_mul_pd(four, _mm256_sub_pd(c, c0))
            };
            let forward = _mm256_add_pd(left_velocity, psi(left_area));
            let backward = _mm256_sub_pd(right_velocity, psi(right_area));
            let wave_speed =
                _mm256_add_pd(c0, _mm256_div_pd(_mm256_mul_pd(half, _mm256_sub_pd(forward, backward)), four));
            unhealthy =
                _mm256_or_pd(unhealthy, _mm256_andnot_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(wave_speed, zero), interior));
            let velocity = _mm256_mul_pd(half, _mm256_add_pd(forward, backward));
            let s = _mm256_mul_pd(wave_speed, inverse_c0);
            let s2 = _mm256_mul_pd(s, s);
            let area = _mm256_mul_pd(area0, _mm256_mul_pd(s2, s2));
            let pressure = _mm256_add_pd(pressure0, _mm256_mul_pd(stiffness, _mm256_sub_pd(_mm256_mul_pd(s, s), one)));
            let mass = _mm256_mul_pd(area, velocity);
            let momentum = _mm256_add_pd(
                _mm256_mul_pd(_mm256_mul_pd(half, velocity), velocity),
                _mm256_mul_pd(pressure, inverse_density),
            );
            _mm256_storeu_pd(segment.flux_mass[at..at + 4].as_mut_ptr(), mass);
            _mm256_storeu_pd(segment.flux_momentum[at..at + 4].as_mut_ptr(), momentum);
        }
        failed |= (_mm256_movemask_pd(unhealthy) as LaneMask) << k;
    }
    (done, failed)
}

/// rhs += (2i+1)/h · ((−1)^i F*_left − F*_right) for the lanes `0 … lanes − lanes % 4` of a
/// batch, four at a time, as `batch_segment::distribute_fluxes` does lane by lane (−x by its
/// sign bit, as the scalar negation). Returns the first lane not done.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn batch_distribute(segment: &mut BatchSegment) -> usize {
    let (m, lanes) = (segment.modes(), segment.lanes);
    let done = lanes - lanes % 4;
    let sign = _mm256_set1_pd(-0.0);
    let load = |values: &[f64], at: usize| _mm256_loadu_pd(values[at..at + 4].as_ptr());
    let BatchSegment { rhs_area, rhs_velocity, flux_mass, flux_momentum, mode_scale, .. } = segment;
    for e in 0..segment.elements {
        for k in (0..done).step_by(4) {
            let (left, right) = (e * lanes + k, (e + 1) * lanes + k);
            let (left_mass, right_mass) = (load(flux_mass, left), load(flux_mass, right));
            let (left_momentum, right_momentum) = (load(flux_momentum, left), load(flux_momentum, right));
            let even = (_mm256_sub_pd(left_mass, right_mass), _mm256_sub_pd(left_momentum, right_momentum));
            let odd = (
                _mm256_sub_pd(_mm256_xor_pd(left_mass, sign), right_mass),
                _mm256_sub_pd(_mm256_xor_pd(left_momentum, sign), right_momentum),
            );
            for i in 0..m {
                let (mass, momentum) = if i % 2 == 0 { even } else { odd };
                let scale = load(mode_scale, i * lanes + k);
                let at = (e * m + i) * lanes + k;
                let ra = _mm256_add_pd(load(rhs_area, at), _mm256_mul_pd(scale, mass));
                let ru = _mm256_add_pd(load(rhs_velocity, at), _mm256_mul_pd(scale, momentum));
                _mm256_storeu_pd(rhs_area[at..at + 4].as_mut_ptr(), ra);
                _mm256_storeu_pd(rhs_velocity[at..at + 4].as_mut_ptr(), ru);
            }
        }
    }
    done
}

/// c += w0·r + w1·r_prev (+ w2·r_earlier where `three_terms`), each lane with its own
/// weights, for the lanes `0 … lanes − lanes % 4` of rows of `lanes` values, as
/// `StepWeights::increment` computes it. Returns the first lane not done.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn batch_adams_bashforth(
    coefficients: &mut [f64],
    rhs: &[f64],
    previous: &[f64],
    earlier: &[f64],
    weights: [&[f64]; 3],
    three_terms: bool,
    lanes: usize,
) -> usize {
    let done = lanes - lanes % 4;
    let load = |values: &[f64], at: usize| _mm256_loadu_pd(values[at..at + 4].as_ptr());
    for k in (0..done).step_by(4) {
        let (w0, w1, w2) = (load(weights[0], k), load(weights[1], k), load(weights[2], k));
        for row in (0..coefficients.len()).step_by(lanes) {
            let at = row + k;
            let mut increment = _mm256_add_pd(_mm256_mul_pd(w0, load(rhs, at)), _mm256_mul_pd(w1, load(previous, at)));
            if three_terms {
                increment = _mm256_add_pd(increment, _mm256_mul_pd(w2, load(earlier, at)));
            }
            let c = _mm256_add_pd(load(coefficients, at), increment);
            _mm256_storeu_pd(coefficients[at..at + 4].as_mut_ptr(), c);
        }
    }
    done
}

/// ω = σU + Ψ(A) of four lanes at one segment end (b = 1), as `TubeLaw::characteristic_integral`
/// computes Ψ = 4(c0 (A/A0)^(1/4) − c0): from the traces `area`, the outward velocities
/// `outward`, and the end's c0 and 1/A0.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn batch_outgoing(
    area: [f64; 4],
    outward: [f64; 4],
    wave_speed0: [f64; 4],
    inverse_area0: [f64; 4],
) -> [f64; 4] {
    let load = |values: &[f64; 4]| _mm256_loadu_pd(values.as_ptr());
    let c0 = load(&wave_speed0);
    let c = _mm256_mul_pd(c0, _mm256_sqrt_pd(_mm256_sqrt_pd(_mm256_mul_pd(load(&area), load(&inverse_area0)))));
    let psi = _mm256_mul_pd(_mm256_set1_pd(4.0), _mm256_sub_pd(c, c0));
    let mut out = [0.0; 4];
    _mm256_storeu_pd(out.as_mut_ptr(), _mm256_add_pd(load(&outward), psi));
    out
}

/// F(A, U) = (AU, U²/2 + p(A)/ρ) of four lanes at one segment end (b = 1), as
/// `segment::physical_flux` with `TubeLaw::pressure`: p = P0 + β(√(A/A0) − 1), with each lane's
/// 1/A0, P0 and β at the end.
///
/// # Safety
/// The processor must support AVX2 ([`available`]).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn batch_end_flux(
    area: [f64; 4],
    velocity: [f64; 4],
    [inverse_area0, pressure0, stiffness]: [[f64; 4]; 3],
    inverse_density: f64,
) -> ([f64; 4], [f64; 4]) {
    let load = |values: &[f64; 4]| _mm256_loadu_pd(values.as_ptr());
    let (a, u) = (load(&area), load(&velocity));
    let root = _mm256_sqrt_pd(_mm256_mul_pd(a, load(&inverse_area0)));
    let pressure =
        _mm256_add_pd(load(&pressure0), _mm256_mul_pd(load(&stiffness), _mm256_sub_pd(root, _mm256_set1_pd(1.0))));
    let momentum = _mm256_add_pd(
        _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(0.5), u), u),
        _mm256_mul_pd(pressure, _mm256_set1_pd(inverse_density)),
    );
    let (mut mass_out, mut momentum_out) = ([0.0; 4], [0.0; 4]);
    _mm256_storeu_pd(mass_out.as_mut_ptr(), _mm256_mul_pd(a, u));
    _mm256_storeu_pd(momentum_out.as_mut_ptr(), momentum);
    (mass_out, momentum_out)
}
