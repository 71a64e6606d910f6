//! The calibration knobs: the constants of [`Subject::baseline`] that docs/model.md lists as
//! reconstructed or as literature starting values, each with a name, a unit people read and
//! physical bounds. A study's `[model]` table sets them (the sampled population is then the
//! perturbation of that baseline), and `coordinator calibrate` varies them against the paper's
//! acceptance statistics. Values are in the units of their names (mmHg, mL, s).

use std::collections::BTreeMap;
use std::sync::OnceLock;

use crate::{Subject, Tables};

/// The calibration of issue 29 that [`Subject::baseline`] carries on top of
/// [`Subject::literature`]: wave 2's point 6 (`docs/calibration/wave-2/design.csv`, evaluation
/// calibration-3c40aba8), the least implausible evaluated point of the history match over both
/// waves (largest implausibility 2.77; docs/model.md, "History matching"), checked on 500
/// subjects of seed 1225 (`coordinator/studies/calibration-check-29.toml`). No point lies in every
/// band (outcome 2 of the issue); this one misses the fewest by the least.
pub const CALIBRATION: [(&str, f64); 8] = [
    ("systemic_arterial_radius_scale", 1.1554362462184007),
    ("source_resistance_s_per_ml", 0.000641578900592025),
    ("lv_max_elastance_mmhg_per_ml", 4.033755608572933),
    ("lv_unstressed_volume_ml", 11.727142556359244),
    ("resistance_scale", 0.6735450430540607),
    ("bed_arterial_compliance_scale", 2.7624418128858084),
    ("aortic_valve_area_cm2", 6.533616703050771),
    ("radial_share_of_forearm_flow", 0.08289323885867818),
];

/// [`Subject::literature`] with [`CALIBRATION`] set, made once. The tables and the knobs are
/// compiled in, and a test checks that they make a valid subject.
pub(crate) fn calibrated_baseline() -> &'static Subject {
    static BASELINE: OnceLock<Subject> = OnceLock::new();
    BASELINE.get_or_init(|| {
        let tables = Tables::load().expect("the compiled-in tables load");
        let mut subject = Subject::literature();
        for (name, value) in CALIBRATION {
            let knob = knob(name).expect("every calibrated knob exists");
            (knob.set)(&mut subject, &tables, value);
        }
        subject
    })
}

const MMHG: f64 = 133.322_387_415;
const ML: f64 = 1.0e-6;

/// The chambers in [`crate::HeartParameters::chambers`].
const LA: usize = 0;
const LV: usize = 1;
const RA: usize = 2;
const RV: usize = 3;

/// One knob: a constant of the baseline subject.
#[derive(Clone, Copy)]
pub struct Knob {
    /// Its key in a study's `[model]` table, with its unit.
    pub name: &'static str,
    /// What it is, in the paper's or MS2015's terms.
    pub description: &'static str,
    /// The physical range a value must lie in (inclusive).
    pub low: f64,
    pub high: f64,
    get: fn(&Subject, &Tables) -> f64,
    set: fn(&mut Subject, &Tables, f64),
}

impl Knob {
    /// The knob's value in `subject`, in its unit.
    pub fn value(&self, subject: &Subject, tables: &Tables) -> f64 {
        (self.get)(subject, tables)
    }
}

impl std::fmt::Debug for Knob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Knob").field("name", &self.name).finish()
    }
}

fn mmhg_per_ml(pa_per_m3: f64) -> f64 {
    pa_per_m3 * ML / MMHG
}

fn pa_per_m3(mmhg_per_ml: f64) -> f64 {
    mmhg_per_ml * MMHG / ML
}

/// The forearm beds of each arm: the radial, ulnar and interosseous terminals (the hand's arteries
/// are not in the network, so the three share the forearm's and the hand's flow).
const FOREARM_BEDS: [[&str; 3]; 2] =
    [["left_radial", "left_ulnar_2", "left_interosseous"], ["right_radial", "right_ulnar_2", "right_interosseous"]];

/// The conductances 1/R0 of one arm's forearm beds with the subject's bed factors (the common
/// resistance scale left out: it scales all three alike).
fn forearm_conductances(subject: &Subject, tables: &Tables, arm: usize) -> [f64; 3] {
    FOREARM_BEDS[arm].map(|terminal| {
        let r0 = tables.beds.iter().find(|b| b.terminal == terminal).map_or(f64::INFINITY, |b| b.r0_pa_s_m3);
        1.0 / (r0 * subject.bed_scaling(terminal).resistance)
    })
}

