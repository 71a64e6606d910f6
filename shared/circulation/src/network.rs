//! The validated description of a vessel network: fluid, segments, junctions and boundaries.
//!
//! A [`Network`] is built once by [`NetworkBuilder::build`], which checks everything and
//! reports every problem at once, each naming the segment, junction or boundary it concerns.
//! After that the description is immutable; the solver lowers it into flat arrays.
//! SI units throughout.

use std::fmt;

use crate::boundary::BoundaryKind;
use crate::lumped_models::{CoronaryBedSpec, GenericBedSpec, HeartSpec, HepaticBedSpec, ValveSpec};
use crate::network_checks::{check_component_order, check_fluid, check_inflow, EndClaims};
use crate::tube_law::TubeLawExponent;

/// Index of a segment in its network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SegmentId(pub usize);

/// Index of a junction in its network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JunctionId(pub usize);

/// Index of a boundary in its network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BoundaryId(pub usize);

/// Which end of a segment: the inlet is x = 0, the outlet x = L.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum End {
    Inlet,
    Outlet,
}

impl fmt::Display for End {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            End::Inlet => "inlet",
            End::Outlet => "outlet",
        })
    }
}

/// One end of one segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SegmentEnd {
    pub segment: SegmentId,
    pub end: End,
}

/// Blood: density, viscosity and the velocity-profile exponent γ of the friction term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fluid {
    pub density_kg_m3: f64,
    pub viscosity_pa_s: f64,
    /// γ of the profile u(r) ∝ 1 − (r/R)^γ; the friction is f = −2(γ + 2)πμU, so the paper's
    /// flat profile f = −22μπU is γ = 9.
    pub velocity_profile_gamma: f64,
}

impl Fluid {
    /// The paper's blood: ρ = 1060 kg/m³, μ = 4 mPa·s (Mynard & Smolich 2015), f = −22μπU.
    pub fn blood() -> Self {
        Fluid { density_kg_m3: 1060.0, viscosity_pa_s: 4.0e-3, velocity_profile_gamma: 9.0 }
    }

    /// K_r with f = −K_r U: 2(γ + 2)πμ.
    pub fn friction_coefficient(&self) -> f64 {
        2.0 * (self.velocity_profile_gamma + 2.0) * std::f64::consts::PI * self.viscosity_pa_s
    }
}

/// How the reference wave speed c0 of a segment is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallLaw {
    /// Thin elastic wall with Poisson ratio ½: c0² = 2Eh/(3ρr0).
    Elastic { youngs_modulus_pa: f64, thickness_m: f64 },
    /// Olufsen's law c0² = (2/3ρ)(k1 exp(k2 r0) + k3) (the paper's section 3).
    Olufsen { k1_pa: f64, k2_per_m: f64, k3_pa: f64 },
    /// c0 given at both ends, linear in between.
    WaveSpeed { inlet_m_s: f64, outlet_m_s: f64 },
}

impl WallLaw {
    /// c0 at relative position `s` ∈ [0, 1] where the reference radius is `radius_m`.
    pub fn reference_wave_speed(&self, radius_m: f64, s: f64, density_kg_m3: f64) -> f64 {
        match *self {
            WallLaw::Elastic { youngs_modulus_pa, thickness_m } => {
                (2.0 * youngs_modulus_pa * thickness_m / (3.0 * density_kg_m3 * radius_m)).sqrt()
            }
            WallLaw::Olufsen { k1_pa, k2_per_m, k3_pa } => {
                (2.0 / (3.0 * density_kg_m3) * (k1_pa * (k2_per_m * radius_m).exp() + k3_pa)).sqrt()
            }
            WallLaw::WaveSpeed { inlet_m_s, outlet_m_s } => inlet_m_s + s * (outlet_m_s - inlet_m_s),
        }
    }
}

/// The paper's element count rule N_el = ⌈0.5·L[cm]⌉ (at least one element).
pub fn default_element_count(length_m: f64) -> usize {
    ((0.5 * length_m * 100.0).ceil() as usize).max(1)
}

