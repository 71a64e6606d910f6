//! The closed-loop network of a subject: the tables' segments scaled by the subject, the
//! constructed outflow tracts and coronary veins, junctions, the heart, the aortic and
//! pulmonary valves, and one bed coupling per vein inlet.
//!
//! Constructed here (not in the tables), each a reconstruction recorded in docs/model.md:
//! - the left and right ventricular outflow tracts (the paper's Fig. 2b: short 1D segments
//!   before the valves): 1 cm long, with the radius of the aortic root inlet and of the main
//!   pulmonary artery, both with the aortic root's (muscular, stiff) wall;
//! - three coronary veins, one per coronary bed, draining into the right atrium (the tables let
//!   the coronary beds drain "straight into the right atrium"; a coupling needs a segment end):
//!   3 cm, radius 2 mm, the venous wall of the tables;
//! - the coronary beds' layers: the bed's R0 shared by three parallel layers (each 3 R0: R1 one
//!   half, Rm one quarter at reference volumes, R2 one quarter); a fifth of the arterial
//!   compliance behind Z_art, the rest in the layers (C1 a quarter, C2 three quarters);
//!   reference volumes 1.5 and 3.5 mL per layer; intramyocardial pressure 5/6, 1/2 and 1/6 of
//!   the ventricle's (subendocardial, midwall, subepicardial); the layers identical and no
//!   contraction term at baseline (the subject's [`crate::NetworkConstants`] can set both);
//! - the hepatic bed's portal compartment: the liver's own portal compliance plus the venous
//!   compliance of the splanchnic beds that drain into it.

use std::collections::BTreeMap;

use circulation::lumped_models::{
    BedInletSpec, Chamber, CoronaryBedSpec, CoronaryLayerSpec, GenericBedSpec, HepaticBedSpec,
};
use circulation::{End, Fluid, InvalidNetwork, Network, NetworkBuilder, SegmentSpec, WallLaw, WallViscosity};

use crate::subject::{CoronaryLayerScaling, Subject};
use crate::tables::{BedRow, SegmentRow, Tables, VesselKind};

/// The spatial discretization of a subject's network: polynomial orders and element counts
/// (the paper: 3/2 for training, 4/3 for testing, N_el = ⌈0.5 L[cm]⌉).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mesh {
    pub artery_order: usize,
    pub vein_order: usize,
    pub elements_per_cm: f64,
    pub element_lengths: ElementLengths,
}

/// Which length N_el = ⌈elements_per_cm · L⌉ counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementLengths {
    /// The subject's own segment lengths (the paper: the mesh follows each subject).
    Subject,
    /// The tables' (baseline) lengths: every subject has the same element counts, so subjects
    /// can share one mesh structure; elements stretch with the subject's lengths.
    Baseline,
}

impl Mesh {
    pub const PAPER_TRAIN: Mesh =
        Mesh { artery_order: 3, vein_order: 2, elements_per_cm: 0.5, element_lengths: ElementLengths::Subject };
    pub const PAPER_TEST: Mesh =
        Mesh { artery_order: 4, vein_order: 3, elements_per_cm: 0.5, element_lengths: ElementLengths::Subject };
}

const ML: f64 = 1.0e-6;

/// The constructed segments' names.
pub const LVOT: &str = "left_ventricular_outflow_tract";
pub const RVOT: &str = "right_ventricular_outflow_tract";
const CORONARY_VEINS: [(&str, &str); 3] = [
    ("left_anterior_descending", "great_cardiac_vein"),
    ("left_circumflex", "circumflex_cardiac_vein"),
    ("right_coronary", "right_cardiac_vein"),
];

fn constructed_segments(tables: &Tables) -> Result<Vec<SegmentRow>, String> {
    let root = tables.segment("aortic_root").ok_or("the tables have no aortic_root")?;
    let pulmonary = tables.segment("main_pulmonary_artery").ok_or("the tables have no main_pulmonary_artery")?;
    let vein = tables.segments.iter().find(|s| s.kind == VesselKind::SystemicVein).ok_or("the tables have no veins")?;
    let mut rows = vec![
        SegmentRow {
            name: LVOT.into(),
            kind: VesselKind::OutflowTract,
            length_m: 0.01,
            inlet_radius_m: root.inlet_radius_m,
            outlet_radius_m: root.inlet_radius_m,
            role: None,
            parents: Vec::new(),
            ..root.clone()
        },
        SegmentRow {
            name: RVOT.into(),
            kind: VesselKind::OutflowTract,
            length_m: 0.01,
            inlet_radius_m: pulmonary.inlet_radius_m,
            outlet_radius_m: pulmonary.inlet_radius_m,
            role: None,
            parents: Vec::new(),
            // Muscular like the lvot: the aortic root's wall, not the compliant pulmonary trunk's
            // (whose ~2 m/s wave speed would choke the ejection through a 1 cm tract).
            ..SegmentRow { name: String::new(), ..root.clone() }
        },
    ];
    for (_, name) in CORONARY_VEINS {
        rows.push(SegmentRow {
            name: name.into(),
            kind: VesselKind::SystemicVein,
            length_m: 0.03,
            inlet_radius_m: 0.002,
            outlet_radius_m: 0.002,
            role: None,
            parents: Vec::new(),
            ..vein.clone()
        });
    }
    Ok(rows)
}

