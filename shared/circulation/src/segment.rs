//! One segment lowered for the solver: its elements, precomputed quadrature data, its modal
//! coefficients, and the element kernel of the weak form `eq:DGproblem`.
//!
//! On element e of length h with ξ ∈ [−1, 1], U^δ = Σ_i Û_i φ_i(ξ) and the weak form gives,
//! with the diagonal mass matrix M_ii = h/(2i + 1),
//!
//!   dÛ_i/dt = (2i+1)/h · [ Σ_q w_q F(ξ_q) φ_i'(ξ_q) − F*_r + (−1)^i F*_l + (h/2) Σ_q w_q S(ξ_q) φ_i(ξ_q) ],
//!
//! with F = (AU, U²/2 + p/ρ) and S = (0, −K_r U/(ρA)) of `eq:conservative_form`. Tapering needs
//! no extra source: p/ρ inside F carries the x-dependence of A0, c0 and P0.

use crate::legendre::{gauss_legendre, legendre_derivatives, legendre_values, quadrature_points_for_order};
use crate::multistep::StepWeights;
use crate::network::{Fluid, SegmentSpec};
use crate::tube_law::{TubeLaw, TubeLawExponent, WallReference};

pub(crate) const MAX_MODES: usize = 6;
pub(crate) const MAX_POINTS: usize = 8;

/// Basis values and weighted derivatives at the Gauss points of one polynomial order.
#[derive(Clone, Debug)]
pub(crate) struct BasisTables {
    pub modes: usize,
    pub points: usize,
    pub nodes: [f64; MAX_POINTS],
    /// φ_i(ξ_q), indexed [q][i].
    pub phi: [[f64; MAX_MODES]; MAX_POINTS],
    /// φ_i(ξ_q), indexed [i][q] (evaluation as a sum of vectors over the points).
    pub phi_by_mode: [[f64; MAX_POINTS]; MAX_MODES],
    /// w_q φ_i'(ξ_q), indexed [q][i] (projection as a sum of vectors over the modes).
    pub weighted_dphi: [[f64; MAX_MODES]; MAX_POINTS],
    /// w_q φ_i(ξ_q), indexed [q][i].
    pub weighted_phi: [[f64; MAX_MODES]; MAX_POINTS],
}

impl BasisTables {
    pub fn new(order: usize) -> Self {
        let modes = order + 1;
        let points = quadrature_points_for_order(order);
        let (x, w) = gauss_legendre(points);
        let mut tables = BasisTables {
            modes,
            points,
            nodes: [0.0; MAX_POINTS],
            phi: [[0.0; MAX_MODES]; MAX_POINTS],
            phi_by_mode: [[0.0; MAX_POINTS]; MAX_MODES],
            weighted_dphi: [[0.0; MAX_MODES]; MAX_POINTS],
            weighted_phi: [[0.0; MAX_MODES]; MAX_POINTS],
        };
        for q in 0..points {
            tables.nodes[q] = x[q];
            let values = legendre_values(order, x[q]);
            let derivatives = legendre_derivatives(order, x[q]);
            for i in 0..modes {
                tables.phi[q][i] = values[i];
                tables.phi_by_mode[i][q] = values[i];
                tables.weighted_dphi[q][i] = w[q] * derivatives[i];
                tables.weighted_phi[q][i] = w[q] * values[i];
            }
        }
        tables
    }
}

