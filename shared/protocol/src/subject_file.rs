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

/// The physical range a value of the subject file must lie in: wide enough for any adult the
/// population can draw (and the calibration's knobs on top), narrow enough to refuse a typo of
/// orders of magnitude — a stiffness of 1e300, an LV of 10 m³, a radius of 1e-30, a 1 ns beat.
#[derive(Clone, Copy)]
struct Range {
    /// The lowest value; `exclusive` makes it a strict bound (0 < v).
    low: f64,
    exclusive: bool,
    high: f64,
    /// What the bound means, in the file's units.
    meaning: &'static str,
}

const fn range(low: f64, high: f64, meaning: &'static str) -> Range {
    Range { low, exclusive: false, high, meaning }
}

const fn above_zero(high: f64, meaning: &'static str) -> Range {
    Range { low: 0.0, exclusive: true, high, meaning }
}

/// A multiplier of a baseline value (segment and bed scalings, the beats' scales).
const FACTOR: Range = range(0.01, 100.0, "a factor of the baseline, 1/100 to 100");
/// A chamber's elastance (Pa/m³): 7.5·10⁻⁴ to 75 mmHg/ml.
const ELASTANCE: Range = range(1e5, 1e10, "Pa/m³, 0.00075 to 75 mmHg/ml");
/// A chamber volume (m³): up to 1 L.
const CHAMBER_VOLUME: Range = range(0.0, 1e-3, "m³, 0 to 1 L");
/// A pressure (Pa): −75 to 750 mmHg.
const PRESSURE: Range = range(-1e4, 1e5, "Pa, -75 to 750 mmHg");

impl Range {
    fn contains(&self, v: f64) -> bool {
        (if self.exclusive { v > self.low } else { v >= self.low }) && v <= self.high
    }

    fn describe(&self) -> String {
        let low = if self.exclusive { format!("{} <", self.low) } else { format!("{} ≤", self.low) };
        format!("{low} v ≤ {} ({})", self.high, self.meaning)
    }
}

/// The closest of `known` to `key` (edit distance at most 3), to suggest for a misspelling.
fn closest<'a>(key: &str, known: &[&'a str]) -> Option<&'a str> {
    fn distance(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut previous = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let substitution = previous + usize::from(ca != *cb);
                previous = row[j + 1];
                row[j + 1] = substitution.min(row[j] + 1).min(previous + 1);
            }
        }
        row[b.len()]
    }
    known.iter().map(|k| (distance(key, k), *k)).filter(|(d, _)| *d <= 3).min().map(|(_, k)| k)
}

/// Reads values out of the tree, recording every problem with its path.
struct Reader {
    problems: Vec<String>,
}

impl Reader {
    /// Refuses keys of an object that the format does not have (a misspelt key beside the real
    /// one would otherwise be ignored), suggesting the closest known key.
    fn known_keys(&mut self, map: Option<&Map<String, Value>>, path: &str, known: &[&str]) {
        let Some(map) = map else { return };
        for key in map.keys().filter(|key| !known.contains(&key.as_str())) {
            let at = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            match closest(key, known) {
                Some(suggestion) => self.problems.push(format!("{at}: unknown key (did you mean {suggestion}?)")),
                None => self.problems.push(format!("{at}: unknown key (known here: {})", known.join(", "))),
            }
        }
    }

    /// A number within its physical range.
    fn within(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str, range: Range) -> f64 {
        let v = self.number(map, key, path);
        if v.is_finite() && !range.contains(v) {
            self.problems.push(format!("{path}.{key}: {v} is outside {}", range.describe()));
        }
        v
    }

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

