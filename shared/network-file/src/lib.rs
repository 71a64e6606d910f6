//! # network-file — the human-readable network file
//!
//! Brief overview. [`parse_network_file`] reads the TOML text of a network file (format
//! `pulsefarm-network/1`, documented in `docs/network-format.md`) and lowers it into
//! [`circulation::Network`] plus the optional probes and run settings of a verification case
//! ([`NetworkFile`]). Each segment, junction, boundary and probe is read on its own so that one
//! malformed entry does not hide the problems of the others: the error lists every problem,
//! each naming the entry it belongs to.
//!
//! This crate reads text it is given; it opens no files.

mod raw;

use std::fmt;

use circulation::{
    BoundaryKind, End, Fluid, Interpolation, InvalidNetwork, JunctionInput, Network, NetworkBuilder, NetworkProblem,
    PressureSignal, SegmentSpec, TimeTable, WallLaw, WindkesselSpec,
};
use serde::de::DeserializeOwned;
use toml::{Table, Value};

use raw::{
    RawBoundaryKind, RawDefaults, RawFluid, RawInterpolation, RawJunction, RawPressure, RawProbe, RawRun, RawSegment,
    RawWall,
};

/// The format string every network file must carry.
pub const FORMAT: &str = "pulsefarm-network/1";

/// A recording site of a verification case.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSpec {
    pub name: String,
    pub segment: String,
    /// Relative position along the segment, 0–1.
    pub position: f64,
}

/// How a verification case is run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    pub cardiac_period_s: Option<f64>,
    pub cycles: u32,
    pub time_step_s: Option<f64>,
    pub initial_pressure_pa: Option<f64>,
}

/// A parsed and validated network file.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkFile {
    pub network: Network,
    pub description: Option<String>,
    pub source: Option<String>,
    pub probes: Vec<ProbeSpec>,
    pub run: Option<RunSpec>,
}

/// Everything wrong with a network file.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkFileError {
    pub problems: Vec<NetworkProblem>,
}

impl fmt::Display for NetworkFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", InvalidNetwork { problems: self.problems.clone() })
    }
}

impl std::error::Error for NetworkFileError {}

struct NetworkProblems(Vec<NetworkProblem>);

impl NetworkProblems {
    fn add(&mut self, location: impl Into<String>, message: impl Into<String>) {
        self.0.push(NetworkProblem { location: location.into(), message: message.into() });
    }

    /// Deserialises one entry, recording a problem (and returning None) if it is malformed.
    fn read<T: DeserializeOwned>(&mut self, location: &str, value: Value) -> Option<T> {
        match value.try_into::<T>() {
            Ok(v) => Some(v),
            Err(e) => {
                self.add(location, e.message().trim().to_string());
                None
            }
        }
    }
}

/// Parses and validates a network file: its header keys, the fluid and defaults, the
/// segments, junctions, boundaries, probes and run, then the network they make, every problem
/// listed at once.
pub fn parse_network_file(text: &str) -> Result<NetworkFile, NetworkFileError> {
    let mut table: Table = text.parse().map_err(|e: toml::de::Error| NetworkFileError {
        problems: vec![NetworkProblem { location: "file".into(), message: e.to_string().trim().to_string() }],
    })?;
    let mut problems = NetworkProblems(Vec::new());
    let header = read_header(&mut table, &mut problems);
    let (fluid, defaults) = read_fluid_and_defaults(&mut table, &mut problems);
    let mut builder = NetworkBuilder::new(&header.name, fluid.unwrap_or(Fluid::blood()));
    builder = add_segments(builder, &mut table, &defaults, &mut problems);
    builder = add_junctions(builder, &mut table, &mut problems);
    builder = add_boundaries(builder, &mut table, &mut problems);
    let probes = read_probes(&mut table, &mut problems);
    let run = table.remove("run").and_then(|value| problems.read::<RawRun>("run", value)).map(|raw| RunSpec {
        cardiac_period_s: raw.cardiac_period_s,
        cycles: raw.cycles.unwrap_or(1),
        time_step_s: raw.time_step_s,
        initial_pressure_pa: raw.initial_pressure_pa,
    });
    for key in table.keys() {
        problems.add("file", format!("unknown key `{key}`"));
    }
    let mut all = problems.0;
    let network = match builder.build() {
        Ok(network) => Some(network),
        Err(invalid) => {
            all.extend(invalid.problems);
            None
        }
    };
    check_probes(&probes, network.as_ref(), &mut all);
    if let Some(run) = &run {
        check_run(run, &mut all);
    }
    let FileHeader { description, source, .. } = header;
    match network {
        Some(network) if all.is_empty() => Ok(NetworkFile { network, description, source, probes, run }),
        _ => Err(NetworkFileError { problems: all }),
    }
}

