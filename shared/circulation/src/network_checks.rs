//! The checks behind [`NetworkBuilder::build`](crate::NetworkBuilder::build), one function a
//! step: the fluid and each segment's values, the segment ends that junctions, boundaries and
//! components claim (unknown names, ends claimed twice, ends left dangling), each component's own
//! problems, the components' order and the inflow. Every check reports through `report(location,
//! message)` and goes on, so that one build lists every problem.

use std::collections::HashMap;

use crate::network::{
    BoundaryInput, BoundarySpec, ComponentInput, ComponentKind, ComponentSpec, End, Fluid, JunctionInput, JunctionSpec,
    SegmentEnd, SegmentId, SegmentSpec, WallLaw,
};

/// Where a problem goes: `report(location, message)`.
pub(crate) type Report<'r> = dyn FnMut(String, String) + 'r;

/// The segments by name and which input has claimed each of their ends.
pub(crate) struct EndClaims<'a> {
    index: HashMap<&'a str, SegmentId>,
    owner: HashMap<SegmentEnd, String>,
}

impl<'a> EndClaims<'a> {
    /// Checks every segment and indexes them by name (a name used twice is reported).
    pub fn of_segments(segments: &'a [SegmentSpec], fluid: &Fluid, report: &mut Report) -> EndClaims<'a> {
        let mut index: HashMap<&str, SegmentId> = HashMap::new();
        for (i, segment) in segments.iter().enumerate() {
            check_segment(segment, fluid, report);
            if index.insert(segment.name.as_str(), SegmentId(i)).is_some() {
                report(format!("segment {}", segment.name), "the name is used by more than one segment".into());
            }
        }
        if segments.is_empty() {
            report("network".into(), "it has no segments".into());
        }
        EndClaims { index, owner: HashMap::new() }
    }

    /// Looks a named end up and claims it for `by`, reporting unknown names and ends claimed
    /// twice (a doubly claimed end is still returned, so that later checks see it).
    fn claim(&mut self, name: &str, end: End, by: &str, report: &mut Report) -> Option<SegmentEnd> {
        let Some(&segment) = self.index.get(name) else {
            report(by.to_string(), format!("unknown segment {name:?}"));
            return None;
        };
        let at = SegmentEnd { segment, end };
        if let Some(first) = self.owner.get(&at) {
            report(by.to_string(), format!("the end {name}:{end} is already used by {first}"));
        } else {
            self.owner.insert(at, by.to_string());
        }
        Some(at)
    }

    fn claim_all(&mut self, ends: &[(String, End)], by: &str, report: &mut Report) -> Vec<SegmentEnd> {
        ends.iter().filter_map(|(name, end)| self.claim(name, *end, by, report)).collect()
    }

    pub fn junctions(&mut self, inputs: &[JunctionInput], report: &mut Report) -> Vec<JunctionSpec> {
        let mut names = HashMap::new();
        let mut junctions = Vec::new();
        for junction in inputs {
            let location = format!("junction {}", junction.name);
            if names.insert(junction.name.clone(), ()).is_some() {
                report(location.clone(), "the name is used by more than one junction".into());
            }
            if junction.ends.len() < 2 {
                report(location.clone(), format!("a junction needs at least two ends, it has {}", junction.ends.len()));
            }
            let ends = self.claim_all(&junction.ends, &location, report);
            junctions.push(JunctionSpec { name: junction.name.clone(), ends });
        }
        junctions
    }

    pub fn boundaries(&mut self, inputs: &[BoundaryInput], report: &mut Report) -> Vec<BoundarySpec> {
        let mut boundaries = Vec::new();
        for boundary in inputs {
            let location = format!("boundary {}:{}", boundary.segment, boundary.end);
            for message in boundary.kind.problems() {
                report(location.clone(), message);
            }
            if let Some(at) = self.claim(&boundary.segment, boundary.end, &location, report) {
                boundaries.push(BoundarySpec { at, kind: boundary.kind.clone() });
            }
        }
        boundaries
    }

    pub fn components(&mut self, inputs: &[ComponentInput], report: &mut Report) -> Vec<ComponentSpec> {
        let mut names = HashMap::new();
        let mut components = Vec::new();
        for component in inputs {
            let location = format!("component {}", component.name);
            if names.insert(component.name.clone(), ()).is_some() {
                report(location.clone(), "the name is used by more than one component".into());
            }
            for message in component_problems(component) {
                report(location.clone(), message);
            }
            let ends = self.claim_all(&component.ends, &location, report);
            components.push(ComponentSpec { name: component.name.clone(), kind: component.kind.clone(), ends });
        }
        components
    }

    /// Every segment end that nothing claimed.
    pub fn report_dangling(&self, segments: &[SegmentSpec], report: &mut Report) {
        for (i, segment) in segments.iter().enumerate() {
            for end in [End::Inlet, End::Outlet] {
                if !self.owner.contains_key(&SegmentEnd { segment: SegmentId(i), end }) {
                    report(
                        format!("segment {}", segment.name),
                        format!("its {end} is dangling: it is in no junction and has no boundary condition"),
                    );
                }
            }
        }
    }
}

/// A component's own problems: its parameters' and whether its ends fit its kind.
fn component_problems(component: &ComponentInput) -> Vec<String> {
    let ends = component.ends.len();
    let inlet_count = |inlets: usize| {
        (inlets + 1 != ends).then(|| format!("{inlets} inlet parameter sets for {} arteries", ends.saturating_sub(1)))
    };
    match &component.kind {
        ComponentKind::Heart { spec, left_veins } => {
            let mut m = spec.problems();
            let right_veins = ends.saturating_sub(left_veins + 2);
            if *left_veins == 0 || right_veins == 0 {
                m.push("the heart needs at least one vein into each atrium".into());
            }
            m
        }
        ComponentKind::Valve(spec) => {
            let mut m = spec.problems();
            if ends < 2 {
                m.push("a valve needs a segment downstream".into());
            }
            m
        }
        ComponentKind::HepaticBed(spec) => {
            let mut m = spec.problems();
            m.extend(inlet_count(spec.inlets.len()));
            m
        }
        ComponentKind::CoronaryBed(spec) => spec.problems(),
        ComponentKind::GenericBed(spec) => {
            let mut m = spec.problems();
            m.extend(inlet_count(spec.inlets.len()));
            if spec.inlets.is_empty() {
                m.push("a bed needs at least one arterial inlet".into());
            }
            m
        }
    }
}

/// A coronary bed reads the heart's signals of the same step, so the heart must come first.
pub(crate) fn check_component_order(components: &[ComponentSpec], report: &mut Report) {
    let heart_position = components.iter().position(|c| matches!(c.kind, ComponentKind::Heart { .. }));
    for (i, component) in components.iter().enumerate() {
        if matches!(component.kind, ComponentKind::CoronaryBed(_)) && heart_position.is_none_or(|h| h > i) {
            report(format!("component {}", component.name), "a coronary bed needs the heart listed before it".into());
        }
    }
}

/// Something must drive the flow: a heart, or a boundary prescribing a flow or a pressure.
pub(crate) fn check_inflow(
    segments: &[SegmentSpec],
    boundaries: &[BoundarySpec],
    components: &[ComponentSpec],
    report: &mut Report,
) {
    let has_heart = components.iter().any(|c| matches!(c.kind, ComponentKind::Heart { .. }));
    if !segments.is_empty() && !has_heart && !boundaries.iter().any(|b| b.kind.drives_flow()) {
        report("network".into(), "it has no inflow: no heart, and no boundary prescribes a flow or a pressure".into());
    }
}

fn positive_finite(value: f64) -> bool {
    value.is_finite() && value > 0.0
}

pub(crate) fn check_fluid(fluid: &Fluid, report: &mut Report) {
    if !positive_finite(fluid.density_kg_m3) {
        report("fluid".into(), format!("density must be positive and finite, got {}", fluid.density_kg_m3));
    }
    if !(fluid.viscosity_pa_s.is_finite() && fluid.viscosity_pa_s >= 0.0) {
        report("fluid".into(), format!("viscosity must be non-negative and finite, got {}", fluid.viscosity_pa_s));
    }
    if !positive_finite(fluid.velocity_profile_gamma) {
        report(
            "fluid".into(),
            format!("the velocity profile γ must be positive, got {}", fluid.velocity_profile_gamma),
        );
    }
}

fn check_segment(segment: &SegmentSpec, fluid: &Fluid, report: &mut Report) {
    let location = format!("segment {}", segment.name);
    let mut check = |ok: bool, message: String| {
        if !ok {
            report(location.clone(), message);
        }
    };
    check(!segment.name.is_empty(), "the name is empty".into());
    check(positive_finite(segment.length_m), format!("length must be positive, got {} m", segment.length_m));
    check(
        positive_finite(segment.inlet_radius_m),
        format!("inlet radius must be positive, got {} m", segment.inlet_radius_m),
    );
    check(
        positive_finite(segment.outlet_radius_m),
        format!("outlet radius must be positive, got {} m", segment.outlet_radius_m),
    );
    check(
        segment.reference_pressure_pa.is_finite(),
        format!("reference pressure must be finite, got {}", segment.reference_pressure_pa),
    );
    check(
        positive_finite(segment.tube_law_exponent),
        format!("tube-law exponent b must be positive, got {}", segment.tube_law_exponent),
    );
    check((1..=5).contains(&segment.order), format!("polynomial order must be 1–5, got {}", segment.order));
    check(segment.elements >= 1, "it needs at least one element".into());
    match segment.wall {
        WallLaw::Elastic { youngs_modulus_pa, thickness_m } => {
            check(
                positive_finite(youngs_modulus_pa),
                format!("Young's modulus must be positive, got {youngs_modulus_pa} Pa"),
            );
            check(positive_finite(thickness_m), format!("wall thickness must be positive, got {thickness_m} m"));
        }
        WallLaw::Olufsen { k1_pa, k2_per_m, k3_pa } => {
            check(
                k1_pa.is_finite() && k2_per_m.is_finite() && k3_pa.is_finite(),
                "Olufsen constants must be finite".into(),
            );
        }
        WallLaw::WaveSpeed { inlet_m_s, outlet_m_s } => {
            check(
                positive_finite(inlet_m_s) && positive_finite(outlet_m_s),
                format!("wave speeds must be positive, got {inlet_m_s} and {outlet_m_s} m/s"),
            );
        }
    }
    if let Some(viscosity) = segment.wall_viscosity {
        check(
            viscosity.b0_kg_s.is_finite()
                && viscosity.b0_kg_s >= 0.0
                && viscosity.b1_kg_m_s.is_finite()
                && viscosity.b1_kg_m_s >= 0.0,
            format!(
                "the wall viscosity's constants must be finite and not negative, got b0 = {} kg/s and b1 = {} kg·m/s",
                viscosity.b0_kg_s, viscosity.b1_kg_m_s
            ),
        );
    }
    if positive_finite(segment.inlet_radius_m) && positive_finite(segment.outlet_radius_m) {
        for (s, radius) in [(0.0, segment.inlet_radius_m), (1.0, segment.outlet_radius_m)] {
            let c0 = segment.wall.reference_wave_speed(radius, s, fluid.density_kg_m3);
            check(
                positive_finite(c0),
                format!("the wall law gives a non-positive or non-finite wave speed ({c0} m/s) at r0 = {radius} m"),
            );
        }
    }
}