/// The geometry and wall of one segment at its quadrature points and element interfaces.
/// Immutable after lowering.
#[derive(Clone, Debug)]
pub(crate) struct SegmentMesh {
    pub order: usize,
    pub elements: usize,
    pub element_length_m: f64,
    pub exponent: TubeLawExponent,
    pub basis: BasisTables,
    /// 1/A0 at quadrature points, [e * points + q].
    pub inverse_area0: Vec<f64>,
    /// 2ρc0²/b at quadrature points.
    pub stiffness: Vec<f64>,
    /// P0 at quadrature points.
    pub pressure0: Vec<f64>,
    /// The tube law at the element interfaces x_j = j·h, j = 0 … elements.
    pub interface_laws: Vec<TubeLaw>,
    /// (2i + 1)/h, the inverse mass-matrix entries of the modes.
    pub mode_scale: [f64; MAX_MODES],
    /// The interface laws' constants as flat arrays, for the vector kernels: A0, 1/A0, c0, 1/c0,
    /// P0 and 2ρc0²/b at x_j.
    pub interface_area0: Vec<f64>,
    pub interface_inverse_area0: Vec<f64>,
    pub interface_wave_speed0: Vec<f64>,
    pub interface_inverse_wave_speed0: Vec<f64>,
    pub interface_pressure0: Vec<f64>,
    pub interface_stiffness: Vec<f64>,
}

impl SegmentMesh {
    pub fn new(spec: &SegmentSpec, fluid: &Fluid) -> Self {
        let basis = BasisTables::new(spec.order);
        let exponent = spec.exponent();
        let h = spec.length_m / spec.elements as f64;
        let points = basis.points;
        let law_at = |s: f64| law_of(spec, fluid, exponent, s);
        let mut inverse_area0 = Vec::with_capacity(spec.elements * points);
        let mut stiffness = Vec::with_capacity(spec.elements * points);
        let mut pressure0 = Vec::with_capacity(spec.elements * points);
        for e in 0..spec.elements {
            for q in 0..points {
                let x = (e as f64 + 0.5 * (basis.nodes[q] + 1.0)) * h;
                let law = law_at(x / spec.length_m);
                inverse_area0.push(1.0 / law.reference().area_m2);
                stiffness.push(law.stiffness_pa());
                pressure0.push(law.reference().pressure_pa);
            }
        }
        let interface_laws: Vec<TubeLaw> =
            (0..=spec.elements).map(|j| law_at(j as f64 / spec.elements as f64)).collect();
        let mut mode_scale = [0.0; MAX_MODES];
        for (i, scale) in mode_scale.iter_mut().enumerate().take(basis.modes) {
            *scale = (2 * i + 1) as f64 / h;
        }
        SegmentMesh {
            order: spec.order,
            elements: spec.elements,
            element_length_m: h,
            exponent,
            basis,
            inverse_area0,
            stiffness,
            pressure0,
            interface_area0: interface_laws.iter().map(|l: &TubeLaw| l.reference().area_m2).collect(),
            interface_inverse_area0: interface_laws.iter().map(|l| 1.0 / l.reference().area_m2).collect(),
            interface_wave_speed0: interface_laws.iter().map(|l| l.reference().wave_speed_m_s).collect(),
            interface_inverse_wave_speed0: interface_laws.iter().map(|l| 1.0 / l.reference().wave_speed_m_s).collect(),
            interface_pressure0: interface_laws.iter().map(|l| l.reference().pressure_pa).collect(),
            interface_stiffness: interface_laws.iter().map(|l| l.stiffness_pa()).collect(),
            interface_laws,
            mode_scale,
        }
    }

    pub fn modes(&self) -> usize {
        self.basis.modes
    }

    /// The tube law at relative position s ∈ [0, 1] (the exact geometry, not its projection).
    pub fn law_at(&self, spec: &SegmentSpec, fluid: &Fluid, s: f64) -> TubeLaw {
        law_of(spec, fluid, self.exponent, s)
    }

    /// The element holding relative position s and the local coordinate ξ there.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let x = s.clamp(0.0, 1.0) * self.elements as f64;
        let element = (x.floor() as usize).min(self.elements - 1);
        (element, 2.0 * (x - element as f64) - 1.0)
    }
}