/// Every segment of the network: the tables' and the constructed ones (outflow tracts,
/// coronary veins), with their vessel group.
pub fn network_segments(tables: &Tables) -> Result<Vec<SegmentRow>, String> {
    let mut all = tables.segments.clone();
    all.extend(constructed_segments(tables)?);
    Ok(all)
}

/// The reference pressure P0 of a vessel group.
fn reference_pressure(kind: VesselKind, subject: &Subject) -> f64 {
    let p = &subject.pressures;
    match kind {
        VesselKind::Aorta | VesselKind::SystemicArtery | VesselKind::CoronaryArtery => p.systemic_arterial_reference_pa,
        VesselKind::OutflowTract => p.systemic_arterial_reference_pa,
        VesselKind::SystemicVein => p.venous_reference_pa,
        VesselKind::PulmonaryArtery => p.pulmonary_arterial_reference_pa,
        VesselKind::PulmonaryVein => p.pulmonary_venous_reference_pa,
    }
}

fn segment_spec(row: &SegmentRow, subject: &Subject, mesh: &Mesh) -> SegmentSpec {
    let scaling = subject.segment_scaling(&row.name);
    let constants = &subject.network;
    // The group's constants (1 at baseline) under the subject's own scalings.
    let (k1, k2, k3) = match row.kind {
        VesselKind::SystemicVein => (constants.venous_k1_scale, constants.venous_k2_scale, constants.venous_k3_scale),
        _ => (1.0, 1.0, 1.0),
    };
    let radius = match row.kind {
        VesselKind::Aorta | VesselKind::SystemicArtery => constants.systemic_arterial_radius_scale,
        _ => 1.0,
    } * scaling.radius;
    let wall = WallLaw::Olufsen {
        k1_pa: row.k1_pa * k1 * scaling.stiffness,
        k2_per_m: row.k2_per_m * k2 * scaling.k2,
        k3_pa: row.k3_pa * k3 * scaling.stiffness,
    };
    let length = row.length_m * scaling.length;
    let mut spec = SegmentSpec::new(&row.name, length, row.inlet_radius_m * radius, row.outlet_radius_m * radius, wall);
    spec.order = if row.kind.is_vein() { mesh.vein_order } else { mesh.artery_order };
    let counted = match mesh.element_lengths {
        ElementLengths::Subject => length,
        ElementLengths::Baseline => row.length_m,
    };
    spec.elements = ((mesh.elements_per_cm * counted * 100.0).ceil() as usize).max(1);
    spec.reference_pressure_pa = reference_pressure(row.kind, subject);
    // The viscoelastic option on the arteries the source gives Γ for (MS2015's, through PWDB);
    // veins, pulmonary vessels and the outflow tracts stay elastic.
    if constants.wall_viscosity_scale != 0.0
        && matches!(row.kind, VesselKind::Aorta | VesselKind::SystemicArtery | VesselKind::CoronaryArtery)
    {
        spec.wall_viscosity = Some(WallViscosity::MYNARD_SMOLICH_2015.scaled(constants.wall_viscosity_scale));
    }
    // The outflow tracts see ventricular pressure; their wall is referenced like the vessel
    // they lead into.
    if row.name == RVOT {
        spec.reference_pressure_pa = subject.pressures.pulmonary_arterial_reference_pa;
    }
    spec
}

/// ρ c0 / A0 at one end of a segment: the characteristic impedance a bed couples through.
fn characteristic_impedance(spec: &SegmentSpec, end: End, fluid: &Fluid) -> f64 {
    let s = if end == End::Inlet { 0.0 } else { 1.0 };
    let radius = spec.radius_at(s);
    let c0 = spec.wall.reference_wave_speed(radius, s, fluid.density_kg_m3);
    fluid.density_kg_m3 * c0 / (std::f64::consts::PI * radius * radius)
}