/// One straight, possibly tapered, compliant segment.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentSpec {
    pub name: String,
    pub length_m: f64,
    pub inlet_radius_m: f64,
    pub outlet_radius_m: f64,
    pub wall: WallLaw,
    /// P0 of the tube law, taken uniform along the segment.
    pub reference_pressure_pa: f64,
    /// b of the tube law.
    pub tube_law_exponent: f64,
    /// Polynomial order of the modal DG basis, 1–5.
    pub order: usize,
    pub elements: usize,
    /// A viscoelastic wall (`viscous_wall.rs`); `None`, the paper's elastic wall.
    pub wall_viscosity: Option<WallViscosity>,
}

/// The constants of a Kelvin–Voigt wall, p_v = Γ/(A0 √A) ∂A/∂t with Γ(x) = b0 + b1/D0(x) and D0
/// the reference diameter (Mynard & Smolich 2015: b0 = 400 g/s = 0.4 kg/s, b1 = 100 g·cm/s =
/// 10⁻³ kg·m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallViscosity {
    pub b0_kg_s: f64,
    pub b1_kg_m_s: f64,
}

impl WallViscosity {
    /// Mynard & Smolich (2015)'s constants, as PWDB's code states them (`docs/model.md`).
    pub const MYNARD_SMOLICH_2015: WallViscosity = WallViscosity { b0_kg_s: 0.4, b1_kg_m_s: 1e-3 };

    /// Both constants times `factor`.
    pub fn scaled(self, factor: f64) -> WallViscosity {
        WallViscosity { b0_kg_s: self.b0_kg_s * factor, b1_kg_m_s: self.b1_kg_m_s * factor }
    }
}

impl SegmentSpec {
    /// A segment with the paper's arterial defaults: order 3, b = 1, P0 = 0 and ⌈0.5·L[cm]⌉
    /// elements.
    pub fn new(name: &str, length_m: f64, inlet_radius_m: f64, outlet_radius_m: f64, wall: WallLaw) -> Self {
        SegmentSpec {
            name: name.to_string(),
            length_m,
            inlet_radius_m,
            outlet_radius_m,
            wall,
            reference_pressure_pa: 0.0,
            tube_law_exponent: 1.0,
            order: 3,
            elements: default_element_count(length_m),
            wall_viscosity: None,
        }
    }

    /// The reference radius r0 at relative position s ∈ [0, 1] (linear taper).
    pub fn radius_at(&self, s: f64) -> f64 {
        self.inlet_radius_m + s * (self.outlet_radius_m - self.inlet_radius_m)
    }

    pub fn exponent(&self) -> TubeLawExponent {
        TubeLawExponent::new(self.tube_law_exponent)
    }
}

/// Two or more segment ends joined at one node.
#[derive(Clone, Debug, PartialEq)]
pub struct JunctionSpec {
    pub name: String,
    pub ends: Vec<SegmentEnd>,
}

/// A boundary condition at one free segment end.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundarySpec {
    pub at: SegmentEnd,
    pub kind: BoundaryKind,
}

/// A lumped model joined to several segment ends.
#[derive(Clone, Debug, PartialEq)]
pub enum ComponentKind {
    /// The four-chamber heart. Ends: `left_veins` pulmonary-vein outlets, the lvot inlet, the
    /// systemic-vein outlets, the rvot inlet.
    Heart { spec: HeartSpec, left_veins: usize },
    /// A valve from the outlet of one segment into the inlets of one or more (a node).
    Valve(ValveSpec),
    /// A generic vascular bed: arterial terminal outlets, then one vein inlet.
    GenericBed(GenericBedSpec),
    /// The hepatic bed: hepatic-artery and splanchnic terminal outlets, then the hepatic vein inlet.
    HepaticBed(HepaticBedSpec),
    /// A coronary bed: the coronary artery's terminal outlet, then a coronary vein inlet.
    CoronaryBed(CoronaryBedSpec),
}

/// A named lumped component and the segment ends it owns.
#[derive(Clone, Debug, PartialEq)]
pub struct ComponentSpec {
    pub name: String,
    pub kind: ComponentKind,
    pub ends: Vec<SegmentEnd>,
}

