//! The subject file. Reading walks the JSON tree itself (rather than deriving) so that one
//! missing or malformed value does not hide the others.

mod reader;
mod sections;

use std::fmt;

use anatomy::{BedScaling, CoronaryLayerScaling, NetworkConstants, Subject};
use circulation::lumped_models::{ChamberSpec, ValveSpec};
use serde_json::{json, Map, Value};

use reader::{range, SubjectFileReader, FACTOR};
use sections::{read_beats, read_beds, read_heart, read_network, read_pressures, read_segments};

pub const SUBJECT_FORMAT: &str = "pulsefarm-subject/1";

const CHAMBERS: [&str; 4] = ["left_atrium", "left_ventricle", "right_atrium", "right_ventricle"];
const VALVES: [&str; 4] = ["mitral", "aortic", "tricuspid", "pulmonary"];

/// Every problem of a subject file.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectFileError {
    pub problems: Vec<String>,
}

impl fmt::Display for SubjectFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "the subject file has {} problem(s):", self.problems.len())?;
        for problem in &self.problems {
            writeln!(f, "  - {problem}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SubjectFileError {}

fn chamber_json(c: &ChamberSpec) -> Value {
    json!({
        "max_elastance_pa_m3": c.max_elastance_pa_m3,
        "min_elastance_pa_m3": c.min_elastance_pa_m3,
        "unstressed_volume_m3": c.unstressed_volume_m3,
        "source_resistance_s_m3": c.source_resistance_s_m3,
        "initial_volume_m3": c.initial_volume_m3,
        "m1": c.shape.m1,
        "m2": c.shape.m2,
        "tau1_fraction": c.shape.tau1_fraction,
        "tau2_fraction": c.shape.tau2_fraction,
        "onset_fraction": c.shape.onset_fraction,
    })
}

fn valve_json(v: &ValveSpec) -> Value {
    json!({
        "max_area_m2": v.max_area_m2,
        "min_area_m2": v.min_area_m2,
        "effective_length_m": v.effective_length_m,
        "opening_rate_per_pa_s": v.opening_rate_per_pa_s,
        "closing_rate_per_pa_s": v.closing_rate_per_pa_s,
    })
}

/// A bed's multipliers; the coronary layers only where they differ from 1 (coronary beds).
fn bed_json(b: &BedScaling) -> Value {
    let mut m = Map::new();
    m.insert("resistance".into(), json!(b.resistance));
    m.insert("arterial_compliance".into(), json!(b.arterial_compliance));
    m.insert("venous_compliance".into(), json!(b.venous_compliance));
    if b.coronary_layers != [CoronaryLayerScaling::default(); 3] {
        let layers: Vec<Value> =
            b.coronary_layers.iter().map(|l| json!({ "r1": l.r1, "r2": l.r2, "v01": l.v01, "v02": l.v02 })).collect();
        m.insert("coronary_layers".into(), Value::Array(layers));
    }
    Value::Object(m)
}

/// The subject as a JSON value.
pub fn subject_to_json(subject: &Subject) -> Value {
    let heart = &subject.heart;
    let mut chambers = Map::new();
    for (name, chamber) in CHAMBERS.iter().zip(&heart.chambers) {
        chambers.insert(name.to_string(), chamber_json(chamber));
    }
    let valves = &heart.valves;
    let p = &subject.pressures;
    let mut value = json!({
        "format": SUBJECT_FORMAT,
        "heart": {
            "chambers": chambers,
            "ventricular_septum_elastance_pa_m3": heart.ventricular_septum_elastance_pa_m3,
            "atrial_septum_elastance_pa_m3": heart.atrial_septum_elastance_pa_m3,
            "av_piston_pa_s_m6": heart.av_piston_pa_s_m6,
            "pericardium": {
                "stiffness_pa": heart.pericardium.stiffness_pa,
                "reference_volume_m3": heart.pericardium.reference_volume_m3,
                "volume_scale_m3": heart.pericardium.volume_scale_m3,
                "fluid_volume_m3": heart.pericardium.fluid_volume_m3,
                "myocardial_volume_m3": heart.pericardium.myocardial_volume_m3,
            },
            "valves": {
                "mitral": valve_json(&valves.mitral),
                "aortic": valve_json(&valves.aortic),
                "tricuspid": valve_json(&valves.tricuspid),
                "pulmonary": valve_json(&valves.pulmonary),
            },
        },
        "first_onset_s": subject.first_onset_s,
        "beats": subject.beats.iter().map(|b| json!({
            "duration_s": b.duration_s,
            "elastance_scale": b.elastance_scale,
            "tau_scale": b.tau_scale,
        })).collect::<Vec<_>>(),
        "segments": subject.segments.iter().map(|(name, s)| (name.clone(), json!({
            "length": s.length, "radius": s.radius, "stiffness": s.stiffness, "k2": s.k2,
        }))).collect::<Map<String, Value>>(),
        "beds": subject.beds.iter().map(|(name, b)| (name.clone(), bed_json(b))).collect::<Map<String, Value>>(),
        "resistance_scale": subject.resistance_scale,
        "pressures": {
            "systemic_arterial_reference_pa": p.systemic_arterial_reference_pa,
            "venous_reference_pa": p.venous_reference_pa,
            "pulmonary_arterial_reference_pa": p.pulmonary_arterial_reference_pa,
            "pulmonary_venous_reference_pa": p.pulmonary_venous_reference_pa,
            "zero_flow_pa": p.zero_flow_pa,
            "systemic_bed_reference_pa": p.systemic_bed_reference_pa,
            "pulmonary_bed_reference_pa": p.pulmonary_bed_reference_pa,
            "initial_systemic_arterial_bed_pa": p.initial_systemic_arterial_bed_pa,
            "initial_systemic_venous_bed_pa": p.initial_systemic_venous_bed_pa,
            "initial_pulmonary_arterial_bed_pa": p.initial_pulmonary_arterial_bed_pa,
            "initial_pulmonary_venous_bed_pa": p.initial_pulmonary_venous_bed_pa,
        },
    });
    // Only where it differs from the tables: a subject of the baseline's network writes the file
    // it wrote before the section existed.
    if subject.network != NetworkConstants::default() {
        let network: Map<String, Value> =
            subject.network.entries().iter().map(|(name, v)| (name.to_string(), json!(v))).collect();
        value["network"] = Value::Object(network);
    }
    value
}

/// Reads and validates a subject file: every key known, every value within its physical range,
/// then (when every value is there) the subject's physics and its names against the network.
pub fn subject_from_json(text: &str) -> Result<Subject, SubjectFileError> {
    let root: Value =
        serde_json::from_str(text).map_err(|e| SubjectFileError { problems: vec![format!("not valid JSON: {e}")] })?;
    subject_from_value(&root)
}

/// [`subject_from_json`] on a tree already parsed (a farm job's `subject`, which arrives inside
/// the lease's JSON): the same checks, without turning it back into text.
pub fn subject_from_value(root: &Value) -> Result<Subject, SubjectFileError> {
    let mut r = SubjectFileReader { problems: Vec::new() };
    let top = r.object(Some(root), "subject");
    r.known_keys(
        top,
        "",
        &["format", "heart", "first_onset_s", "beats", "segments", "beds", "resistance_scale", "pressures", "network"],
    );
    match top.and_then(|t| t.get("format")) {
        Some(Value::String(f)) if f == SUBJECT_FORMAT => {}
        Some(other) => r.problems.push(format!("format: expected {SUBJECT_FORMAT:?}, got {other}")),
        None => r.problems.push(format!("format: missing (expected {SUBJECT_FORMAT:?})")),
    }
    let subject = Subject {
        heart: read_heart(&mut r, top),
        first_onset_s: r.within(top, "first_onset_s", "subject", range(-3.0, 3.0, "s")),
        beats: read_beats(&mut r, top),
        segments: read_segments(&mut r, top),
        beds: read_beds(&mut r, top),
        resistance_scale: r.within(top, "resistance_scale", "subject", FACTOR),
        pressures: read_pressures(&mut r, top),
        network: read_network(&mut r, top),
    };
    if r.problems.is_empty() {
        // The values are all there and finite; now the physics.
        r.problems.extend(subject.problems());
        r.problems.extend(problems_against_the_network(&subject)?);
    }
    if r.problems.is_empty() {
        Ok(subject)
    } else {
        Err(SubjectFileError { problems: r.problems })
    }
}

/// The subject's segment and bed names against the network's, and coronary layers only on
/// coronary beds.
fn problems_against_the_network(subject: &Subject) -> Result<Vec<String>, SubjectFileError> {
    let mut problems = Vec::new();
    let tables = anatomy::Tables::shared().map_err(|e| SubjectFileError { problems: vec![e] })?;
    let segments = anatomy::network_segments(tables).map_err(|e| SubjectFileError { problems: vec![e] })?;
    for name in subject.segments.keys() {
        if !segments.iter().any(|s| &s.name == name) {
            problems.push(format!("segments.{name}: no such segment in the network"));
        }
    }
    for (name, scaling) in &subject.beds {
        match tables.beds.iter().find(|b| &b.terminal == name) {
            None => problems.push(format!("beds.{name}: no bed has this terminal")),
            Some(bed)
                if !bed.bed_type.starts_with("coronary")
                    && scaling.coronary_layers != [CoronaryLayerScaling::default(); 3] =>
            {
                problems
                    .push(format!("beds.{name}.coronary_layers: {name} is a {} bed, not a coronary one", bed.bed_type))
            }
            Some(_) => {}
        }
    }
    Ok(problems)
}

#[cfg(test)]
mod tests {
    use super::*;
    use anatomy::SegmentScaling;

    #[test]
    fn the_baseline_round_trips() {
        let mut subject = Subject::baseline();
        subject
            .segments
            .insert("aortic_root".into(), SegmentScaling { length: 1.1, radius: 0.9, stiffness: 1.3, k2: 1.02 });
        subject.beds.insert(
            "right_renal".into(),
            BedScaling { resistance: 1.2, arterial_compliance: 0.95, venous_compliance: 1.05, ..BedScaling::default() },
        );
        let mut coronary = BedScaling::default();
        coronary.coronary_layers[1] = CoronaryLayerScaling { r1: 1.1, r2: 0.9, v01: 1.05, v02: 0.95 };
        subject.beds.insert("right_coronary".into(), coronary);
        let literature = subject_to_json(&Subject::literature());
        assert!(literature.get("network").is_none(), "the tables' constants are not written");
        assert_eq!(subject_from_value(&literature).unwrap(), Subject::literature());
        subject.network.systemic_arterial_radius_scale = 1.5f64.sqrt();
        subject.network.venous_k2_scale = 5.0 / 9.0;
        subject.network.coronary_contraction_volume_m3 = 7e-6;
        subject.network.wall_viscosity_scale = 1.5;
        let text = serde_json::to_string_pretty(&subject_to_json(&subject)).unwrap();
        assert_eq!(subject_from_json(&text).unwrap(), subject);
        assert_eq!(subject_from_value(&subject_to_json(&subject)).unwrap(), subject, "the tree reads as its text does");
    }

    #[test]
    fn a_network_section_from_before_the_viscoelastic_option_reads_as_elastic_and_a_bad_factor_is_named() {
        let mut subject = Subject::baseline();
        subject.network.systemic_arterial_radius_scale = 1.1;
        let mut value = subject_to_json(&subject);
        value["network"].as_object_mut().unwrap().remove("wall_viscosity_scale");
        let read = subject_from_value(&value).unwrap();
        assert_eq!(read.network.wall_viscosity_scale, 0.0);
        assert_eq!(read, subject);
        value["network"]["wall_viscosity_scale"] = json!(-1.0);
        let text = subject_from_value(&value).unwrap_err().to_string();
        assert!(text.contains("network.wall_viscosity_scale: -1 is outside"), "{text}");
    }

    #[test]
    fn every_problem_is_listed_with_its_path() {
        let mut value = subject_to_json(&Subject::baseline());
        let lv = &mut value["heart"]["chambers"]["left_ventricle"];
        lv["max_elastance_pa_m3"] = json!(-1.0);
        lv.as_object_mut().unwrap().remove("initial_volume_m3");
        value["heart"]["valves"]["aortic"]["max_area_m2"] = json!("large");
        value["beats"][3]["duration_s"] = json!(0.0);
        value["beats"][4]["tau_scale"] = json!([1.0, 1.0]);
        value["pressures"].as_object_mut().unwrap().remove("zero_flow_pa");
        let error = subject_from_json(&value.to_string()).unwrap_err();
        let text = error.to_string();
        for fragment in [
            "heart.chambers.left_ventricle.max_elastance_pa_m3: -1 is outside 100000 ≤ v ≤ 10000000000 (Pa/m³",
            "heart.chambers.left_ventricle.initial_volume_m3: missing",
            "heart.valves.aortic.max_area_m2: expected a number, got a string",
            "beats[3].duration_s: 0 is outside 0.2 ≤ v ≤ 3 (s, 20 to 300 beats per minute)",
            "beats[4].tau_scale: expected four numbers",
            "pressures.zero_flow_pa: missing",
        ] {
            assert!(text.contains(fragment), "{fragment} not in\n{text}");
        }
        assert_eq!(error.problems.len(), 6, "{text}");
    }

    #[test]
    fn unphysical_and_unknown_values_are_refused() {
        let mut value = subject_to_json(&Subject::baseline());
        value["heart"]["chambers"]["left_ventricle"]["min_elastance_pa_m3"] = json!(9.0e9);
        value["segments"] = json!({ "aortic_rot": { "length": 1.0, "radius": 1.0, "stiffness": 1.0, "k2": 1.0 } });
        value["beats"] = json!([value["beats"][0]]);
        let text = subject_from_json(&value.to_string()).unwrap_err().to_string();
        assert!(text.contains("E_min ≤ E_max"), "{text}");
        assert!(text.contains("segments.aortic_rot: no such segment"), "{text}");
        assert!(text.contains("at least two beats"), "{text}");
        assert!(subject_from_json("{ not json").unwrap_err().to_string().contains("not valid JSON"));
    }

    #[test]
    fn unknown_keys_are_refused_with_the_closest_known_one() {
        let mut value = subject_to_json(&Subject::baseline());
        let lv = &mut value["heart"]["chambers"]["left_ventricle"];
        lv["max_elastanse_pa_m3"] = json!(4.0e8);
        value["heart"]["chambers"]["left_ventrical"] = value["heart"]["chambers"]["left_ventricle"].clone();
        value["pressures"]["zero_flow"] = json!(0.0);
        value["comment"] = json!("made by hand");
        value["beats"][2]["tau"] = json!(1.0);
        let error = subject_from_json(&value.to_string()).unwrap_err();
        let text = error.to_string();
        for fragment in [
            "heart.chambers.left_ventricle.max_elastanse_pa_m3: unknown key (did you mean max_elastance_pa_m3?)",
            "heart.chambers.left_ventrical: unknown key (did you mean left_ventricle?)",
            "pressures.zero_flow: unknown key (did you mean zero_flow_pa?)",
            "comment: unknown key (known here: format, heart,",
            "beats[2].tau: unknown key (known here: duration_s, elastance_scale, tau_scale)",
        ] {
            assert!(text.contains(fragment), "{fragment} not in\n{text}");
        }
    }

    #[test]
    fn values_beyond_the_physical_ranges_are_refused_each_with_its_path() {
        let mut value = subject_to_json(&Subject::baseline());
        value["segments"] = json!({ "aortic_root": { "length": 1.0, "radius": 1e-30, "stiffness": 1e300, "k2": 1.0 } });
        value["heart"]["chambers"]["left_ventricle"]["initial_volume_m3"] = json!(10.0);
        value["beats"][0]["duration_s"] = json!(1e-9);
        value["pressures"]["venous_reference_pa"] = json!(1e9);
        value["heart"]["valves"]["mitral"]["max_area_m2"] = json!(1.0);
        let error = subject_from_json(&value.to_string()).unwrap_err();
        let text = error.to_string();
        for fragment in [
            "segments.aortic_root.radius: 0.000000000000000000000000000001 is outside 0.01 ≤ v ≤ 100",
            "segments.aortic_root.stiffness: 1000000000",
            "heart.chambers.left_ventricle.initial_volume_m3: 10 is outside 0 < v ≤ 0.001 (m³, up to 1 L)",
            "beats[0].duration_s: 0.000000001 is outside 0.2 ≤ v ≤ 3",
            "pressures.venous_reference_pa: 1000000000 is outside -10000 ≤ v ≤ 100000",
            "heart.valves.mitral.max_area_m2: 1 is outside 0 < v ≤ 0.002",
        ] {
            assert!(text.contains(fragment), "{fragment} not in\n{text}");
        }
        assert_eq!(error.problems.len(), 6, "{text}");
    }

    #[test]
    fn coronary_layers_are_checked() {
        let mut value = subject_to_json(&Subject::baseline());
        let layer = json!({ "r1": 1.1, "r2": 1.0, "v01": 1.0, "v02": 1.0 });
        let bad_layer = json!({ "r1": -1.0, "r2": 1.0, "v01": 1.0 });
        value["beds"] = json!({
            "right_renal": { "resistance": 1.0, "arterial_compliance": 1.0, "venous_compliance": 1.0,
                             "coronary_layers": [layer, layer, layer] },
            "right_coronary": { "resistance": 1.0, "arterial_compliance": 1.0, "venous_compliance": 1.0,
                                "coronary_layers": [layer, bad_layer, layer] },
            "left_circumflex": { "resistance": 1.0, "arterial_compliance": 1.0, "venous_compliance": 1.0,
                                 "coronary_layers": [layer] },
        });
        let text = subject_from_json(&value.to_string()).unwrap_err().to_string();
        for fragment in [
            "beds.right_coronary.coronary_layers.1.r1: -1 is outside 0.01 ≤ v ≤ 100",
            "beds.right_coronary.coronary_layers.1.v02: missing",
            "beds.left_circumflex.coronary_layers: expected an array of three layers",
        ] {
            assert!(text.contains(fragment), "{fragment} not in\n{text}");
        }
        // The unknown-bed checks run only once the file itself reads cleanly.
        value["beds"]["right_coronary"]["coronary_layers"] = json!([layer, layer, layer]);
        value["beds"]["left_circumflex"].as_object_mut().unwrap().remove("coronary_layers");
        let text = subject_from_json(&value.to_string()).unwrap_err().to_string();
        assert!(text.contains("beds.right_renal.coronary_layers: right_renal is a"), "{text}");
    }
}
