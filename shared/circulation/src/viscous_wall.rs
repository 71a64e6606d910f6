//! A viscoelastic (Kelvin–Voigt) wall: the option of Mynard & Smolich (2015), whose arteries have
//! one, and which the paper drops ("Numerical model": b = 1, no wall viscosity). The pressure is
//!
//!   p = p_e(A) + Γ/(A0 √A) · ∂A/∂t,   Γ(x) = b0 + b1/D0(x),
//!
//! with p_e the elastic tube law of `tube_law.rs` and D0 the reference diameter (MS2015's
//! b0 = 400 g/s and b1 = 100 g·cm/s, as PWDB's code states them; docs/model.md).
//!
//! By operator splitting (Lie): after each of a segment's steps of the elastic weak form, the
//! viscous part of the momentum equation is solved over the same Δt with A held (the viscous
//! pressure does not enter the mass equation, and ∂A/∂t = −∂Q/∂x):
//!
//!   ρ ∂U/∂t = ∂/∂x( g ∂Q/∂x ),   g = Γ/(A0 √A),   Q = A U,
//!
//! that is, for Q at fixed A, ∂Q/∂t = (A/ρ) ∂/∂x(g ∂Q/∂x): a diffusion of the flow with
//! diffusivity A g/ρ ≈ Γ/(ρ √A0), stiffness-independent and large in small arteries (≈ 0.3 m²/s in
//! a radial artery), so it is taken implicitly. Per step:
//! - Q_k = A_k U_k at the segment's quadrature points x_k, all elements in order;
//! - backward Euler of a conservative three-point finite-volume scheme on those points, with
//!   the faces half-way between points and g at a face the mean of its two points'. The viscous
//!   flux g ∂Q/∂x is −p_v, and it is zero at both ends of the segment: the couplings (junctions,
//!   beds, the heart, valves) stay elastic, so the viscous pressure is not carried across them;
//! - one tridiagonal solve (Thomas: the matrix is an M-matrix, strictly diagonally dominant);
//! - the change of U at the points, ΔQ_k / A_k, is projected onto each element's modes
//!   (L2, by the element's Gauss quadrature) and added to the coefficients.
//!
//! An elastic segment has no step at all. The step conserves Σ_k V_k ρ ΔU_k over the finite
//! volumes V_k to round-off (the continuous one conserves ∫ρU, as p_v = 0 at both ends) and
//! dissipates: backward Euler of a symmetric negative semi-definite operator in the V_k/A_k-
//! weighted inner product. The splitting is first order in Δt and the finite volumes second order in the point
//! spacing; the elastic part keeps its own orders (tests in `tests/viscous_wall.rs`).

use crate::network::{SegmentSpec, WallViscosity};
use crate::segment::{SegmentMesh, SegmentState};

/// One segment's viscous step: the fixed data at its quadrature points and the scratch of the
/// solve, allocated once (a time step allocates nothing).
#[derive(Clone, Debug)]
pub(crate) struct ViscousWall {
    /// Γ(x_k)/A0(x_k) at the quadrature points, kg/(s·m²).
    gamma_over_area0: Vec<f64>,
    /// 1 / (x_{k+1} − x_k) between consecutive points.
    inverse_spacing: Vec<f64>,
    /// The control volume of each point: from the face before it to the face after it (the
    /// segment's ends for the first and last point).
    volumes: Vec<f64>,
    area: Vec<f64>,
    flow: Vec<f64>,
    /// g = Γ/(A0 √A) at the points.
    g: Vec<f64>,
    lower: Vec<f64>,
    diagonal: Vec<f64>,
    upper: Vec<f64>,
    /// The right-hand side, then the solution, of the tridiagonal system.
    solution: Vec<f64>,
}