/// A validated vessel network.
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    pub name: String,
    pub fluid: Fluid,
    pub segments: Vec<SegmentSpec>,
    pub junctions: Vec<JunctionSpec>,
    pub boundaries: Vec<BoundarySpec>,
    /// Lumped components (heart, valves, vascular beds), in the order they are solved.
    pub components: Vec<ComponentSpec>,
}

impl Network {
    pub fn segment_id(&self, name: &str) -> Option<SegmentId> {
        self.segments.iter().position(|s| s.name == name).map(SegmentId)
    }

    pub fn segment(&self, id: SegmentId) -> &SegmentSpec {
        &self.segments[id.0]
    }

    /// "name:inlet" or "name:outlet", the way the network file names an end.
    pub fn end_label(&self, end: SegmentEnd) -> String {
        format!("{}:{}", self.segments[end.segment.0].name, end.end)
    }

    pub fn total_elements(&self) -> usize {
        self.segments.iter().map(|s| s.elements).sum()
    }
}

/// One thing wrong with a network description, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkProblem {
    /// "segment parent", "junction bif", "boundary d1:outlet", "fluid", …
    pub location: String,
    pub message: String,
}

/// Every problem found in a network description.
#[derive(Clone, Debug, PartialEq)]
pub struct InvalidNetwork {
    pub problems: Vec<NetworkProblem>,
}