    fn four(&mut self, map: Option<&Map<String, Value>>, key: &str, path: &str) -> [f64; 4] {
        let mut out = [f64::NAN; 4];
        let Some(map) = map else { return out };
        match map.get(key) {
            Some(Value::Array(items)) if items.len() == 4 => {
                for (slot, item) in out.iter_mut().zip(items) {
                    match item.as_f64() {
                        Some(v) if FACTOR.contains(v) => *slot = v,
                        _ => self
                            .problems
                            .push(format!("{path}.{key}: every entry must be {}, got {item}", FACTOR.describe())),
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

const CHAMBER_KEYS: [&str; 10] = [
    "max_elastance_pa_m3",
    "min_elastance_pa_m3",
    "unstressed_volume_m3",
    "source_resistance_s_m3",
    "initial_volume_m3",
    "m1",
    "m2",
    "tau1_fraction",
    "tau2_fraction",
    "onset_fraction",
];

fn read_chamber(r: &mut Reader, map: Option<&Map<String, Value>>, path: &str) -> ChamberSpec {
    r.known_keys(map, path, &CHAMBER_KEYS);
    let exponent = range(0.1, 100.0, "an exponent of the activation's Hill functions");
    let fraction = above_zero(2.0, "a fraction of the beat");
    ChamberSpec {
        max_elastance_pa_m3: r.within(map, "max_elastance_pa_m3", path, ELASTANCE),
        min_elastance_pa_m3: r.within(map, "min_elastance_pa_m3", path, ELASTANCE),
        unstressed_volume_m3: r.within(map, "unstressed_volume_m3", path, CHAMBER_VOLUME),
        source_resistance_s_m3: r.within(map, "source_resistance_s_m3", path, range(0.0, 1e6, "s/m³")),
        initial_volume_m3: r.within(map, "initial_volume_m3", path, above_zero(1e-3, "m³, up to 1 L")),
        shape: ActivationShape {
            m1: r.within(map, "m1", path, exponent),
            m2: r.within(map, "m2", path, exponent),
            tau1_fraction: r.within(map, "tau1_fraction", path, fraction),
            tau2_fraction: r.within(map, "tau2_fraction", path, fraction),
            onset_fraction: r.within(map, "onset_fraction", path, range(-1.0, 1.0, "a fraction of the beat")),
        },
    }
}

const VALVE_KEYS: [&str; 5] =
    ["max_area_m2", "min_area_m2", "effective_length_m", "opening_rate_per_pa_s", "closing_rate_per_pa_s"];

fn read_valve(r: &mut Reader, map: Option<&Map<String, Value>>, path: &str) -> ValveSpec {
    r.known_keys(map, path, &VALVE_KEYS);
    let rate = range(1e-4, 100.0, "1/(Pa·s)");
    ValveSpec {
        max_area_m2: r.within(map, "max_area_m2", path, above_zero(2e-3, "m², up to 20 cm²")),
        min_area_m2: r.within(map, "min_area_m2", path, range(0.0, 2e-3, "m², up to 20 cm²")),
        effective_length_m: r.within(map, "effective_length_m", path, range(1e-4, 0.1, "m, 0.1 mm to 10 cm")),
        opening_rate_per_pa_s: r.within(map, "opening_rate_per_pa_s", path, rate),
        closing_rate_per_pa_s: r.within(map, "closing_rate_per_pa_s", path, rate),
    }
}

const PRESSURE_KEYS: [&str; 11] = [
    "systemic_arterial_reference_pa",
    "venous_reference_pa",
    "pulmonary_arterial_reference_pa",
    "pulmonary_venous_reference_pa",
    "zero_flow_pa",
    "systemic_bed_reference_pa",
    "pulmonary_bed_reference_pa",
    "initial_systemic_arterial_bed_pa",
    "initial_systemic_venous_bed_pa",
    "initial_pulmonary_arterial_bed_pa",
    "initial_pulmonary_venous_bed_pa",
];

/// Reads and validates a subject file: every key known, every value within its physical range.
pub fn subject_from_json(text: &str) -> Result<Subject, SubjectFileError> {
    let root: Value =
        serde_json::from_str(text).map_err(|e| SubjectFileError { problems: vec![format!("not valid JSON: {e}")] })?;
    let mut r = Reader { problems: Vec::new() };
    let top = r.object(Some(&root), "subject");
    r.known_keys(
        top,
        "",
        &["format", "heart", "first_onset_s", "beats", "segments", "beds", "resistance_scale", "pressures"],
    );
    match top.and_then(|t| t.get("format")) {
        Some(Value::String(f)) if f == SUBJECT_FORMAT => {}
        Some(other) => r.problems.push(format!("format: expected {SUBJECT_FORMAT:?}, got {other}")),
        None => r.problems.push(format!("format: missing (expected {SUBJECT_FORMAT:?})")),
    }
    let heart = r.object(top.and_then(|t| t.get("heart")), "heart");
    r.known_keys(
        heart,
        "heart",
        &[
            "chambers",
            "ventricular_septum_elastance_pa_m3",
            "atrial_septum_elastance_pa_m3",
            "av_piston_pa_s_m6",
            "pericardium",
            "valves",
        ],
    );
    let chambers_map = r.object(heart.and_then(|h| h.get("chambers")), "heart.chambers");
    r.known_keys(chambers_map, "heart.chambers", &CHAMBERS);
    let chambers = CHAMBERS.map(|name| {
        let path = format!("heart.chambers.{name}");
        let map = r.object(chambers_map.and_then(|c| c.get(name)), &path);
        read_chamber(&mut r, map, &path)
    });
    let valves_map = r.object(heart.and_then(|h| h.get("valves")), "heart.valves");
    r.known_keys(valves_map, "heart.valves", &VALVES);
    let [mitral, aortic, tricuspid, pulmonary] = VALVES.map(|name| {
        let path = format!("heart.valves.{name}");
        let map = r.object(valves_map.and_then(|v| v.get(name)), &path);
        read_valve(&mut r, map, &path)
    });
    let pericardium_map = r.object(heart.and_then(|h| h.get("pericardium")), "heart.pericardium");
    let pericardium_keys =
        ["stiffness_pa", "reference_volume_m3", "volume_scale_m3", "fluid_volume_m3", "myocardial_volume_m3"];
    r.known_keys(pericardium_map, "heart.pericardium", &pericardium_keys);
    let sac_volume = range(0.0, 3e-3, "m³, up to 3 L");
    let pericardium = PericardiumSpec {
        stiffness_pa: r.within(pericardium_map, "stiffness_pa", "heart.pericardium", range(0.1, 1e4, "Pa")),
        reference_volume_m3: r.within(
            pericardium_map,
            "reference_volume_m3",
            "heart.pericardium",
            above_zero(3e-3, "m³, up to 3 L"),
        ),
        volume_scale_m3: r.within(pericardium_map, "volume_scale_m3", "heart.pericardium", above_zero(1e-3, "m³")),
        fluid_volume_m3: r.within(pericardium_map, "fluid_volume_m3", "heart.pericardium", sac_volume),
        myocardial_volume_m3: r.within(pericardium_map, "myocardial_volume_m3", "heart.pericardium", sac_volume),
    };
    let septum = range(1e6, 1e12, "Pa/m³");
    let heart_parameters = HeartParameters {
        chambers,
        ventricular_septum_elastance_pa_m3: r.within(heart, "ventricular_septum_elastance_pa_m3", "heart", septum),
        atrial_septum_elastance_pa_m3: r.within(heart, "atrial_septum_elastance_pa_m3", "heart", septum),
        av_piston_pa_s_m6: r.within(heart, "av_piston_pa_s_m6", "heart", range(0.0, 1e14, "Pa·s/m⁶")),
        pericardium,
        valves: Valves { mitral, aortic, tricuspid, pulmonary },
    };
    let mut beats = Vec::new();
    match top.and_then(|t| t.get("beats")) {
        Some(Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                let path = format!("beats[{i}]");
                let map = r.object(Some(item), &path);
                r.known_keys(map, &path, &["duration_s", "elastance_scale", "tau_scale"]);
                beats.push(BeatSpec {
                    duration_s: r.within(map, "duration_s", &path, range(0.2, 3.0, "s, 20 to 300 beats per minute")),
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
            r.known_keys(m, &path, &["length", "radius", "stiffness", "k2"]);
            let scaling = SegmentScaling {
                length: r.within(m, "length", &path, FACTOR),
                radius: r.within(m, "radius", &path, FACTOR),
                stiffness: r.within(m, "stiffness", &path, FACTOR),
                k2: r.within(m, "k2", &path, FACTOR),
            };
            segments.insert(name.clone(), scaling);
        }
    }
    let mut beds = BTreeMap::new();
    if let Some(map) = top.and_then(|t| t.get("beds")).and_then(|v| r.object(Some(v), "beds")) {
        for (name, value) in map {
            let path = format!("beds.{name}");
            let m = r.object(Some(value), &path);
            r.known_keys(m, &path, &["resistance", "arterial_compliance", "venous_compliance", "coronary_layers"]);
            let mut bed = BedScaling {
                resistance: r.within(m, "resistance", &path, FACTOR),
                arterial_compliance: r.within(m, "arterial_compliance", &path, FACTOR),
                venous_compliance: r.within(m, "venous_compliance", &path, FACTOR),
                ..BedScaling::default()
            };
            match m.and_then(|m| m.get("coronary_layers")) {
                None => {}
                Some(Value::Array(layers)) if layers.len() == 3 => {
                    for (i, layer) in layers.iter().enumerate() {
                        let path = format!("{path}.coronary_layers.{i}");
                        let l = r.object(Some(layer), &path);
                        r.known_keys(l, &path, &["r1", "r2", "v01", "v02"]);
                        bed.coronary_layers[i] = CoronaryLayerScaling {
                            r1: r.within(l, "r1", &path, FACTOR),
                            r2: r.within(l, "r2", &path, FACTOR),
                            v01: r.within(l, "v01", &path, FACTOR),
                            v02: r.within(l, "v02", &path, FACTOR),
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
    r.known_keys(pressures_map, "pressures", &PRESSURE_KEYS);
    let mut pressure = |key: &str| r.within(pressures_map, key, "pressures", PRESSURE);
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
        first_onset_s: r.within(top, "first_onset_s", "subject", range(-3.0, 3.0, "s")),
        beats,
        segments,
        beds,
        resistance_scale: r.within(top, "resistance_scale", "subject", FACTOR),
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