fn law_of(spec: &SegmentSpec, fluid: &Fluid, exponent: TubeLawExponent, s: f64) -> TubeLaw {
    let radius = spec.radius_at(s);
    let reference = WallReference {
        area_m2: std::f64::consts::PI * radius * radius,
        wave_speed_m_s: spec.wall.reference_wave_speed(radius, s, fluid.density_kg_m3),
        pressure_pa: spec.reference_pressure_pa,
    };
    TubeLaw::new(reference, exponent, fluid.density_kg_m3)
}

/// Traces of A and U at the two ends of every element, filled by the volume pass.
#[derive(Clone, Debug, Default)]
pub(crate) struct Traces {
    pub left_area: Vec<f64>,
    pub left_velocity: Vec<f64>,
    pub right_area: Vec<f64>,
    pub right_velocity: Vec<f64>,
}

/// The modal coefficients of A and U on every element of one segment, with the right-hand
/// sides of this step and the last (for Adams–Bashforth).
#[derive(Clone, Debug)]
pub(crate) struct SegmentState {
    pub area: Vec<f64>,
    pub velocity: Vec<f64>,
    pub rhs_area: Vec<f64>,
    pub rhs_velocity: Vec<f64>,
    pub previous_rhs_area: Vec<f64>,
    pub previous_rhs_velocity: Vec<f64>,
    /// The right-hand sides two steps back (AB3).
    pub earlier_rhs_area: Vec<f64>,
    pub earlier_rhs_velocity: Vec<f64>,
    pub traces: Traces,
    /// The upwind fluxes F*_j at the interfaces x_j, j = 0 … elements (both segment ends included).
    pub flux_mass: Vec<f64>,
    pub flux_momentum: Vec<f64>,
}

impl SegmentState {
    pub fn new(mesh: &SegmentMesh) -> Self {
        let n = mesh.elements * mesh.modes();
        let zeros = vec![0.0; n];
        let traces = vec![0.0; mesh.elements];
        SegmentState {
            area: zeros.clone(),
            velocity: zeros.clone(),
            rhs_area: zeros.clone(),
            rhs_velocity: zeros.clone(),
            previous_rhs_area: zeros.clone(),
            previous_rhs_velocity: zeros.clone(),
            earlier_rhs_area: zeros.clone(),
            earlier_rhs_velocity: zeros,
            traces: Traces {
                left_area: traces.clone(),
                left_velocity: traces.clone(),
                right_area: traces.clone(),
                right_velocity: traces,
            },
            flux_mass: vec![0.0; mesh.elements + 1],
            flux_momentum: vec![0.0; mesh.elements + 1],
        }
    }

    /// A and U at local coordinate ξ of element `element`.
    pub fn evaluate(&self, mesh: &SegmentMesh, element: usize, xi: f64) -> (f64, f64) {
        let values = legendre_values(mesh.order, xi);
        let m = mesh.modes();
        let a = &self.area[element * m..(element + 1) * m];
        let u = &self.velocity[element * m..(element + 1) * m];
        let area = a.iter().zip(&values).map(|(c, v)| c * v).sum();
        let velocity = u.iter().zip(&values).map(|(c, v)| c * v).sum();
        (area, velocity)
    }

    /// The volume of blood in the segment: Σ_e h·Â_0 (the mean of A times the length).
    pub fn volume(&self, mesh: &SegmentMesh) -> f64 {
        let m = mesh.modes();
        (0..mesh.elements).map(|e| self.area[e * m]).sum::<f64>() * mesh.element_length_m
    }
}

/// Physical constants the kernels need, precomputed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KernelConstants {
    pub inverse_density: f64,
    /// K_r/ρ with S₂ = −(K_r/ρ)·U/A.
    pub friction_over_density: f64,
    /// Use the vector kernels (set only where the processor has them).
    pub vector_kernels: bool,
}