fn split_end(text: &str) -> Result<(&str, End), String> {
    match text.rsplit_once(':') {
        Some((segment, "inlet")) => Ok((segment, End::Inlet)),
        Some((segment, "outlet")) => Ok((segment, End::Outlet)),
        _ => Err(format!("junctions.csv: bad end {text:?}")),
    }
}

/// The subject's closed-loop network.
pub fn adult_circulation(tables: &Tables, subject: &Subject, mesh: &Mesh) -> Result<Network, InvalidNetwork> {
    let mut problems = Vec::new();
    let fluid = Fluid::blood();
    let mut builder = NetworkBuilder::new("adult_circulation", fluid);
    let constructed = constructed_segments(tables).unwrap_or_else(|e| {
        problems.push(e);
        Vec::new()
    });
    let mut specs: BTreeMap<String, SegmentSpec> = BTreeMap::new();
    for row in tables.segments.iter().chain(&constructed) {
        let spec = segment_spec(row, subject, mesh);
        specs.insert(row.name.clone(), spec.clone());
        builder = builder.segment(spec);
    }
    for name in subject.segments.keys().chain(subject.beds.keys()) {
        if !specs.contains_key(name) {
            problems.push(format!("the subject scales {name:?}, which is not a segment of the network"));
        }
    }
    let mut left_veins = Vec::new();
    let mut right_veins = Vec::new();
    let mut aortic_node = Vec::new();
    let mut pulmonary_node = Vec::new();
    for junction in &tables.junctions {
        let ends: Vec<(&str, End)> = match junction.ends.iter().map(|e| split_end(e)).collect() {
            Ok(ends) => ends,
            Err(e) => {
                problems.push(e);
                continue;
            }
        };
        match (junction.kind.as_str(), junction.name.as_str()) {
            ("arterial" | "venous" | "pulmonary_arterial", _) => builder = builder.junction(&junction.name, &ends),
            ("valve_outlet", "aortic_valve_outlet") => aortic_node = ends.iter().map(|e| e.0).collect(),
            ("valve_outlet", "pulmonary_valve_outlet") => pulmonary_node = ends.iter().map(|e| e.0).collect(),
            ("chamber_inflow", "left_atrium_inflow") => left_veins = ends.iter().map(|e| e.0).collect(),
            ("chamber_inflow", "right_atrium_inflow") => right_veins = ends.iter().map(|e| e.0).collect(),
            (kind, name) => problems.push(format!("junctions.csv: unknown node {name} of kind {kind}")),
        }
    }
    right_veins.extend(CORONARY_VEINS.iter().map(|(_, v)| *v));
    builder = builder.heart("heart", subject.heart_spec(), &left_veins, LVOT, &right_veins, RVOT);
    builder = builder.valve_into_node("aortic_valve", subject.heart.valves.aortic, LVOT, &aortic_node);
    builder = builder.valve_into_node("pulmonary_valve", subject.heart.valves.pulmonary, RVOT, &pulmonary_node);
    builder = add_beds(builder, tables, subject, &specs, &fluid, &mut problems);
    for problem in problems {
        builder = builder.problem("network tables", &problem);
    }
    builder.build()
}

/// What every bed of a subject is built from: the subject's scalings and the
/// segments it joins (for their characteristic impedances).
struct BedContext<'a> {
    subject: &'a Subject,
    specs: &'a BTreeMap<String, SegmentSpec>,
    fluid: &'a Fluid,
}

impl BedContext<'_> {
    /// The characteristic impedance at one end of a named segment (0 for an unknown name, which
    /// the network's own checks report).
    fn impedance(&self, name: &str, end: End) -> f64 {
        self.specs.get(name).map(|s| characteristic_impedance(s, end, self.fluid)).unwrap_or(0.0)
    }

    /// One arterial inlet of a generic or hepatic bed. The tables' R0 is the bed's whole
    /// resistance (PWDB's R_bed share); the arterial characteristic impedance Z_art is in series
    /// with R_vb, so R_vb gets the rest (as PWDB's R2 = R_total − R1), at least a tenth of the
    /// whole.
    fn inlet(&self, bed: &BedRow, initial: f64) -> BedInletSpec {
        let scaling = self.subject.bed_scaling(&bed.terminal);
        let z = self.impedance(&bed.terminal, End::Outlet);
        let total = bed.r0_pa_s_m3 * scaling.resistance * self.subject.resistance_scale;
        BedInletSpec {
            impedance_pa_s_m3: z,
            compliance_m3_pa: bed.c_art_m3_pa * scaling.arterial_compliance,
            resistance_pa_s_m3: (total - z).max(0.1 * total),
            initial_pressure_pa: initial,
        }
    }

    /// Σ C_ven of some beds, each with its subject's scaling.
    fn venous_compliance(&self, beds: &[&BedRow]) -> f64 {
        beds.iter().map(|b| b.c_ven_m3_pa * self.subject.bed_scaling(&b.terminal).venous_compliance).sum()
    }
}