impl fmt::Display for InvalidNetwork {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "the network has {} problem(s):", self.problems.len())?;
        for problem in &self.problems {
            writeln!(f, "  - {}: {}", problem.location, problem.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for InvalidNetwork {}

/// A junction before validation: its ends named by segment name.
#[derive(Clone, Debug, PartialEq)]
pub struct JunctionInput {
    pub name: String,
    pub ends: Vec<(String, End)>,
}

/// A boundary before validation.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryInput {
    pub segment: String,
    pub end: End,
    pub kind: BoundaryKind,
}

/// A lumped component before validation: its ends named by segment name.
#[derive(Clone, Debug, PartialEq)]
pub struct ComponentInput {
    pub name: String,
    pub kind: ComponentKind,
    pub ends: Vec<(String, End)>,
}

/// Collects a network description and validates it in one place.
#[derive(Clone, Debug)]
pub struct NetworkBuilder {
    name: String,
    fluid: Fluid,
    segments: Vec<SegmentSpec>,
    junctions: Vec<JunctionInput>,
    boundaries: Vec<BoundaryInput>,
    components: Vec<ComponentInput>,
    problems: Vec<NetworkProblem>,
}

impl NetworkBuilder {
    pub fn new(name: &str, fluid: Fluid) -> Self {
        NetworkBuilder {
            name: name.to_string(),
            fluid,
            segments: Vec::new(),
            junctions: Vec::new(),
            boundaries: Vec::new(),
            components: Vec::new(),
            problems: Vec::new(),
        }
    }

    /// The heart between its veins and outflow tracts: pulmonary-vein outlets → left atrium →
    /// left ventricle → `lvot` inlet; systemic-vein outlets → right atrium → right ventricle →
    /// `rvot` inlet.
    pub fn heart(
        self,
        name: &str,
        spec: HeartSpec,
        left_veins: &[&str],
        lvot: &str,
        right_veins: &[&str],
        rvot: &str,
    ) -> Self {
        let mut ends: Vec<(String, End)> = left_veins.iter().map(|v| (v.to_string(), End::Outlet)).collect();
        ends.push((lvot.to_string(), End::Inlet));
        ends.extend(right_veins.iter().map(|v| (v.to_string(), End::Outlet)));
        ends.push((rvot.to_string(), End::Inlet));
        let kind = ComponentKind::Heart { spec, left_veins: left_veins.len() };
        self.component(name, kind, ends)
    }

    /// A component with its ends, for the named builders below.
    fn component(mut self, name: &str, kind: ComponentKind, ends: Vec<(String, End)>) -> Self {
        self.components.push(ComponentInput { name: name.to_string(), kind, ends });
        self
    }

    /// The outlets of `arteries`, then the inlet of `vein`: a bed's ends.
    fn bed_ends(arteries: &[&str], vein: &str) -> Vec<(String, End)> {
        let mut ends: Vec<(String, End)> = arteries.iter().map(|a| (a.to_string(), End::Outlet)).collect();
        ends.push((vein.to_string(), End::Inlet));
        ends
    }

    /// A valve from the outlet of `upstream` to the inlet of `downstream`.
    pub fn valve(self, name: &str, spec: ValveSpec, upstream: &str, downstream: &str) -> Self {
        self.valve_into_node(name, spec, upstream, &[downstream])
    }

    /// A valve from the outlet of `upstream` into a node joining the inlets of `downstream`
    /// (the aortic valve into the aortic root and the coronary ostia). The first downstream
    /// segment's pressure is the valve's outlet pressure.
    pub fn valve_into_node(self, name: &str, spec: ValveSpec, upstream: &str, downstream: &[&str]) -> Self {
        let mut ends = vec![(upstream.to_string(), End::Outlet)];
        ends.extend(downstream.iter().map(|d| (d.to_string(), End::Inlet)));
        self.component(name, ComponentKind::Valve(spec), ends)
    }

    /// The hepatic bed fed by the outlets of `arteries` (hepatic artery and splanchnic
    /// terminals), draining into the inlet of `vein`.
    pub fn hepatic_bed(self, name: &str, spec: HepaticBedSpec, arteries: &[&str], vein: &str) -> Self {
        self.component(name, ComponentKind::HepaticBed(spec), Self::bed_ends(arteries, vein))
    }

    /// A coronary bed from the outlet of `artery` to the inlet of `vein`.
    pub fn coronary_bed(self, name: &str, spec: CoronaryBedSpec, artery: &str, vein: &str) -> Self {
        self.component(name, ComponentKind::CoronaryBed(spec), Self::bed_ends(&[artery], vein))
    }

    /// A generic vascular bed fed by the outlets of `arteries` (one bed inlet each, in order),
    /// draining into the inlet of `vein`.
    pub fn generic_bed(self, name: &str, spec: GenericBedSpec, arteries: &[&str], vein: &str) -> Self {
        self.component(name, ComponentKind::GenericBed(spec), Self::bed_ends(arteries, vein))
    }

    pub fn segment(mut self, segment: SegmentSpec) -> Self {
        self.segments.push(segment);
        self
    }

    pub fn junction(mut self, name: &str, ends: &[(&str, End)]) -> Self {
        let ends = ends.iter().map(|(s, e)| (s.to_string(), *e)).collect();
        self.junctions.push(JunctionInput { name: name.to_string(), ends });
        self
    }

    pub fn junction_input(mut self, junction: JunctionInput) -> Self {
        self.junctions.push(junction);
        self
    }

    pub fn boundary(mut self, segment: &str, end: End, kind: BoundaryKind) -> Self {
        self.boundaries.push(BoundaryInput { segment: segment.to_string(), end, kind });
        self
    }

    /// Adds a problem found by a front end (for example a parse problem) so that it is reported
    /// together with the rest.
    pub fn problem(mut self, location: &str, message: &str) -> Self {
        self.problems.push(NetworkProblem { location: location.to_string(), message: message.to_string() });
        self
    }

    /// Validates the whole description; returns every problem found, in this order: the fluid,
    /// the segments, the junctions, the boundaries and the components (each claiming its segment
    /// ends), then the ends nothing claims, the components' order and the inflow.
    pub fn build(self) -> Result<Network, InvalidNetwork> {
        let mut problems = self.problems;
        let mut report = |location: String, message: String| {
            problems.push(NetworkProblem { location, message });
        };
        check_fluid(&self.fluid, &mut report);
        let mut claims = EndClaims::of_segments(&self.segments, &self.fluid, &mut report);
        let junctions = claims.junctions(&self.junctions, &mut report);
        let boundaries = claims.boundaries(&self.boundaries, &mut report);
        let components = claims.components(&self.components, &mut report);
        claims.report_dangling(&self.segments, &mut report);
        check_component_order(&components, &mut report);
        check_inflow(&self.segments, &boundaries, &components, &mut report);
        if problems.is_empty() {
            Ok(Network {
                name: self.name,
                fluid: self.fluid,
                segments: self.segments,
                junctions,
                boundaries,
                components,
            })
        } else {
            Err(InvalidNetwork { problems })
        }
    }
}