/// The volume pass: volume and source integrals into the right-hand sides, and the traces.
/// Returns false if any trace is non-finite or has A ≤ 0.
pub(crate) fn volume_pass(mesh: &SegmentMesh, state: &mut SegmentState, constants: KernelConstants) -> bool {
    match (mesh.order, mesh.exponent) {
        (1, TubeLawExponent::One) => sqrt_law_pass::<2, 3>(mesh, state, constants),
        (2, TubeLawExponent::One) => sqrt_law_pass::<3, 4>(mesh, state, constants),
        (3, TubeLawExponent::One) => sqrt_law_pass::<4, 5>(mesh, state, constants),
        (4, TubeLawExponent::One) => sqrt_law_pass::<5, 6>(mesh, state, constants),
        (5, TubeLawExponent::One) => sqrt_law_pass::<6, 8>(mesh, state, constants),
        (1, e) => volume_kernel::<2, 3, _>(mesh, state, constants, e, 0),
        (2, e) => volume_kernel::<3, 4, _>(mesh, state, constants, e, 0),
        (3, e) => volume_kernel::<4, 5, _>(mesh, state, constants, e, 0),
        (4, e) => volume_kernel::<5, 6, _>(mesh, state, constants, e, 0),
        (5, e) => volume_kernel::<6, 8, _>(mesh, state, constants, e, 0),
        (order, _) => unreachable!("order {order} was rejected by validation"),
    }
}

/// The b = 1 pass: blocks of four elements in vector lanes where the processor allows, the
/// remainder (or everything) by the scalar kernel. Both give bit-identical results.
#[inline(always)]
fn sqrt_law_pass<const M: usize, const Q: usize>(
    mesh: &SegmentMesh,
    state: &mut SegmentState,
    constants: KernelConstants,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if constants.vector_kernels {
        // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
        let (done, healthy) = unsafe { crate::kernel_avx2::volume_blocks::<M, Q>(mesh, state, constants) };
        return volume_kernel::<M, Q, SqrtLaw>(mesh, state, constants, SqrtLaw, done) && healthy;
    }
    volume_kernel::<M, Q, SqrtLaw>(mesh, state, constants, SqrtLaw, 0)
}

/// (A/A0)^(b/2) as the kernels need it.
pub(crate) trait PowHalfB: Copy {
    fn pow_half_b(self, ratio: f64) -> f64;
}

/// The paper's b = 1: a square root.
#[derive(Clone, Copy)]
pub(crate) struct SqrtLaw;

impl PowHalfB for SqrtLaw {
    #[inline(always)]
    fn pow_half_b(self, ratio: f64) -> f64 {
        ratio.sqrt()
    }
}

impl PowHalfB for TubeLawExponent {
    #[inline(always)]
    fn pow_half_b(self, ratio: f64) -> f64 {
        TubeLawExponent::pow_half_b(self, ratio)
    }
}

#[inline(always)]
fn volume_kernel<const M: usize, const Q: usize, L: PowHalfB>(
    mesh: &SegmentMesh,
    state: &mut SegmentState,
    constants: KernelConstants,
    law: L,
    first_element: usize,
) -> bool {
    debug_assert_eq!(mesh.basis.modes, M);
    debug_assert_eq!(mesh.basis.points, Q);
    let basis = &mesh.basis;
    let h = mesh.element_length_m;
    let half_h = 0.5 * h;
    let mut scale = [0.0; M];
    for (i, s) in scale.iter_mut().enumerate() {
        *s = (2 * i + 1) as f64 / h;
    }
    let mut healthy = true;
    let SegmentState { area, velocity, rhs_area, rhs_velocity, traces, .. } = state;
    for e in first_element..mesh.elements {
        let a: &[f64; M] = area[e * M..(e + 1) * M].try_into().unwrap();
        let u: &[f64; M] = velocity[e * M..(e + 1) * M].try_into().unwrap();
        let wall: ElementWall<Q> = ElementWall {
            inverse_area0: mesh.inverse_area0[e * Q..(e + 1) * Q].try_into().unwrap(),
            stiffness: mesh.stiffness[e * Q..(e + 1) * Q].try_into().unwrap(),
            pressure0: mesh.pressure0[e * Q..(e + 1) * Q].try_into().unwrap(),
        };
        let out = volume_element::<M, Q, _>(basis, a, u, &wall, half_h, &scale, constants, law);
        rhs_area[e * M..(e + 1) * M].copy_from_slice(&out.rhs_area);
        rhs_velocity[e * M..(e + 1) * M].copy_from_slice(&out.rhs_velocity);
        healthy &= out.healthy();
        traces.left_area[e] = out.left_area;
        traces.left_velocity[e] = out.left_velocity;
        traces.right_area[e] = out.right_area;
        traces.right_velocity[e] = out.right_velocity;
    }
    healthy
}