impl ViscousWall {
    /// The step of a segment with `viscosity`; `None` for an elastic one (no viscosity, or both
    /// constants zero).
    pub fn new(spec: &SegmentSpec, mesh: &SegmentMesh) -> Option<ViscousWall> {
        let viscosity: WallViscosity = spec.wall_viscosity?;
        if viscosity.b0_kg_s == 0.0 && viscosity.b1_kg_m_s == 0.0 {
            return None;
        }
        let points = mesh.basis.points;
        let n = mesh.elements * points;
        let h = mesh.element_length_m;
        let mut positions = Vec::with_capacity(n);
        let mut gamma_over_area0 = Vec::with_capacity(n);
        for e in 0..mesh.elements {
            for q in 0..points {
                let x = (e as f64 + 0.5 * (mesh.basis.nodes[q] + 1.0)) * h;
                let diameter = 2.0 * spec.radius_at(x / spec.length_m);
                let gamma = viscosity.b0_kg_s + viscosity.b1_kg_m_s / diameter;
                positions.push(x);
                gamma_over_area0.push(gamma * mesh.inverse_area0[e * points + q]);
            }
        }
        let inverse_spacing: Vec<f64> = positions.windows(2).map(|pair| 1.0 / (pair[1] - pair[0])).collect();
        let faces: Vec<f64> = std::iter::once(0.0)
            .chain(positions.windows(2).map(|pair| 0.5 * (pair[0] + pair[1])))
            .chain(std::iter::once(spec.length_m))
            .collect();
        let volumes = faces.windows(2).map(|pair| pair[1] - pair[0]).collect();
        Some(ViscousWall {
            gamma_over_area0,
            inverse_spacing,
            volumes,
            area: vec![0.0; n],
            flow: vec![0.0; n],
            g: vec![0.0; n],
            lower: vec![0.0; n],
            diagonal: vec![0.0; n],
            upper: vec![0.0; n],
            solution: vec![0.0; n],
        })
    }

