//! The subject file. Reading walks the JSON tree itself (rather than deriving) so that one
//! missing or malformed value does not hide the others.

use std::collections::BTreeMap;
use std::fmt;

use anatomy::{BedScaling, CoronaryLayerScaling, HeartParameters, Pressures, SegmentScaling, Subject, Valves};
use circulation::heart::{ActivationShape, BeatSpec, ChamberSpec, PericardiumSpec, ValveSpec};
use serde_json::{json, Map, Value};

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
    json!({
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
    })
}

/// Reads values out of the tree, recording every problem with its path.
struct Reader {
    problems: Vec<String>,
}

impl Reader {
    fn object<'a>(&mut self, value: Option<&'a Value>, path: &str) -> Option<&'a Map<String, Value>> {
        match value {
            Some(Value::Object(map)) => Some(map),
            Some(other) => {
                self.problems.push(format!("{path}: expected an object, got {}", kind(other)));
                None
            }
            None => {
                self.problems.push(format!("{path}: missing"));
                None
            }
        }
    }

    fn number(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> f64 {
        let Some(map) = map else { return f64::NAN };
        match map.get(key) {
            Some(Value::Number(n)) => match n.as_f64() {
                Some(v) if v.is_finite() => v,
                _ => {
                    self.problems.push(format!("{path}.{key}: not a finite number"));
                    f64::NAN
                }
            },
            Some(other) => {
                self.problems.push(format!("{path}.{key}: expected a number, got {}", kind(other)));
                f64::NAN
            }
            None => {
                self.problems.push(format!("{path}.{key}: missing"));
                f64::NAN
            }
        }
    }

    fn positive(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> f64 {
        let v = self.number(map, key, path);
        if v.is_finite() && v <= 0.0 {
            self.problems.push(format!("{path}.{key}: must be positive, got {v}"));
        }
        v
    }

    fn non_negative(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> f64 {
        let v = self.number(map, key, path);
        if v.is_finite() && v < 0.0 {
            self.problems.push(format!("{path}.{key}: must not be negative, got {v}"));
        }
        v
    }

    fn four(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> [f64; 4] {
        let mut out = [f64::NAN; 4];
        let Some(map) = map else { return out };
        match map.get(key) {
            Some(Value::Array(items)) if items.len() == 4 => {
                for (slot, item) in out.iter_mut().zip(items) {
                    match item.as_f64() {
                        Some(v) if v.is_finite() && v > 0.0 => *slot = v,
                        _ => self
                            .problems
                            .push(format!("{path}.{key}: every entry must be a positive number, got {item}")),
                    }
                }
            }
            Some(other) => {
                self.problems.push(format!("{path}.{key}: expected four numbers (LA, LV, RA, RV), got {other}"))
            }
            None => self.problems.push(format!("{path}.{key}: missing")),
        }
        out
    }
}

fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn read_chamber(r: &mut Reader, map: Option<&Map<String, Value>>, path: &str) -> ChamberSpec {
    ChamberSpec {
        max_elastance_pa_m3: r.positive(map, "max_elastance_pa_m3", path),
        min_elastance_pa_m3: r.positive(map, "min_elastance_pa_m3", path),
        unstressed_volume_m3: r.non_negative(map, "unstressed_volume_m3", path),
        source_resistance_s_m3: r.non_negative(map, "source_resistance_s_m3", path),
        initial_volume_m3: r.positive(map, "initial_volume_m3", path),
        shape: ActivationShape {
            m1: r.positive(map, "m1", path),
            m2: r.positive(map, "m2", path),
            tau1_fraction: r.positive(map, "tau1_fraction", path),
            tau2_fraction: r.positive(map, "tau2_fraction", path),
            onset_fraction: r.number(map, "onset_fraction", path),
        },
    }
}

fn read_valve(r: &mut Reader, map: Option<&Map<String, Value>>, path: &str) -> ValveSpec {
    ValveSpec {
        max_area_m2: r.positive(map, "max_area_m2", path),
        min_area_m2: r.non_negative(map, "min_area_m2", path),
        effective_length_m: r.positive(map, "effective_length_m", path),
        opening_rate_per_pa_s: r.positive(map, "opening_rate_per_pa_s", path),
        closing_rate_per_pa_s: r.positive(map, "closing_rate_per_pa_s", path),
    }
}

/// Reads and validates a subject file.
pub fn subject_from_json(text: &str) -> Result<Subject, SubjectFileError> {
    let root: Value =
        serde_json::from_str(text).map_err(|e| SubjectFileError { problems: vec![format!("not valid JSON: {e}")] })?;
    let mut r = Reader { problems: Vec::new() };
    let top = r.object(Some(&root), "subject");
    match top.and_then(|t| t.get("format")) {
        Some(Value::String(f)) if f == SUBJECT_FORMAT => {}
        Some(other) => r.problems.push(format!("format: expected {SUBJECT_FORMAT:?}, got {other}")),
        None => r.problems.push(format!("format: missing (expected {SUBJECT_FORMAT:?})")),
    }
    let heart = r.object(top.and_then(|t| t.get("heart")), "heart");
    let chambers_map = r.object(heart.and_then(|h| h.get("chambers")), "heart.chambers");
    let chambers = CHAMBERS.map(|name| {
        let path = format!("heart.chambers.{name}");
        let map = r.object(chambers_map.and_then(|c| c.get(name)), &path);
        read_chamber(&mut r, map, &path)
    });
    let valves_map = r.object(heart.and_then(|h| h.get("valves")), "heart.valves");
    let [mitral, aortic, tricuspid, pulmonary] = VALVES.map(|name| {
        let path = format!("heart.valves.{name}");
        let map = r.object(valves_map.and_then(|v| v.get(name)), &path);
        read_valve(&mut r, map, &path)
    });
    let pericardium_map = r.object(heart.and_then(|h| h.get("pericardium")), "heart.pericardium");
    let pericardium = PericardiumSpec {
        stiffness_pa: r.positive(pericardium_map, "stiffness_pa", "heart.pericardium"),
        reference_volume_m3: r.positive(pericardium_map, "reference_volume_m3", "heart.pericardium"),
        volume_scale_m3: r.positive(pericardium_map, "volume_scale_m3", "heart.pericardium"),
        fluid_volume_m3: r.non_negative(pericardium_map, "fluid_volume_m3", "heart.pericardium"),
        myocardial_volume_m3: r.non_negative(pericardium_map, "myocardial_volume_m3", "heart.pericardium"),
    };
    let heart_parameters = HeartParameters {
        chambers,
        ventricular_septum_elastance_pa_m3: r.positive(heart, "ventricular_septum_elastance_pa_m3", "heart"),
        atrial_septum_elastance_pa_m3: r.positive(heart, "atrial_septum_elastance_pa_m3", "heart"),
        av_piston_pa_s_m6: r.non_negative(heart, "av_piston_pa_s_m6", "heart"),
        pericardium,
        valves: Valves { mitral, aortic, tricuspid, pulmonary },
    };
    let mut beats = Vec::new();
    match top.and_then(|t| t.get("beats")) {
        Some(Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                let path = format!("beats[{i}]");
                let map = r.object(Some(item), &path);
                beats.push(BeatSpec {
                    duration_s: r.positive(map, "duration_s", &path),
                    elastance_scale: r.four(map, "elastance_scale", &path),
                    tau_scale: r.four(map, "tau_scale", &path),
                });
            }
        }
        Some(other) => r.problems.push(format!("beats: expected an array, got {}", kind(other))),
        None => r.problems.push("beats: missing".into()),
    }
    let mut segments = BTreeMap::new();
    if let Some(map) = top.and_then(|t| t.get("segments")).and_then(|v| r.object(Some(v), "segments")) {
        for (name, value) in map {
            let path = format!("segments.{name}");
            let m = r.object(Some(value), &path);
            let scaling = SegmentScaling {
                length: r.positive(m, "length", &path),
                radius: r.positive(m, "radius", &path),
                stiffness: r.positive(m, "stiffness", &path),
                k2: r.positive(m, "k2", &path),
            };
            segments.insert(name.clone(), scaling);
        }
    }
    let mut beds = BTreeMap::new();
    if let Some(map) = top.and_then(|t| t.get("beds")).and_then(|v| r.object(Some(v), "beds")) {
        for (name, value) in map {
            let path = format!("beds.{name}");
            let m = r.object(Some(value), &path);
            let mut bed = BedScaling {
                resistance: r.positive(m, "resistance", &path),
                arterial_compliance: r.positive(m, "arterial_compliance", &path),
                venous_compliance: r.positive(m, "venous_compliance", &path),
                ..BedScaling::default()
            };
            match m.and_then(|m| m.get("coronary_layers")) {
                None => {}
                Some(Value::Array(layers)) if layers.len() == 3 => {
                    for (i, layer) in layers.iter().enumerate() {
                        let path = format!("{path}.coronary_layers.{i}");
                        let l = r.object(Some(layer), &path);
                        bed.coronary_layers[i] = CoronaryLayerScaling {
                            r1: r.positive(l, "r1", &path),
                            r2: r.positive(l, "r2", &path),
                            v01: r.positive(l, "v01", &path),
                            v02: r.positive(l, "v02", &path),
                        };
                    }
                }
                Some(other) => r.problems.push(format!(
                    "{path}.coronary_layers: expected an array of three layers (subendocardial, midwall, subepicardial), got {}",
                    kind(other)
                )),
            }
            beds.insert(name.clone(), bed);
        }
    }
    let pressures_map = r.object(top.and_then(|t| t.get("pressures")), "pressures");
    let mut pressure = |key: &str| r.number(pressures_map, key, "pressures");
    let pressures = Pressures {
        systemic_arterial_reference_pa: pressure("systemic_arterial_reference_pa"),
        venous_reference_pa: pressure("venous_reference_pa"),
        pulmonary_arterial_reference_pa: pressure("pulmonary_arterial_reference_pa"),
        pulmonary_venous_reference_pa: pressure("pulmonary_venous_reference_pa"),
        zero_flow_pa: pressure("zero_flow_pa"),
        systemic_bed_reference_pa: pressure("systemic_bed_reference_pa"),
        pulmonary_bed_reference_pa: pressure("pulmonary_bed_reference_pa"),
        initial_systemic_arterial_bed_pa: pressure("initial_systemic_arterial_bed_pa"),
        initial_systemic_venous_bed_pa: pressure("initial_systemic_venous_bed_pa"),
        initial_pulmonary_arterial_bed_pa: pressure("initial_pulmonary_arterial_bed_pa"),
        initial_pulmonary_venous_bed_pa: pressure("initial_pulmonary_venous_bed_pa"),
    };
    let subject = Subject {
        heart: heart_parameters,
        first_onset_s: r.number(top, "first_onset_s", "subject"),
        beats,
        segments,
        beds,
        resistance_scale: r.positive(top, "resistance_scale", "subject"),
        pressures,
    };
    if r.problems.is_empty() {
        // The values are all there and finite; now the physics.
        r.problems.extend(subject.problems());
        let tables = anatomy::Tables::load().map_err(|e| SubjectFileError { problems: vec![e] })?;
        let segments = anatomy::network_segments(&tables).map_err(|e| SubjectFileError { problems: vec![e] })?;
        for name in subject.segments.keys() {
            if !segments.iter().any(|s| &s.name == name) {
                r.problems.push(format!("segments.{name}: no such segment in the network"));
            }
        }
        for (name, scaling) in &subject.beds {
            match tables.beds.iter().find(|b| &b.terminal == name) {
                None => r.problems.push(format!("beds.{name}: no bed has this terminal")),
                Some(bed)
                    if !bed.bed_type.starts_with("coronary")
                        && scaling.coronary_layers != [CoronaryLayerScaling::default(); 3] =>
                {
                    r.problems.push(format!(
                        "beds.{name}.coronary_layers: {name} is a {} bed, not a coronary one",
                        bed.bed_type
                    ))
                }
                Some(_) => {}
            }
        }
    }
    if r.problems.is_empty() {
        Ok(subject)
    } else {
        Err(SubjectFileError { problems: r.problems })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let text = serde_json::to_string_pretty(&subject_to_json(&subject)).unwrap();
        assert_eq!(subject_from_json(&text).unwrap(), subject);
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
            "heart.chambers.left_ventricle.max_elastance_pa_m3: must be positive",
            "heart.chambers.left_ventricle.initial_volume_m3: missing",
            "heart.valves.aortic.max_area_m2: expected a number, got a string",
            "beats[3].duration_s: must be positive",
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
        value["heart"]["chambers"]["left_ventricle"]["min_elastance_pa_m3"] = json!(1.0e12);
        value["segments"] = json!({ "aortic_rot": { "length": 1.0, "radius": 1.0, "stiffness": 1.0, "k2": 1.0 } });
        value["beats"] = json!([value["beats"][0]]);
        let text = subject_from_json(&value.to_string()).unwrap_err().to_string();
        assert!(text.contains("E_min ≤ E_max"), "{text}");
        assert!(text.contains("segments.aortic_rot: no such segment"), "{text}");
        assert!(text.contains("at least two beats"), "{text}");
        assert!(subject_from_json("{ not json").unwrap_err().to_string().contains("not valid JSON"));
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
            "beds.right_coronary.coronary_layers.1.r1: must be positive",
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