/// The file's top-level strings.
struct FileHeader {
    name: String,
    description: Option<String>,
    source: Option<String>,
}

fn read_header(table: &mut Table, problems: &mut NetworkProblems) -> FileHeader {
    let string_key = |table: &mut Table, key: &str, problems: &mut NetworkProblems| match table.remove(key) {
        Some(Value::String(s)) => Some(s),
        Some(other) => {
            problems.add("file", format!("`{key}` must be a string, got {}", other.type_str()));
            None
        }
        None => None,
    };
    match string_key(table, "format", problems) {
        Some(f) if f == FORMAT => {}
        Some(f) => problems.add("file", format!("unsupported format {f:?}; expected {FORMAT:?}")),
        None => problems.add("file", format!("the `format` key is missing; expected format = {FORMAT:?}")),
    }
    let name = string_key(table, "name", problems).unwrap_or_else(|| {
        problems.add("file", "the `name` key is missing");
        String::new()
    });
    let description = string_key(table, "description", problems);
    let source = string_key(table, "source", problems);
    FileHeader { name, description, source }
}

/// The [fluid] table (required; γ = 9 unless given) and the segments' [defaults].
fn read_fluid_and_defaults(table: &mut Table, problems: &mut NetworkProblems) -> (Option<Fluid>, RawDefaults) {
    let fluid = match table.remove("fluid") {
        Some(value) => problems.read::<RawFluid>("fluid", value),
        None => {
            problems.add("fluid", "the [fluid] table is missing");
            None
        }
    };
    let defaults = match table.remove("defaults") {
        Some(value) => problems.read::<RawDefaults>("defaults", value).unwrap_or_default(),
        None => RawDefaults::default(),
    };
    let fluid = fluid.map(|f| Fluid {
        density_kg_m3: f.density_kg_m3,
        viscosity_pa_s: f.viscosity_pa_s,
        velocity_profile_gamma: f.velocity_profile_gamma.unwrap_or(9.0),
    });
    (fluid, defaults)
}

fn add_segments(
    mut builder: NetworkBuilder,
    table: &mut Table,
    defaults: &RawDefaults,
    problems: &mut NetworkProblems,
) -> NetworkBuilder {
    for (i, value) in entries(table, "segments", problems) {
        let location = entry_location("segment", i, &value);
        if let Some(raw) = problems.read::<RawSegment>(&location, value) {
            builder = builder.segment(lower_segment(raw, defaults));
        }
    }
    builder
}

fn add_junctions(mut builder: NetworkBuilder, table: &mut Table, problems: &mut NetworkProblems) -> NetworkBuilder {
    for (i, value) in entries(table, "junctions", problems) {
        let location = entry_location("junction", i, &value);
        if let Some(raw) = problems.read::<RawJunction>(&location, value) {
            let mut ends = Vec::new();
            for end in &raw.ends {
                match parse_end(end) {
                    Ok(end) => ends.push(end),
                    Err(message) => problems.add(&location, message),
                }
            }
            builder = builder.junction_input(JunctionInput { name: raw.name, ends });
        }
    }
    builder
}