    /// The viscous part of one step of length `dt`, applied to the segment's coefficients.
    /// Returns false, changing nothing, if an area at a point is not positive and finite (the
    /// elastic step's own checks report where).
    pub fn step(&mut self, mesh: &SegmentMesh, state: &mut SegmentState, dt: f64, density: f64) -> bool {
        let m = mesh.modes();
        let points = mesh.basis.points;
        let n = self.area.len();
        for e in 0..mesh.elements {
            let coefficients = e * m..(e + 1) * m;
            let (area_modes, velocity_modes) = (&state.area[coefficients.clone()], &state.velocity[coefficients]);
            for q in 0..points {
                let phi = &mesh.basis.phi[q];
                let area: f64 = (0..m).map(|i| area_modes[i] * phi[i]).sum();
                let velocity: f64 = (0..m).map(|i| velocity_modes[i] * phi[i]).sum();
                if !(area.is_finite() && area > 0.0 && velocity.is_finite()) {
                    return false;
                }
                let k = e * points + q;
                self.area[k] = area;
                self.flow[k] = area * velocity;
                self.g[k] = self.gamma_over_area0[k] / area.sqrt();
            }
        }
        // Face coefficients g/Δx, then the rows of (I − Δt L) Q_new = Q_old with
        // (L Q)_k = A_k/(ρ V_k) · [a_{k+½}(Q_{k+1} − Q_k) − a_{k−½}(Q_k − Q_{k−1})].
        let mut before = 0.0;
        for k in 0..n {
            // a_{k+½} = ½(g_k + g_{k+1}) / (x_{k+1} − x_k).
            let after = if k + 1 < n { 0.5 * (self.g[k] + self.g[k + 1]) * self.inverse_spacing[k] } else { 0.0 };
            let r = dt * self.area[k] / (density * self.volumes[k]);
            self.lower[k] = -r * before;
            self.upper[k] = -r * after;
            self.diagonal[k] = 1.0 + r * (before + after);
            self.solution[k] = self.flow[k];
            before = after;
        }
        // Thomas: forward elimination (upper becomes the modified super-diagonal), back
        // substitution.
        for k in 0..n {
            if k > 0 {
                let factor = self.lower[k];
                self.diagonal[k] -= factor * self.upper[k - 1];
                self.solution[k] -= factor * self.solution[k - 1];
            }
            let inverse = 1.0 / self.diagonal[k];
            self.upper[k] *= inverse;
            self.solution[k] *= inverse;
        }
        for k in (0..n.saturating_sub(1)).rev() {
            self.solution[k] -= self.upper[k] * self.solution[k + 1];
        }
        // ΔU at the points (into `flow`), projected onto the modes:
        // ΔÛ_i = (2i+1)/2 Σ_q w_q φ_i(ξ_q) ΔU(ξ_q).
        for k in 0..n {
            self.flow[k] = (self.solution[k] - self.flow[k]) / self.area[k];
        }
        for e in 0..mesh.elements {
            let change = &self.flow[e * points..(e + 1) * points];
            for i in 0..m {
                let projection: f64 = (0..points).map(|q| mesh.basis.weighted_phi[q][i] * change[q]).sum();
                state.velocity[e * m + i] += 0.5 * (2 * i + 1) as f64 * projection;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{Fluid, WallLaw};

    const DENSITY: f64 = 1060.0;

    fn radial(viscosity: Option<WallViscosity>, elements: usize, order: usize) -> (SegmentSpec, SegmentMesh) {
        let mut spec =
            SegmentSpec::new("radial", 0.2, 1.3e-3, 1.1e-3, WallLaw::WaveSpeed { inlet_m_s: 8.0, outlet_m_s: 8.5 });
        spec.elements = elements;
        spec.order = order;
        spec.wall_viscosity = viscosity;
        let fluid = Fluid::blood();
        let mesh = SegmentMesh::new(&spec, &fluid);
        (spec, mesh)
    }

    const MS2015: WallViscosity = WallViscosity { b0_kg_s: 0.4, b1_kg_m_s: 1e-3 };

    /// A state at its reference area with a velocity profile `u(x)` projected onto the modes.
    fn state_with(mesh: &SegmentMesh, spec: &SegmentSpec, u: impl Fn(f64) -> f64) -> SegmentState {
        let mut state = SegmentState::new(mesh);
        let m = mesh.modes();
        let h = mesh.element_length_m;
        for e in 0..mesh.elements {
            for i in 0..m {
                let (mut area, mut velocity) = (0.0, 0.0);
                for q in 0..mesh.basis.points {
                    let x = (e as f64 + 0.5 * (mesh.basis.nodes[q] + 1.0)) * h;
                    let r = spec.radius_at(x / spec.length_m);
                    area += mesh.basis.weighted_phi[q][i] * std::f64::consts::PI * r * r;
                    velocity += mesh.basis.weighted_phi[q][i] * u(x);
                }
                state.area[e * m + i] = 0.5 * (2 * i + 1) as f64 * area;
                state.velocity[e * m + i] = 0.5 * (2 * i + 1) as f64 * velocity;
            }
        }
        state
    }

    /// ∫ρ U dx by each element's quadrature.
    fn momentum(mesh: &SegmentMesh, state: &SegmentState) -> f64 {
        let m = mesh.modes();
        let mut total = 0.0;
        for e in 0..mesh.elements {
            for q in 0..mesh.basis.points {
                let u: f64 = (0..m).map(|i| state.velocity[e * m + i] * mesh.basis.phi[q][i]).sum();
                let weight: f64 = mesh.basis.weighted_phi[q][0];
                total += DENSITY * 0.5 * mesh.element_length_m * weight * u;
            }
        }
        total
    }

    #[test]
    fn an_elastic_segment_has_no_viscous_step_and_zero_constants_are_elastic() {
        let (spec, mesh) = radial(None, 10, 3);
        assert!(ViscousWall::new(&spec, &mesh).is_none());
        let (spec, mesh) = radial(Some(WallViscosity { b0_kg_s: 0.0, b1_kg_m_s: 0.0 }), 10, 3);
        assert!(ViscousWall::new(&spec, &mesh).is_none());
    }

    #[test]
    fn a_uniform_flow_is_left_as_it_is() {
        let (spec, mesh) = radial(Some(MS2015), 10, 3);
        let mut wall = ViscousWall::new(&spec, &mesh).unwrap();
        // Q = A U uniform: U = Q/A at the tapered reference area.
        let q = 2e-6;
        let mut state = state_with(&mesh, &spec, |x| {
            let r = spec.radius_at(x / spec.length_m);
            q / (std::f64::consts::PI * r * r)
        });
        let before = state.velocity.clone();
        assert!(wall.step(&mesh, &mut state, 1e-4, DENSITY));
        // Q = A U is uniform up to the projection of q/A onto cubics (≈ 10⁻¹⁰ here), which is
        // all the step may see.
        let scale = before.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in state.velocity.iter().zip(&before) {
            assert!((a - b).abs() <= 1e-9 * scale, "{a} against {b} (mean velocity {scale} m/s)");
        }
    }

    #[test]
    fn the_step_conserves_momentum_and_smooths_a_profile_at_the_diffusion_rate() {
        // A uniform tube (no taper, constant Γ) with U = cos(πx/L): the Neumann eigenmode of
        // ∂U/∂t = D ∂²U/∂x², D = Γ/(ρ √A0), decays as exp(−D (π/L)² t).
        let mut spec =
            SegmentSpec::new("tube", 0.2, 1.2e-3, 1.2e-3, WallLaw::WaveSpeed { inlet_m_s: 8.0, outlet_m_s: 8.0 });
        spec.wall_viscosity = Some(WallViscosity { b0_kg_s: 0.6, b1_kg_m_s: 0.0 });
        let length = spec.length_m;
        let area0 = std::f64::consts::PI * 1.2e-3 * 1.2e-3;
        let diffusivity = 0.6 / (DENSITY * area0.sqrt());
        let time = 0.02;
        let rate = diffusivity * (std::f64::consts::PI / length).powi(2);
        let mut decay_error = |elements: usize, steps: usize| {
            spec.elements = elements;
            let mesh = SegmentMesh::new(&spec, &Fluid::blood());
            let mut wall = ViscousWall::new(&spec, &mesh).unwrap();
            let mut state = state_with(&mesh, &spec, |x| 1e-3 * (std::f64::consts::PI * x / length).cos());
            let start = momentum(&mesh, &state);
            for _ in 0..steps {
                assert!(wall.step(&mesh, &mut state, time / steps as f64, DENSITY));
            }
            // ∫ρU is conserved by the continuous step (p_v = 0 at both ends) and, over the
            // finite volumes, by the discrete one; its quadrature differs by the projection.
            let drift = (momentum(&mesh, &state) - start).abs();
            assert!(drift < 1e-4 * DENSITY * 1e-3 * length, "momentum {start} → {}", momentum(&mesh, &state));
            // The amplitude: the projection of U on cos(πx/L), relative to its start.
            let m = mesh.modes();
            let mut amplitude = 0.0;
            for e in 0..mesh.elements {
                for q in 0..mesh.basis.points {
                    let x = (e as f64 + 0.5 * (mesh.basis.nodes[q] + 1.0)) * mesh.element_length_m;
                    let u: f64 = (0..m).map(|i| state.velocity[e * m + i] * mesh.basis.phi[q][i]).sum();
                    amplitude += 0.5
                        * mesh.element_length_m
                        * mesh.basis.weighted_phi[q][0]
                        * u
                        * (std::f64::consts::PI * x / length).cos();
                }
            }
            amplitude *= 2.0 / length / 1e-3;
            (amplitude - (-rate * time).exp()).abs()
        };
        assert!(rate * time > 0.3, "the test must see a real decay: {}", rate * time);
        // In time (fine mesh): first order, backward Euler.
        let time_errors: Vec<f64> = [50, 100, 200].iter().map(|&steps| decay_error(40, steps)).collect();
        for pair in time_errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!((0.85..1.3).contains(&order), "time errors {time_errors:?}");
        }
        // In space (fine steps): second order or better in the spacing.
        let space_errors: Vec<f64> = [2, 4, 8].iter().map(|&elements| decay_error(elements, 20_000)).collect();
        assert!(space_errors[2] < 2e-3, "space errors {space_errors:?}");
        let order = (space_errors[0] / space_errors[1]).log2();
        assert!(order > 1.7, "space errors {space_errors:?}");
    }
}