/// Multiplies the three forearm beds' resistance factors of every arm by `factors(arm)`.
fn scale_forearm_resistances(subject: &mut Subject, factors: impl Fn(usize) -> [f64; 3]) {
    for (arm, beds) in FOREARM_BEDS.iter().enumerate() {
        for (terminal, factor) in beds.iter().zip(factors(arm)) {
            subject.beds.entry(terminal.to_string()).or_default().resistance *= factor;
        }
    }
}

/// The radial bed's share of the left forearm's conductance (the arms are kept alike).
fn radial_share(subject: &Subject, tables: &Tables) -> f64 {
    let g = forearm_conductances(subject, tables, 0);
    g[0] / g.iter().sum::<f64>()
}

/// The left forearm's conductance relative to the tables'.
fn forearm_conductance_scale(subject: &Subject, tables: &Tables) -> f64 {
    let now: f64 = forearm_conductances(subject, tables, 0).iter().sum();
    let tables_own: f64 =
        forearm_conductances(&Subject { beds: BTreeMap::new(), ..subject.clone() }, tables, 0).iter().sum();
    now / tables_own
}

/// A knob on one constant of one chamber.
macro_rules! chamber_knob {
    ($name:literal, $description:literal, $chamber:expr, $low:literal, $high:literal, elastance $field:ident) => {
        Knob {
            name: $name,
            description: $description,
            low: $low,
            high: $high,
            get: |s, _| mmhg_per_ml(s.heart.chambers[$chamber].$field),
            set: |s, _, v| s.heart.chambers[$chamber].$field = pa_per_m3(v),
        }
    };
    ($name:literal, $description:literal, $chamber:expr, $low:literal, $high:literal, volume) => {
        Knob {
            name: $name,
            description: $description,
            low: $low,
            high: $high,
            get: |s, _| s.heart.chambers[$chamber].unstressed_volume_m3 / ML,
            set: |s, _, v| s.heart.chambers[$chamber].unstressed_volume_m3 = v * ML,
        }
    };
}

/// The two knobs of one valve: its open area A_eff,max (cm²) and its effective length l_eff (cm).
macro_rules! valve_knobs {
    ($area:literal, $length:literal, $valve:ident) => {
        [
            Knob {
                name: $area,
                description: concat!("A_eff,max of the ", stringify!($valve), " valve"),
                low: 1.0,
                high: 15.0,
                get: |s, _| s.heart.valves.$valve.max_area_m2 * 1e4,
                set: |s, _, v| s.heart.valves.$valve.max_area_m2 = v * 1e-4,
            },
            Knob {
                name: $length,
                description: concat!("l_eff of the ", stringify!($valve), " valve (its inertance ρ l_eff / A_eff)"),
                low: 0.1,
                high: 5.0,
                get: |s, _| s.heart.valves.$valve.effective_length_m * 1e2,
                set: |s, _, v| s.heart.valves.$valve.effective_length_m = v * 1e-2,
            },
        ]
    };
}

const MITRAL: [Knob; 2] = valve_knobs!("mitral_valve_area_cm2", "mitral_valve_length_cm", mitral);
const AORTIC: [Knob; 2] = valve_knobs!("aortic_valve_area_cm2", "aortic_valve_length_cm", aortic);
const TRICUSPID: [Knob; 2] = valve_knobs!("tricuspid_valve_area_cm2", "tricuspid_valve_length_cm", tricuspid);
const PULMONARY: [Knob; 2] = valve_knobs!("pulmonary_valve_area_cm2", "pulmonary_valve_length_cm", pulmonary);