/// Each boundary is located by its `end` ("segment:inlet"), which is taken out of the table
/// before the rest is read as a boundary kind.
fn add_boundaries(mut builder: NetworkBuilder, table: &mut Table, problems: &mut NetworkProblems) -> NetworkBuilder {
    for (i, mut value) in entries(table, "boundaries", problems) {
        let end = value.as_table_mut().and_then(|t| t.remove("end"));
        let location = match &end {
            Some(Value::String(end)) => format!("boundary {end}"),
            _ => format!("boundary #{}", i + 1),
        };
        let end = match end {
            Some(Value::String(end)) => parse_end(&end).map_err(|m| problems.add(&location, m)).ok(),
            _ => {
                problems.add(&location, "the boundary needs `end = \"segment:inlet\"` or `\"segment:outlet\"`");
                None
            }
        };
        let kind =
            problems.read::<RawBoundaryKind>(&location, value).and_then(|k| lower_boundary(k, &location, problems));
        if let (Some((segment, end)), Some(kind)) = (end, kind) {
            builder = builder.boundary(&segment, end, kind);
        }
    }
    builder
}

fn read_probes(table: &mut Table, problems: &mut NetworkProblems) -> Vec<ProbeSpec> {
    let mut probes = Vec::new();
    for (i, value) in entries(table, "probes", problems) {
        let location = entry_location("probe", i, &value);
        if let Some(raw) = problems.read::<RawProbe>(&location, value) {
            probes.push(ProbeSpec { name: raw.name, segment: raw.segment, position: raw.position });
        }
    }
    probes
}

/// The array-of-tables `key`, each entry with its index.
fn entries(table: &mut Table, key: &str, problems: &mut NetworkProblems) -> Vec<(usize, Value)> {
    match table.remove(key) {
        Some(Value::Array(items)) => items.into_iter().enumerate().collect(),
        Some(other) => {
            problems.add("file", format!("`{key}` must be an array of tables ([[{key}]]), got {}", other.type_str()));
            Vec::new()
        }
        None => Vec::new(),
    }
}

fn entry_location(kind: &str, index: usize, value: &Value) -> String {
    match value.get("name").and_then(Value::as_str) {
        Some(name) => format!("{kind} {name}"),
        None => format!("{kind} #{}", index + 1),
    }
}

fn parse_end(text: &str) -> Result<(String, End), String> {
    match text.rsplit_once(':') {
        Some((segment, "inlet")) if !segment.is_empty() => Ok((segment.to_string(), End::Inlet)),
        Some((segment, "outlet")) if !segment.is_empty() => Ok((segment.to_string(), End::Outlet)),
        _ => Err(format!("{text:?} is not a segment end; write \"segment:inlet\" or \"segment:outlet\"")),
    }
}

fn lower_segment(raw: RawSegment, defaults: &RawDefaults) -> SegmentSpec {
    let wall = match raw.wall {
        RawWall::Elastic { youngs_modulus_pa, thickness_m } => WallLaw::Elastic { youngs_modulus_pa, thickness_m },
        RawWall::Olufsen { k1_pa, k2_per_m, k3_pa } => WallLaw::Olufsen { k1_pa, k2_per_m, k3_pa },
        RawWall::WaveSpeed { inlet_m_s, outlet_m_s } => WallLaw::WaveSpeed { inlet_m_s, outlet_m_s },
    };
    let mut spec = SegmentSpec::new(&raw.name, raw.length_m, raw.inlet_radius_m, raw.outlet_radius_m, wall);
    spec.reference_pressure_pa = raw.reference_pressure_pa.or(defaults.reference_pressure_pa).unwrap_or(0.0);
    spec.tube_law_exponent = raw.tube_law_exponent.or(defaults.tube_law_exponent).unwrap_or(1.0);
    spec.order = raw.order.or(defaults.order).unwrap_or(3);
    let per_cm = defaults.elements_per_cm.unwrap_or(0.5);
    spec.elements = raw.elements.unwrap_or_else(|| {
        let count = (per_cm * raw.length_m * 100.0).ceil();
        if count.is_finite() && count >= 1.0 {
            count as usize
        } else {
            1
        }
    });
    spec
}