/// The wall of one element at its quadrature points: 1/A0, 2ρc0²/b and P0.
pub(crate) struct ElementWall<const Q: usize> {
    pub inverse_area0: [f64; Q],
    pub stiffness: [f64; Q],
    pub pressure0: [f64; Q],
}

/// What the volume integrals of one element give: its right-hand sides and its traces.
pub(crate) struct ElementVolume<const M: usize> {
    pub rhs_area: [f64; M],
    pub rhs_velocity: [f64; M],
    pub left_area: f64,
    pub left_velocity: f64,
    pub right_area: f64,
    pub right_velocity: f64,
}

impl<const M: usize> ElementVolume<M> {
    /// A > 0 at both ends and U finite.
    #[inline(always)]
    pub fn healthy(&self) -> bool {
        self.left_area > 0.0 && self.right_area > 0.0 && (self.left_velocity + self.right_velocity).is_finite()
    }
}

/// The weak form's volume and source integrals on one element (coefficients `a`, `u`), with
/// `half_h` = h/2 and `scale` = (2i+1)/h: the one scalar definition, which the single-subject
/// and the batch kernels share and the vector kernels mirror operation for operation.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn volume_element<const M: usize, const Q: usize, L: PowHalfB>(
    basis: &BasisTables,
    a: &[f64; M],
    u: &[f64; M],
    wall: &ElementWall<Q>,
    half_h: f64,
    scale: &[f64; M],
    constants: KernelConstants,
    law: L,
) -> ElementVolume<M> {
    // A and U at the Gauss points: Σ_i Û_i φ_i(ξ_q), as a sum of vectors over the points.
    let mut aq = [0.0; Q];
    let mut uq = [0.0; Q];
    for i in 0..M {
        for q in 0..Q {
            aq[q] += basis.phi_by_mode[i][q] * a[i];
            uq[q] += basis.phi_by_mode[i][q] * u[i];
        }
    }
    // The flux F = (AU, U²/2 + p/ρ) and the friction S₂ = −(K_r/ρ) U/A at the points.
    let mut mass_flux = [0.0; Q];
    let mut momentum_flux = [0.0; Q];
    let mut source = [0.0; Q];
    for q in 0..Q {
        let pressure = wall.pressure0[q] + wall.stiffness[q] * (law.pow_half_b(aq[q] * wall.inverse_area0[q]) - 1.0);
        mass_flux[q] = aq[q] * uq[q];
        momentum_flux[q] = 0.5 * uq[q] * uq[q] + pressure * constants.inverse_density;
        source[q] = -constants.friction_over_density * uq[q] / aq[q];
    }
    // Projection on the test functions: (2i+1)/h [Σ_q w_q F φ_i' + (h/2) Σ_q w_q S φ_i].
    let mut ra = [0.0; M];
    let mut ru = [0.0; M];
    for q in 0..Q {
        for i in 0..M {
            ra[i] += basis.weighted_dphi[q][i] * mass_flux[q];
            ru[i] += basis.weighted_dphi[q][i] * momentum_flux[q] + half_h * basis.weighted_phi[q][i] * source[q];
        }
    }
    let mut out = ElementVolume {
        rhs_area: [0.0; M],
        rhs_velocity: [0.0; M],
        left_area: 0.0,
        left_velocity: 0.0,
        right_area: 0.0,
        right_velocity: 0.0,
    };
    for i in 0..M {
        out.rhs_area[i] = scale[i] * ra[i];
        out.rhs_velocity[i] = scale[i] * ru[i];
    }
    for i in 0..M {
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        out.right_area += a[i];
        out.right_velocity += u[i];
        out.left_area += sign * a[i];
        out.left_velocity += sign * u[i];
    }
    out
}