/// Every knob: the heart's chambers, the valves, the beds, the walls and the coronary layers.
pub const KNOBS: &[Knob] = &[
    chamber_knob!("lv_max_elastance_mmhg_per_ml", "LV free-wall E_max", LV, 0.5, 10.0, elastance max_elastance_pa_m3),
    chamber_knob!("lv_min_elastance_mmhg_per_ml", "LV free-wall E_min", LV, 0.01, 1.0, elastance min_elastance_pa_m3),
    chamber_knob!("lv_unstressed_volume_ml", "LV V0 (volume at zero pressure)", LV, 0.0, 100.0, volume),
    chamber_knob!("rv_max_elastance_mmhg_per_ml", "RV free-wall E_max", RV, 0.1, 5.0, elastance max_elastance_pa_m3),
    chamber_knob!("rv_min_elastance_mmhg_per_ml", "RV free-wall E_min", RV, 0.005, 1.0, elastance min_elastance_pa_m3),
    chamber_knob!("rv_unstressed_volume_ml", "RV V0 (volume at zero pressure)", RV, 0.0, 100.0, volume),
    chamber_knob!("la_max_elastance_mmhg_per_ml", "LA free-wall E_max", LA, 0.05, 2.0, elastance max_elastance_pa_m3),
    chamber_knob!("la_min_elastance_mmhg_per_ml", "LA free-wall E_min", LA, 0.01, 1.0, elastance min_elastance_pa_m3),
    chamber_knob!("la_unstressed_volume_ml", "LA V0 (volume at zero pressure)", LA, 0.0, 50.0, volume),
    chamber_knob!("ra_max_elastance_mmhg_per_ml", "RA free-wall E_max", RA, 0.05, 2.0, elastance max_elastance_pa_m3),
    chamber_knob!("ra_min_elastance_mmhg_per_ml", "RA free-wall E_min", RA, 0.01, 1.0, elastance min_elastance_pa_m3),
    chamber_knob!("ra_unstressed_volume_ml", "RA V0 (volume at zero pressure)", RA, 0.0, 50.0, volume),
    Knob {
        name: "source_resistance_s_per_ml",
        description: "K_s of both ventricles (p ∝ 1 − K_s q)",
        low: 0.0,
        high: 0.01,
        get: |s, _| s.heart.chambers[LV].source_resistance_s_m3 * ML,
        set: |s, _, v| {
            for c in [LV, RV] {
                s.heart.chambers[c].source_resistance_s_m3 = v / ML;
            }
        },
    },
    Knob {
        name: "av_piston_mmhg_s_per_ml2",
        description: "μ_AV, the AV-plane piston (E_nat − μ_AV q)",
        low: 0.0,
        high: 0.05,
        get: |s, _| s.heart.av_piston_pa_s_m6 * ML * ML / MMHG,
        set: |s, _, v| s.heart.av_piston_pa_s_m6 = v * MMHG / (ML * ML),
    },
    MITRAL[0],
    MITRAL[1],
    AORTIC[0],
    AORTIC[1],
    TRICUSPID[0],
    TRICUSPID[1],
    PULMONARY[0],
    PULMONARY[1],
    Knob {
        name: "resistance_scale",
        description: "every bed's R0 relative to the tables' (the population's mean, 1.2 R̄0)",
        low: 0.2,
        high: 3.0,
        get: |s, _| s.resistance_scale,
        set: |s, _, v| s.resistance_scale = v,
    },
    Knob {
        name: "bed_arterial_compliance_scale",
        description: "every bed's arterial compliance C_art relative to the tables'",
        low: 0.1,
        high: 10.0,
        get: |s, _| s.beds.values().next().map_or(1.0, |b| b.arterial_compliance),
        set: |s, tables, v| {
            for bed in &tables.beds {
                s.beds.entry(bed.terminal.clone()).or_default().arterial_compliance = v;
            }
        },
    },
    Knob {
        name: "forearm_bed_conductance_scale",
        description: "both forearms' bed conductance (radial, ulnar, interosseous) relative to the tables'",
        low: 0.1,
        high: 3.0,
        get: forearm_conductance_scale,
        set: |s, tables, v| {
            let factor = forearm_conductance_scale(s, tables) / v;
            scale_forearm_resistances(s, |_| [factor; 3]);
        },
    },
    Knob {
        name: "radial_share_of_forearm_flow",
        description: "the radial bed's share of its forearm's bed conductance, the forearm's total kept \
                      (the tables split by outlet area: 0.215)",
        low: 0.02,
        high: 0.8,
        get: radial_share,
        set: |s, tables, v| {
            let share = radial_share(s, tables);
            // Conductances g_r → v G, the others × (1 − v)/(1 − share): the total G stays.
            let (radial, others) = (share / v, (1.0 - share) / (1.0 - v));
            scale_forearm_resistances(s, |_| [radial, others, others]);
        },
    },
    Knob {
        name: "systemic_arterial_reference_mmhg",
        description: "P0 of the systemic arteries' tube law (the pressure at the tables' radii)",
        low: 0.0,
        high: 150.0,
        get: |s, _| s.pressures.systemic_arterial_reference_pa / MMHG,
        set: |s, _, v| s.pressures.systemic_arterial_reference_pa = v * MMHG,
    },
    Knob {
        name: "systemic_arterial_radius_scale",
        description: "the aorta's and systemic arteries' radii relative to the tables' (PWDB's network: √1.5)",
        low: 0.7,
        high: 1.5,
        get: |s, _| s.network.systemic_arterial_radius_scale,
        set: |s, _, v| s.network.systemic_arterial_radius_scale = v,
    },
    Knob {
        name: "venous_k1_scale",
        description: "the systemic veins' Olufsen k1 relative to the tables' (1.9e4 Pa)",
        low: 0.1,
        high: 10.0,
        get: |s, _| s.network.venous_k1_scale,
        set: |s, _, v| s.network.venous_k1_scale = v,
    },
    Knob {
        name: "venous_k2_scale",
        description: "the systemic veins' Olufsen k2 relative to the tables' (−900 m⁻¹)",
        low: 0.1,
        high: 3.0,
        get: |s, _| s.network.venous_k2_scale,
        set: |s, _, v| s.network.venous_k2_scale = v,
    },
    Knob {
        name: "venous_k3_scale",
        description: "the systemic veins' Olufsen k3 relative to the tables' (2.1e3 Pa)",
        low: 0.1,
        high: 10.0,
        get: |s, _| s.network.venous_k3_scale,
        set: |s, _, v| s.network.venous_k3_scale = v,
    },
    Knob {
        name: "systemic_bed_reference_mmhg",
        description: "p_tm0 of the systemic beds' R_vb",
        low: 10.0,
        high: 200.0,
        get: |s, _| s.pressures.systemic_bed_reference_pa / MMHG,
        set: |s, _, v| s.pressures.systemic_bed_reference_pa = v * MMHG,
    },
    Knob {
        name: "zero_flow_mmhg",
        description: "P_zf of the beds' R_vb (below the pulmonary beds' 12 mmHg p_tm0)",
        low: 0.0,
        high: 10.0,
        get: |s, _| s.pressures.zero_flow_pa / MMHG,
        set: |s, _, v| s.pressures.zero_flow_pa = v * MMHG,
    },
    Knob {
        name: "coronary_epicardial_ratio",
        description: "the subepicardial coronary layer's R and C over the subendocardial's",
        low: 0.2,
        high: 5.0,
        get: |s, _| s.network.coronary_epicardial_ratio,
        set: |s, _, v| s.network.coronary_epicardial_ratio = v,
    },
    Knob {
        name: "coronary_midwall_ratio",
        description: "the midwall coronary layer's R and C over the subendocardial's",
        low: 0.2,
        high: 5.0,
        get: |s, _| s.network.coronary_midwall_ratio,
        set: |s, _, v| s.network.coronary_midwall_ratio = v,
    },
    Knob {
        name: "coronary_contraction_volume_ml",
        description: "V_c of the intramyocardial pressure's contraction term (p_im = f p_V + V_c E_fw)",
        low: 0.0,
        high: 30.0,
        get: |s, _| s.network.coronary_contraction_volume_m3 / ML,
        set: |s, _, v| s.network.coronary_contraction_volume_m3 = v * ML,
    },
    Knob {
        name: "wall_viscosity_scale",
        description: "the arteries' wall viscosity as a factor of MS2015's Γ = 400 g/s + 100 g·cm/s / D (0: the paper's elastic wall)",
        low: 0.0,
        high: 10.0,
        get: |s, _| s.network.wall_viscosity_scale,
        set: |s, _, v| s.network.wall_viscosity_scale = v,
    },
];