fn lower_boundary(raw: RawBoundaryKind, location: &str, problems: &mut NetworkProblems) -> Option<BoundaryKind> {
    Some(match raw {
        RawBoundaryKind::Flow { time_s, flow_m3_s, periodic, interpolation } => BoundaryKind::Flow(TimeTable {
            time_s,
            values: flow_m3_s,
            periodic: periodic.unwrap_or(true),
            interpolation: lower_interpolation(interpolation),
        }),
        RawBoundaryKind::GaussianFlow { peak_m3_s, centre_s, width_s } => {
            BoundaryKind::GaussianFlow { peak_m3_s, centre_s, width_s }
        }
        RawBoundaryKind::Pressure { pressure_pa, time_s, periodic, interpolation } => match (pressure_pa, time_s) {
            (RawPressure::Constant(p), None) => BoundaryKind::Pressure(PressureSignal::Constant(p)),
            (RawPressure::Table(values), Some(time_s)) => BoundaryKind::Pressure(PressureSignal::Table(TimeTable {
                time_s,
                values,
                periodic: periodic.unwrap_or(true),
                interpolation: lower_interpolation(interpolation),
            })),
            (RawPressure::Constant(_), Some(_)) => {
                problems.add(location, "with `time_s`, `pressure_pa` must be an array of the same length");
                return None;
            }
            (RawPressure::Table(_), None) => {
                problems.add(location, "an array `pressure_pa` needs `time_s` beside it");
                return None;
            }
        },
        RawBoundaryKind::ReflectionFree {} => BoundaryKind::ReflectionFree,
        RawBoundaryKind::Windkessel {
            r1_pa_s_m3,
            r2_pa_s_m3,
            compliance_m3_pa,
            outflow_pressure_pa,
            initial_pressure_pa,
        } => BoundaryKind::Windkessel(WindkesselSpec {
            r1_pa_s_m3,
            r2_pa_s_m3,
            compliance_m3_pa,
            outflow_pressure_pa: outflow_pressure_pa.unwrap_or(0.0),
            initial_pressure_pa,
        }),
    })
}

fn lower_interpolation(raw: Option<RawInterpolation>) -> Interpolation {
    match raw {
        None | Some(RawInterpolation::Linear) => Interpolation::Linear,
        Some(RawInterpolation::CubicSpline) => Interpolation::CubicSpline,
    }
}

fn check_probes(probes: &[ProbeSpec], network: Option<&Network>, all: &mut Vec<NetworkProblem>) {
    let mut seen = std::collections::HashSet::new();
    for probe in probes {
        let location = format!("probe {}", probe.name);
        if !seen.insert(probe.name.as_str()) {
            all.push(NetworkProblem {
                location: location.clone(),
                message: "the name is used by more than one probe".into(),
            });
        }
        if !(0.0..=1.0).contains(&probe.position) {
            all.push(NetworkProblem {
                location: location.clone(),
                message: format!("position must be a fraction of the length in [0, 1], got {}", probe.position),
            });
        }
        if let Some(network) = network {
            if network.segment_id(&probe.segment).is_none() {
                all.push(NetworkProblem { location, message: format!("unknown segment {:?}", probe.segment) });
            }
        }
    }
}

fn check_run(run: &RunSpec, all: &mut Vec<NetworkProblem>) {
    let mut problem = |message: String| all.push(NetworkProblem { location: "run".into(), message });
    if run.cardiac_period_s.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
        problem("cardiac_period_s must be positive".into());
    }
    if run.time_step_s.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
        problem("time_step_s must be positive".into());
    }
    if run.cycles == 0 {
        problem("cycles must be at least 1".into());
    }
    if run.initial_pressure_pa.is_some_and(|p| !p.is_finite()) {
        problem("initial_pressure_pa must be finite".into());
    }
}