/// The sign of an end's flux in mode i of its end element's right-hand side: (−1)^i at the
/// inlet (the left end of element 0), −1 at the outlet (the right end of the last).
#[inline(always)]
pub(crate) fn end_flux_sign(inlet: bool, mode: usize) -> f64 {
    if !inlet || mode % 2 == 1 {
        -1.0
    } else {
        1.0
    }
}

/// The physical flux F(A, U) = (AU, U²/2 + p(A)/ρ).
#[inline(always)]
pub(crate) fn physical_flux(law: &TubeLaw, area: f64, velocity: f64, inverse_density: f64) -> (f64, f64) {
    (area * velocity, 0.5 * velocity * velocity + law.pressure(area) * inverse_density)
}

/// The upwind flux between two elements of one segment from `eq:Wfb_condition`: the forward
/// characteristic from the left, the backward one from the right, solved in closed form in the
/// wave speed, c* = c0 + b(W_f − W_b)/8 and U* = (W_f + W_b)/2, then F* = F(A(c*), U*).
/// `None` if the state would have c* ≤ 0.
#[inline(always)]
pub(crate) fn interface_flux(
    law: &TubeLaw,
    left: (f64, f64),
    right: (f64, f64),
    inverse_density: f64,
) -> Option<(f64, f64)> {
    let forward = law.forward_characteristic(left.0, left.1);
    let backward = law.backward_characteristic(right.0, right.1);
    let wave_speed = law.wave_speed_at_characteristic_integral(0.5 * (forward - backward));
    if !(wave_speed > 0.0) {
        return None;
    }
    let velocity = 0.5 * (forward + backward);
    let area = law.area_at_wave_speed(wave_speed);
    let pressure = law.pressure_at_wave_speed(wave_speed);
    Some((area * velocity, 0.5 * velocity * velocity + pressure * inverse_density))
}

/// The interface pass: the upwind fluxes F*_j at every interface x_j (the two segment ends are
/// given by the couplings), then −F*_r and (−1)^i F*_l into each element's right-hand side.
/// Returns false if an interior interface has no state.
pub(crate) fn interface_pass(
    mesh: &SegmentMesh,
    state: &mut SegmentState,
    inlet_flux: (f64, f64),
    outlet_flux: (f64, f64),
    constants: KernelConstants,
) -> bool {
    let n = mesh.elements;
    state.flux_mass[0] = inlet_flux.0;
    state.flux_momentum[0] = inlet_flux.1;
    state.flux_mass[n] = outlet_flux.0;
    state.flux_momentum[n] = outlet_flux.1;
    let healthy = interior_fluxes(mesh, state, constants);
    match mesh.modes() {
        2 => distribute_fluxes::<2>(mesh, state),
        3 => distribute_fluxes::<3>(mesh, state),
        4 => distribute_fluxes::<4>(mesh, state),
        5 => distribute_fluxes::<5>(mesh, state),
        6 => distribute_fluxes::<6>(mesh, state),
        modes => unreachable!("{modes} modes were rejected by validation"),
    }
    healthy
}