/// The beds of the tables, by kind: the generic (and pulmonary) ones grouped by the vein they
/// drain to, the portal ones and the hepatic artery's; coronary beds are built from
/// `CORONARY_VEINS`.
struct BedGroups<'t> {
    generic: BTreeMap<&'t str, Vec<&'t BedRow>>,
    portal: Vec<&'t BedRow>,
    hepatic: Option<&'t BedRow>,
}

fn group_beds<'t>(tables: &'t Tables, problems: &mut Vec<String>) -> BedGroups<'t> {
    let mut groups = BedGroups { generic: BTreeMap::new(), portal: Vec::new(), hepatic: None };
    for bed in &tables.beds {
        match bed.bed_type.as_str() {
            "generic" | "pulmonary" => groups.generic.entry(bed.drains_to.as_str()).or_default().push(bed),
            "portal" => groups.portal.push(bed),
            "hepatic_arterial" => groups.hepatic = Some(bed),
            t if t.starts_with("coronary") => {}
            other => problems.push(format!("beds.csv: unknown bed type {other:?} at {}", bed.terminal)),
        }
    }
    groups
}

fn add_beds(
    mut builder: NetworkBuilder,
    tables: &Tables,
    subject: &Subject,
    specs: &BTreeMap<String, SegmentSpec>,
    fluid: &Fluid,
    problems: &mut Vec<String>,
) -> NetworkBuilder {
    let context = BedContext { subject, specs, fluid };
    let groups = group_beds(tables, problems);
    for (vein, beds) in &groups.generic {
        builder = add_generic_bed(builder, &context, vein, beds);
    }
    match groups.hepatic {
        Some(liver) => builder = add_hepatic_bed(builder, &context, liver, &groups.portal),
        None => problems.push("beds.csv has no hepatic bed".into()),
    }
    for (artery, vein) in CORONARY_VEINS {
        let Some(bed) = tables.beds.iter().find(|b| b.terminal == artery) else {
            problems.push(format!("beds.csv has no coronary bed for {artery}"));
            continue;
        };
        builder = add_coronary_bed(builder, &context, bed, artery, vein);
    }
    builder
}

/// A generic (or pulmonary) bed: every artery draining to `vein`.
fn add_generic_bed(builder: NetworkBuilder, context: &BedContext, vein: &str, beds: &[&BedRow]) -> NetworkBuilder {
    let p = &context.subject.pressures;
    let pulmonary = beds[0].bed_type == "pulmonary";
    let (arterial, venous, reference) = if pulmonary {
        (p.initial_pulmonary_arterial_bed_pa, p.initial_pulmonary_venous_bed_pa, p.pulmonary_bed_reference_pa)
    } else {
        (p.initial_systemic_arterial_bed_pa, p.initial_systemic_venous_bed_pa, p.systemic_bed_reference_pa)
    };
    let spec = GenericBedSpec {
        inlets: beds.iter().map(|b| context.inlet(b, arterial)).collect(),
        venous_compliance_m3_pa: context.venous_compliance(beds),
        venous_impedance_pa_s_m3: context.impedance(vein, End::Inlet),
        venous_initial_pressure_pa: venous,
        zero_flow_pressure_pa: p.zero_flow_pa,
        reference_transmural_pressure_pa: reference,
        external_pressure_pa: 0.0,
    };
    let arteries: Vec<&str> = beds.iter().map(|b| b.terminal.as_str()).collect();
    builder.generic_bed(&format!("bed_{vein}"), spec, &arteries, vein)
}