/// The knob of this name.
pub fn knob(name: &str) -> Option<&'static Knob> {
    KNOBS.iter().find(|k| k.name == name)
}

/// The knobs' names, for messages.
pub fn knob_names() -> Vec<&'static str> {
    KNOBS.iter().map(|k| k.name).collect()
}

impl Subject {
    /// [`Subject::baseline`] with these knobs set (name → value in its unit): every problem at
    /// once otherwise, each naming `model.<knob>` — an unknown name (with the known ones), a
    /// value outside its bounds, or a baseline the values make unphysical.
    pub fn baseline_with(tables: &Tables, knobs: &BTreeMap<String, f64>) -> Result<Subject, Vec<String>> {
        let mut subject = Subject::baseline();
        let mut problems = Vec::new();
        for (name, &value) in knobs {
            match knob(name) {
                None => problems.push(format!("model.{name}: unknown knob (known: {})", knob_names().join(", "))),
                Some(k) if !(value.is_finite() && (k.low..=k.high).contains(&value)) => problems
                    .push(format!("model.{name}: {value} is outside {} … {} ({})", k.low, k.high, k.description)),
                Some(k) => (k.set)(&mut subject, tables, value),
            }
        }
        if problems.is_empty() {
            problems.extend(subject.problems().into_iter().map(|p| format!("model: the baseline it makes: {p}")));
        }
        if problems.is_empty() {
            Ok(subject)
        } else {
            Err(problems)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_knob_reads_back_what_it_sets_and_the_baseline_lies_within_its_bounds() {
        let tables = Tables::load().unwrap();
        for k in KNOBS {
            let at_baseline = k.value(&Subject::baseline(), &tables);
            assert!((k.low..=k.high).contains(&at_baseline), "{}: baseline {at_baseline}", k.name);
            // Halfway down to the lowest value (a quarter of the way up where the baseline is it),
            // so that each knob alone keeps the baseline physical (an atrial E_min below its E_max).
            let target =
                if at_baseline > k.low { 0.5 * (k.low + at_baseline) } else { k.low + 0.25 * (k.high - k.low) };
            let knobs = BTreeMap::from([(k.name.to_string(), target)]);
            let subject = Subject::baseline_with(&tables, &knobs).unwrap_or_else(|p| panic!("{}: {p:?}", k.name));
            assert!((k.value(&subject, &tables) - target).abs() <= 1e-12 * target.abs().max(1.0), "{}", k.name);
            assert_ne!(subject, Subject::baseline(), "{} changes nothing", k.name);
        }
        assert_eq!(Subject::baseline_with(&tables, &BTreeMap::new()).unwrap(), Subject::baseline());
    }

    #[test]
    fn the_baseline_is_the_literature_subject_with_the_calibration_and_valid() {
        let tables = Tables::load().unwrap();
        let baseline = Subject::baseline();
        assert!(baseline.problems().is_empty(), "{:?}", baseline.problems());
        for (name, value) in CALIBRATION {
            let k = knob(name).unwrap();
            assert!((k.low..=k.high).contains(&value), "{name}: {value} outside its knob's range");
            let read = k.value(&baseline, &tables);
            assert!((read - value).abs() <= 1e-12 * value.abs(), "{name}: {read} against {value}");
        }
        // Every other knob is the literature subject's.
        let literature = Subject::literature();
        for k in KNOBS.iter().filter(|k| CALIBRATION.iter().all(|(name, _)| *name != k.name)) {
            assert_eq!(k.value(&baseline, &tables), k.value(&literature, &tables), "{}", k.name);
        }
        assert_ne!(baseline, literature);
    }

    #[test]
    fn bad_knobs_are_reported_together_by_name() {
        let tables = Tables::load().unwrap();
        let knobs = BTreeMap::from([
            ("lv_max_elastanse_mmhg_per_ml".to_string(), 3.0),
            ("resistance_scale".to_string(), 30.0),
            ("zero_flow_mmhg".to_string(), f64::NAN),
        ]);
        let problems = Subject::baseline_with(&tables, &knobs).unwrap_err();
        assert_eq!(problems.len(), 3, "{problems:#?}");
        assert!(problems[0].starts_with("model.lv_max_elastanse_mmhg_per_ml: unknown knob (known: lv_max_elastance"));
        assert!(problems.iter().any(|p| p.starts_with("model.resistance_scale: 30 is outside 0.2 … 3")));
        assert!(problems.iter().any(|p| p.starts_with("model.zero_flow_mmhg: NaN")));
        // An E_min above E_max makes an unphysical baseline, though each lies within its bounds.
        let knobs = BTreeMap::from([
            ("lv_max_elastance_mmhg_per_ml".to_string(), 0.6),
            ("lv_min_elastance_mmhg_per_ml".to_string(), 0.9),
        ]);
        let problems = Subject::baseline_with(&tables, &knobs).unwrap_err();
        assert!(problems[0].starts_with("model: the baseline it makes:"), "{problems:?}");
    }
}