/// F*_j for j = 1 … elements − 1, into the state's flux arrays.
fn interior_fluxes(mesh: &SegmentMesh, state: &mut SegmentState, constants: KernelConstants) -> bool {
    let mut first = 1;
    let mut healthy = true;
    #[cfg(target_arch = "x86_64")]
    if constants.vector_kernels && mesh.exponent == TubeLawExponent::One {
        // SAFETY: `vector_kernels` is only set where `kernel_avx2::available()` said so.
        let (done, ok) = unsafe { crate::kernel_avx2::interface_blocks(mesh, state, constants) };
        first = done;
        healthy = ok;
    }
    let SegmentState { traces, flux_mass, flux_momentum, .. } = state;
    for j in first..mesh.elements {
        let law = &mesh.interface_laws[j];
        let left = (traces.right_area[j - 1], traces.right_velocity[j - 1]);
        let right = (traces.left_area[j], traces.left_velocity[j]);
        let flux = interface_flux(law, left, right, constants.inverse_density).unwrap_or_else(|| {
            healthy = false;
            (f64::NAN, f64::NAN)
        });
        flux_mass[j] = flux.0;
        flux_momentum[j] = flux.1;
    }
    healthy
}

/// rhs_{e,i} += (2i+1)/h · ((−1)^i F*_e − F*_{e+1}).
#[inline(always)]
fn distribute_fluxes<const M: usize>(mesh: &SegmentMesh, state: &mut SegmentState) {
    let scale: [f64; M] = mesh.mode_scale[..M].try_into().unwrap();
    let SegmentState { rhs_area, rhs_velocity, flux_mass, flux_momentum, .. } = state;
    for e in 0..mesh.elements {
        let ra: &mut [f64; M] = (&mut rhs_area[e * M..(e + 1) * M]).try_into().unwrap();
        let ru: &mut [f64; M] = (&mut rhs_velocity[e * M..(e + 1) * M]).try_into().unwrap();
        let (left_mass, right_mass) = (flux_mass[e], flux_mass[e + 1]);
        let (left_momentum, right_momentum) = (flux_momentum[e], flux_momentum[e + 1]);
        for i in 0..M {
            let (mass, momentum) = if i % 2 == 0 {
                (left_mass - right_mass, left_momentum - right_momentum)
            } else {
                (-left_mass - right_mass, -left_momentum - right_momentum)
            };
            ra[i] += scale[i] * mass;
            ru[i] += scale[i] * momentum;
        }
    }
}

/// Adams–Bashforth, c ← c + Δt Σ_j β_j r^{n−j} (`multistep.rs`), then the right-hand sides
/// move one step back.
pub(crate) fn adams_bashforth_update(state: &mut SegmentState, weights: &StepWeights) {
    let SegmentState {
        area,
        velocity,
        rhs_area,
        rhs_velocity,
        previous_rhs_area,
        previous_rhs_velocity,
        earlier_rhs_area,
        earlier_rhs_velocity,
        ..
    } = state;
    for (coefficients, rhs, previous, earlier) in [
        (area, &*rhs_area, &*previous_rhs_area, &*earlier_rhs_area),
        (velocity, &*rhs_velocity, &*previous_rhs_velocity, &*earlier_rhs_velocity),
    ] {
        if weights.scaled[2] == 0.0 {
            for (c, (r, r_prev)) in coefficients.iter_mut().zip(rhs.iter().zip(previous)) {
                *c += weights.scaled[0] * r + weights.scaled[1] * r_prev;
            }
        } else {
            for ((c, r), (r_prev, r_earlier)) in coefficients.iter_mut().zip(rhs).zip(previous.iter().zip(earlier)) {
                *c += weights.increment(*r, *r_prev, *r_earlier);
            }
        }
    }
    std::mem::swap(&mut state.earlier_rhs_area, &mut state.previous_rhs_area);
    std::mem::swap(&mut state.earlier_rhs_velocity, &mut state.previous_rhs_velocity);
    std::mem::swap(&mut state.rhs_area, &mut state.previous_rhs_area);
    std::mem::swap(&mut state.rhs_velocity, &mut state.previous_rhs_velocity);
}