/// The hepatic bed: the hepatic artery and the portal (splanchnic) beds into the liver.
fn add_hepatic_bed(
    builder: NetworkBuilder,
    context: &BedContext,
    liver: &BedRow,
    portal: &[&BedRow],
) -> NetworkBuilder {
    let (subject, p) = (context.subject, &context.subject.pressures);
    let scaling = subject.bed_scaling(&liver.terminal);
    let portal_compliance = liver.c_portal_m3_pa.unwrap_or(liver.c_ven_m3_pa) * scaling.venous_compliance
        + context.venous_compliance(portal);
    let mut inlets = vec![context.inlet(liver, p.initial_systemic_arterial_bed_pa)];
    inlets.extend(portal.iter().map(|b| context.inlet(b, p.initial_systemic_arterial_bed_pa)));
    let spec = HepaticBedSpec {
        inlets,
        portal_compliance_m3_pa: portal_compliance,
        portal_initial_pressure_pa: 1.5 * p.initial_systemic_venous_bed_pa,
        liver_resistance_pa_s_m3: liver.r_portal_pa_s_m3.unwrap_or(liver.r0_pa_s_m3 * 0.01)
            * scaling.resistance
            * subject.resistance_scale,
        venous_compliance_m3_pa: liver.c_ven_m3_pa * scaling.venous_compliance,
        venous_impedance_pa_s_m3: context.impedance(&liver.drains_to, End::Inlet),
        venous_initial_pressure_pa: p.initial_systemic_venous_bed_pa,
        zero_flow_pressure_pa: p.zero_flow_pa,
        reference_transmural_pressure_pa: p.systemic_bed_reference_pa,
        portal_reference_transmural_pressure_pa: 1.5 * p.initial_systemic_venous_bed_pa,
        external_pressure_pa: 0.0,
    };
    let mut arteries = vec![liver.terminal.as_str()];
    arteries.extend(portal.iter().map(|b| b.terminal.as_str()));
    builder.hepatic_bed("bed_liver", spec, &arteries, &liver.drains_to)
}

/// The subendocardial, midwall and subepicardial layers' multipliers of resistance and of
/// compliance: in the ratios 1 : midwall : epicardial, normalised so that the three layers in
/// parallel keep the bed's conductance and its compliance (all 1 for identical layers).
fn coronary_layer_shares(constants: &crate::NetworkConstants) -> ([f64; 3], [f64; 3]) {
    let ratios = [1.0, constants.coronary_midwall_ratio, constants.coronary_epicardial_ratio];
    let conductance: f64 = ratios.iter().map(|r| 1.0 / r).sum::<f64>() / 3.0;
    let compliance: f64 = ratios.iter().sum::<f64>() / 3.0;
    (ratios.map(|r| r * conductance), ratios.map(|r| r / compliance))
}

/// A coronary bed between its artery and its vein, in three intramyocardial layers.
fn add_coronary_bed(
    builder: NetworkBuilder,
    context: &BedContext,
    bed: &BedRow,
    artery: &str,
    vein: &str,
) -> NetworkBuilder {
    let (subject, p) = (context.subject, &context.subject.pressures);
    let scaling = subject.bed_scaling(artery);
    // The bed's resistance factor is the paper's R_0,m: it scales R_m alone; R1 and R2
    // take their layer's own factors (the paper: R_0,m 𝒩(1.2 R̄_0,m, 20 %), R1 and R2 10 %).
    let r_layer = 3.0 * bed.r0_pa_s_m3 * subject.resistance_scale;
    let c = bed.c_art_m3_pa * scaling.arterial_compliance;
    let (resistance_share, compliance_share) = coronary_layer_shares(&subject.network);
    let layer = |i: usize, cavity_fraction: f64, s: &CoronaryLayerScaling| CoronaryLayerSpec {
        r1_pa_s_m3: 0.5 * r_layer * resistance_share[i] * s.r1,
        rm_pa_s_m3: 0.125 * r_layer * resistance_share[i] * scaling.resistance,
        r2_pa_s_m3: 0.25 * r_layer * resistance_share[i] * s.r2,
        c1_m3_pa: 0.8 * c / 3.0 * compliance_share[i] * 0.25,
        c2_m3_pa: 0.8 * c / 3.0 * compliance_share[i] * 0.75,
        v01_m3: 1.5 * ML * s.v01,
        v02_m3: 3.5 * ML * s.v02,
        cavity_fraction,
        contraction_volume_m3: subject.network.coronary_contraction_volume_m3,
    };
    let [endo, mid, epi] = &scaling.coronary_layers;
    let spec = CoronaryBedSpec {
        arterial_impedance_pa_s_m3: context.impedance(artery, End::Outlet),
        arterial_compliance_m3_pa: 0.2 * c,
        arterial_initial_pressure_pa: p.initial_systemic_arterial_bed_pa,
        layers: [layer(0, 5.0 / 6.0, endo), layer(1, 0.5, mid), layer(2, 1.0 / 6.0, epi)],
        venous_compliance_m3_pa: bed.c_ven_m3_pa * scaling.venous_compliance,
        venous_impedance_pa_s_m3: context.impedance(vein, End::Inlet),
        venous_initial_pressure_pa: p.initial_systemic_venous_bed_pa,
        ventricle: if artery == "right_coronary" { Chamber::RightVentricle } else { Chamber::LeftVentricle },
    };
    builder.coronary_bed(&format!("bed_{artery}"), spec, artery, vein)
}
