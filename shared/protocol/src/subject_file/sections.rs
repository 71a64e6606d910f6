//! The sections of the subject file, one reader each: the heart (chambers, valves,
//! pericardium, septa), the beats, the segments' and beds' scalings, and the pressures.

use std::collections::BTreeMap;

use anatomy::{BedScaling, CoronaryLayerScaling, HeartParameters, NetworkConstants, Pressures, SegmentScaling, Valves};
use circulation::lumped_models::{ActivationShape, BeatSpec, ChamberSpec, PericardiumSpec, ValveSpec};
use serde_json::{Map, Value};

use super::reader::{above_zero, kind, range, SubjectFileReader, CHAMBER_VOLUME, ELASTANCE, FACTOR, PRESSURE};
use super::{CHAMBERS, VALVES};

type Object<'a> = Option<&'a Map<String, Value>>;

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

fn read_chamber(r: &mut SubjectFileReader, map: Option<&Map<String, Value>>, path: &str) -> ChamberSpec {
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

fn read_valve(r: &mut SubjectFileReader, map: Option<&Map<String, Value>>, path: &str) -> ValveSpec {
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

pub(super) fn read_heart(r: &mut SubjectFileReader, top: Object) -> HeartParameters {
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
        read_chamber(r, map, &path)
    });
    let valves_map = r.object(heart.and_then(|h| h.get("valves")), "heart.valves");
    r.known_keys(valves_map, "heart.valves", &VALVES);
    let [mitral, aortic, tricuspid, pulmonary] = VALVES.map(|name| {
        let path = format!("heart.valves.{name}");
        let map = r.object(valves_map.and_then(|v| v.get(name)), &path);
        read_valve(r, map, &path)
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
    HeartParameters {
        chambers,
        ventricular_septum_elastance_pa_m3: r.within(heart, "ventricular_septum_elastance_pa_m3", "heart", septum),
        atrial_septum_elastance_pa_m3: r.within(heart, "atrial_septum_elastance_pa_m3", "heart", septum),
        av_piston_pa_s_m6: r.within(heart, "av_piston_pa_s_m6", "heart", range(0.0, 1e14, "Pa·s/m⁶")),
        pericardium,
        valves: Valves { mitral, aortic, tricuspid, pulmonary },
    }
}

pub(super) fn read_beats(r: &mut SubjectFileReader, top: Object) -> Vec<BeatSpec> {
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
    beats
}

pub(super) fn read_segments(r: &mut SubjectFileReader, top: Object) -> BTreeMap<String, SegmentScaling> {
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
    segments
}

pub(super) fn read_beds(r: &mut SubjectFileReader, top: Object) -> BTreeMap<String, BedScaling> {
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
    beds
}

pub(super) fn read_pressures(r: &mut SubjectFileReader, top: Object) -> Pressures {
    let pressures_map = r.object(top.and_then(|t| t.get("pressures")), "pressures");
    r.known_keys(pressures_map, "pressures", &PRESSURE_KEYS);
    let mut pressure = |key: &str| r.within(pressures_map, key, "pressures", PRESSURE);
    Pressures {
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
    }
}

/// The optional `network` section (the reconstruction's group constants): absent, the tables as
/// they stand ([`NetworkConstants::default`]), so files written before it read as they did.
pub(super) fn read_network(r: &mut SubjectFileReader, top: Object) -> NetworkConstants {
    let Some(value) = top.and_then(|t| t.get("network")) else { return NetworkConstants::default() };
    let map = r.object(Some(value), "network");
    let names = NetworkConstants::default().entries().map(|(name, _)| name);
    r.known_keys(map, "network", &names);
    let contraction = range(0.0, 1e-4, "m³, up to 100 mL");
    let viscosity = range(0.0, 10.0, "a factor of MS2015's wall viscosity, 0 (elastic) to 10");
    let values = names.map(|name| {
        // Files from before the viscoelastic option have no wall_viscosity_scale: elastic.
        if name == "wall_viscosity_scale" && map.is_some_and(|m| !m.contains_key(name)) {
            return (name, 0.0);
        }
        let allowed = match name {
            "coronary_contraction_volume_m3" => contraction,
            "wall_viscosity_scale" => viscosity,
            _ => FACTOR,
        };
        (name, r.within(map, name, "network", allowed))
    });
    // Every name is there (a missing one is a problem already, read as NaN).
    NetworkConstants::from_entries(|name| values.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)).unwrap_or_default()
}
