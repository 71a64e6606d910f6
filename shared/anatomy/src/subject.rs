//! A virtual subject: every parameter the closed-loop model needs beyond the network tables.
//! [`Subject::baseline`] is the reconstruction of Mynard & Smolich's (2015) baseline adult at
//! HR 75; the sampled population (the virtual-subjects issue) perturbs it. SI units.
//!
//! Values marked *to calibrate* are literature starting points for the quantities the notes
//! say are unknown (`docs/model.md` records them and the calibration against the targets).

use std::collections::BTreeMap;

use circulation::lumped_models::{ActivationShape, BeatSpec, ChamberSpec, PericardiumSpec, ValveSpec};

const MMHG: f64 = 133.322_387_415;
const ML: f64 = 1.0e-6;

/// mmHg/mL → Pa/m³.
fn elastance(mmhg_per_ml: f64) -> f64 {
    mmhg_per_ml * MMHG / ML
}

/// cm² dyn⁻¹ s⁻¹ → m²·N⁻¹·s⁻¹ = 1/(Pa·s).
fn valve_rate(cgs: f64) -> f64 {
    cgs * 10.0
}

/// Multipliers of one segment's geometry and wall (all 1 at baseline). `stiffness` multiplies
/// Olufsen's k1 and k3 (so c0 scales with its square root); `k2` multiplies k2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentScaling {
    pub length: f64,
    pub radius: f64,
    pub stiffness: f64,
    pub k2: f64,
}

impl Default for SegmentScaling {
    fn default() -> Self {
        SegmentScaling { length: 1.0, radius: 1.0, stiffness: 1.0, k2: 1.0 }
    }
}

/// Multipliers of one bed's table values (all 1 at baseline): its reference resistance R0, its
/// arterial and venous compliances, and (coronary beds only) each layer's R1, R2, V0,1 and V0,2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BedScaling {
    pub resistance: f64,
    pub arterial_compliance: f64,
    pub venous_compliance: f64,
    /// Subendocardial, midwall, subepicardial; ignored by the other bed kinds.
    pub coronary_layers: [CoronaryLayerScaling; 3],
}

impl Default for BedScaling {
    fn default() -> Self {
        BedScaling {
            resistance: 1.0,
            arterial_compliance: 1.0,
            venous_compliance: 1.0,
            coronary_layers: [CoronaryLayerScaling::default(); 3],
        }
    }
}

impl BedScaling {
    /// Every multiplier, named as in the subject file (`coronary_layers.<i>.<name>`).
    pub fn factors(&self) -> Vec<(String, f64)> {
        let mut all = vec![
            ("resistance".to_string(), self.resistance),
            ("arterial_compliance".to_string(), self.arterial_compliance),
            ("venous_compliance".to_string(), self.venous_compliance),
        ];
        for (i, layer) in self.coronary_layers.iter().enumerate() {
            for (name, value) in [("r1", layer.r1), ("r2", layer.r2), ("v01", layer.v01), ("v02", layer.v02)] {
                all.push((format!("coronary_layers.{i}.{name}"), value));
            }
        }
        all
    }
}

/// Multipliers of one coronary layer's R1, R2 and reference volumes V0,1, V0,2 (all 1 at
/// baseline): the paper varies them by 10 %.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoronaryLayerScaling {
    pub r1: f64,
    pub r2: f64,
    pub v01: f64,
    pub v02: f64,
}

impl Default for CoronaryLayerScaling {
    fn default() -> Self {
        CoronaryLayerScaling { r1: 1.0, r2: 1.0, v01: 1.0, v02: 1.0 }
    }
}

/// Constants of the reconstruction that apply to a whole vessel group or to every coronary bed,
/// where the tables carry per-segment values: multipliers of the tables' values and the coronary
/// layers' make-up. [`NetworkConstants::default`] is the tables as they stand (the baseline); the
/// calibration knobs (`knobs.rs`) set them, and the sampled population keeps its baseline's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NetworkConstants {
    /// × the tables' radii of the aorta and the other systemic arteries (not the coronary
    /// arteries, whose radii are angiographic): 1 reads MS2015's radii as diastolic areas at
    /// P0 = 80 mmHg (PWDB's reading, ÷ √1.5); PWDB's own network is √1.5.
    pub systemic_arterial_radius_scale: f64,
    /// × the tables' Olufsen k1, k2 and k3 of the systemic veins (one law for every vein).
    pub venous_k1_scale: f64,
    pub venous_k2_scale: f64,
    pub venous_k3_scale: f64,
    /// The subepicardial and the midwall coronary layers' resistances and compliances relative to
    /// the subendocardial layer's (1: three identical layers), the bed's total conductance and
    /// compliance kept.
    pub coronary_epicardial_ratio: f64,
    pub coronary_midwall_ratio: f64,
    /// V_c of the intramyocardial pressure's contraction term in every coronary layer, m³:
    /// p_im = f p_ventricle + V_c E_fw (the paper: "pressure generated mechanically by the
    /// thickening heart muscle"; 0 at baseline).
    pub coronary_contraction_volume_m3: f64,
    /// × Mynard & Smolich (2015)'s wall viscosity Γ = b0 + b1/D0 (b0 400 g/s, b1 100 g·cm/s) on
    /// the aorta, the other systemic arteries and the coronary arteries: 0, the paper's elastic
    /// wall (the baseline), 1 MS2015's viscoelastic one (an option; docs/model.md).
    pub wall_viscosity_scale: f64,
}

impl Default for NetworkConstants {
    fn default() -> Self {
        NetworkConstants {
            systemic_arterial_radius_scale: 1.0,
            venous_k1_scale: 1.0,
            venous_k2_scale: 1.0,
            venous_k3_scale: 1.0,
            coronary_epicardial_ratio: 1.0,
            coronary_midwall_ratio: 1.0,
            coronary_contraction_volume_m3: 0.0,
            wall_viscosity_scale: 0.0,
        }
    }
}

impl NetworkConstants {
    /// Every constant, named as in the subject file's `network` section.
    pub fn entries(&self) -> [(&'static str, f64); 8] {
        [
            ("systemic_arterial_radius_scale", self.systemic_arterial_radius_scale),
            ("venous_k1_scale", self.venous_k1_scale),
            ("venous_k2_scale", self.venous_k2_scale),
            ("venous_k3_scale", self.venous_k3_scale),
            ("coronary_epicardial_ratio", self.coronary_epicardial_ratio),
            ("coronary_midwall_ratio", self.coronary_midwall_ratio),
            ("coronary_contraction_volume_m3", self.coronary_contraction_volume_m3),
            ("wall_viscosity_scale", self.wall_viscosity_scale),
        ]
    }

    /// The constants from [`NetworkConstants::entries`]' names; `None` if one is missing.
    pub fn from_entries(value: impl Fn(&str) -> Option<f64>) -> Option<NetworkConstants> {
        Some(NetworkConstants {
            systemic_arterial_radius_scale: value("systemic_arterial_radius_scale")?,
            venous_k1_scale: value("venous_k1_scale")?,
            venous_k2_scale: value("venous_k2_scale")?,
            venous_k3_scale: value("venous_k3_scale")?,
            coronary_epicardial_ratio: value("coronary_epicardial_ratio")?,
            coronary_midwall_ratio: value("coronary_midwall_ratio")?,
            coronary_contraction_volume_m3: value("coronary_contraction_volume_m3")?,
            wall_viscosity_scale: value("wall_viscosity_scale")?,
        })
    }
}

/// The four valves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Valves {
    pub mitral: ValveSpec,
    pub aortic: ValveSpec,
    pub tricuspid: ValveSpec,
    pub pulmonary: ValveSpec,
}

/// The heart's constants (the beats are separate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeartParameters {
    /// Left atrium, left ventricle, right atrium, right ventricle.
    pub chambers: [ChamberSpec; 4],
    pub ventricular_septum_elastance_pa_m3: f64,
    pub atrial_septum_elastance_pa_m3: f64,
    pub av_piston_pa_s_m6: f64,
    pub pericardium: PericardiumSpec,
    pub valves: Valves,
}

/// Pressures of the vascular beds and the reference pressures of the walls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pressures {
    /// P0 of the tube law (the pressure at the tables' radii), per vessel group.
    pub systemic_arterial_reference_pa: f64,
    pub venous_reference_pa: f64,
    pub pulmonary_arterial_reference_pa: f64,
    pub pulmonary_venous_reference_pa: f64,
    /// P_zf and p_tm0 of R_vb.
    pub zero_flow_pa: f64,
    pub systemic_bed_reference_pa: f64,
    pub pulmonary_bed_reference_pa: f64,
    /// Initial pressures of the beds' compartments.
    pub initial_systemic_arterial_bed_pa: f64,
    pub initial_systemic_venous_bed_pa: f64,
    pub initial_pulmonary_arterial_bed_pa: f64,
    pub initial_pulmonary_venous_bed_pa: f64,
}

/// The most beats a run may have: the paper runs 11, and a steady state needs a few tens at
/// most. The bound keeps a mistyped count (a million) from occupying a machine for days, and the
/// sampler's pink noise, quadratic in the beats, from hanging the coordinator.
pub const MAX_BEATS: usize = 1000;

/// A complete virtual subject.
#[derive(Clone, Debug, PartialEq)]
pub struct Subject {
    pub heart: HeartParameters,
    /// Ventricular onset of the first beat (s).
    pub first_onset_s: f64,
    pub beats: Vec<BeatSpec>,
    /// By segment name; a segment not listed is at baseline.
    pub segments: BTreeMap<String, SegmentScaling>,
    /// By arterial terminal name; a terminal not listed is at baseline.
    pub beds: BTreeMap<String, BedScaling>,
    /// Scales every bed's reference resistance R0 (the paper: 𝒩(1.2 R̄0, 20 %)).
    pub resistance_scale: f64,
    pub pressures: Pressures,
    pub network: NetworkConstants,
}

impl Subject {
    /// The baseline adult: HR 75, eleven regular beats; [`Subject::literature`] with the
    /// calibration of issue 29 ([`crate::CALIBRATION`], docs/model.md "History matching") — the
    /// subject every study's population perturbs unless its `[model]` knobs say otherwise.
    pub fn baseline() -> Subject {
        crate::knobs::calibrated_baseline().clone()
    }

    /// The baseline before issue 29's calibration: the literature's starting values with the
    /// calibrations of the closed-loop issue and of issue 12 (docs/model.md: "Calibration of the
    /// baseline", "Calibration of the population"), the baseline of data/vdb-4242.
    pub fn literature() -> Subject {
        // K_s in s/mL: p = … E (V − V0)(1 − K_s q).
        let chamber = |max: f64, min: f64, v0_ml: f64, initial_ml: f64, shape, ks_s_per_ml: f64| ChamberSpec {
            max_elastance_pa_m3: elastance(max),
            min_elastance_pa_m3: elastance(min),
            unstressed_volume_m3: v0_ml * ML,
            source_resistance_s_m3: ks_s_per_ml / ML,
            initial_volume_m3: initial_ml * ML,
            shape,
        };
        let valve = |area_cm2: f64, length_cm: f64, opening: f64, closing: f64| ValveSpec {
            max_area_m2: area_cm2 * 1e-4,
            min_area_m2: 0.0,
            effective_length_m: length_cm * 1e-2,
            opening_rate_per_pa_s: valve_rate(opening),
            closing_rate_per_pa_s: valve_rate(closing),
        };
        Subject {
            heart: HeartParameters {
                // E_max of the LV and the ventricles' K_s calibrated (docs/model.md: 2.0 → 2.9
                // mmHg/mL on the baseline's targets, then 3.3 with K_s 4 → 7·10⁻⁴ s/mL on the
                // population's PP rejections); the other E_max, E_min and V_{p=0} are literature
                // starting values.
                // Initial volumes put each chamber, relaxed, at the pressure of the vessels that
                // fill it (LA 8, LV 8, RA 5, RV 5 mmHg), so the run does not start with a surge.
                chambers: [
                    chamber(0.25, 0.15, 4.0, 57.0, ActivationShape::ATRIUM, 0.0),
                    chamber(3.3, 0.08, 10.0, 110.0, ActivationShape::VENTRICLE, 7.0e-4),
                    chamber(0.25, 0.15, 4.0, 37.0, ActivationShape::ATRIUM, 0.0),
                    chamber(0.5, 0.04, 10.0, 135.0, ActivationShape::VENTRICLE, 7.0e-4),
                ],
                // To calibrate: septal constants (start weak) and the AV-plane piston (start 0).
                ventricular_septum_elastance_pa_m3: elastance(50.0),
                atrial_septum_elastance_pa_m3: elastance(50.0),
                av_piston_pa_s_m6: 0.0,
                // notes/model.md §5 (single source, medium confidence).
                pericardium: PericardiumSpec {
                    stiffness_pa: 0.5 * MMHG,
                    reference_volume_m3: 641.0 * ML,
                    volume_scale_m3: 40.0 * ML,
                    fluid_volume_m3: 30.0 * ML,
                    myocardial_volume_m3: 192.0 * ML,
                },
                // Rates from notes/model.md §5; areas within the quoted ranges; effective
                // lengths to calibrate.
                valves: Valves {
                    mitral: valve(6.0, 1.5, 0.02, 0.04),
                    aortic: valve(5.0, 1.5, 0.012, 0.012),
                    tricuspid: valve(8.0, 1.5, 0.03, 0.04),
                    pulmonary: valve(7.1, 1.5, 0.02, 0.02),
                },
            },
            // The atria contract 0.15 T before the ventricles: starting the first ventricular
            // beat at 0.2 s starts the run with relaxed chambers.
            first_onset_s: 0.2,
            beats: vec![BeatSpec::regular(0.8); 11],
            segments: BTreeMap::new(),
            beds: BTreeMap::new(),
            // Calibrated (docs/model.md): the tables' bed resistances × 0.75, with the LV's
            // E_max, bring SV, CO and aortic pressure to their targets.
            resistance_scale: 0.75,
            pressures: Pressures {
                systemic_arterial_reference_pa: 80.0 * MMHG,
                venous_reference_pa: 5.0 * MMHG,
                pulmonary_arterial_reference_pa: 12.0 * MMHG,
                pulmonary_venous_reference_pa: 8.0 * MMHG,
                zero_flow_pa: 0.0,
                systemic_bed_reference_pa: 85.0 * MMHG,
                pulmonary_bed_reference_pa: 12.0 * MMHG,
                initial_systemic_arterial_bed_pa: 80.0 * MMHG,
                initial_systemic_venous_bed_pa: 8.0 * MMHG,
                initial_pulmonary_arterial_bed_pa: 12.0 * MMHG,
                initial_pulmonary_venous_bed_pa: 8.0 * MMHG,
            },
            network: NetworkConstants::default(),
        }
    }

    /// Everything unphysical in the subject, each naming the parameter.
    pub fn problems(&self) -> Vec<String> {
        let heart = self.heart_spec();
        let mut problems: Vec<String> = heart.problems().into_iter().map(|p| format!("heart: {p}")).collect();
        for (name, valve) in
            [("aortic valve", &self.heart.valves.aortic), ("pulmonary valve", &self.heart.valves.pulmonary)]
        {
            problems.extend(valve.problems().into_iter().map(|m| format!("heart: {name}: {m}")));
        }
        if self.beats.len() < 2 {
            problems.push(format!("beats: a run needs at least two beats, got {}", self.beats.len()));
        } else if self.beats.len() > MAX_BEATS {
            problems.push(format!("beats: at most {MAX_BEATS} beats per run, got {}", self.beats.len()));
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (name, s) in &self.segments {
            if ![s.length, s.radius, s.stiffness, s.k2].iter().all(|&v| positive(v)) {
                problems.push(format!("segments.{name}: every scaling must be positive and finite"));
            }
        }
        for (name, b) in &self.beds {
            for (factor, value) in b.factors() {
                if !positive(value) {
                    problems.push(format!("beds.{name}.{factor} must be positive and finite, got {value}"));
                }
            }
        }
        for (name, value) in self.network.entries() {
            // A volume and the wall viscosity's factor may be 0 (none, the baseline's); the
            // multipliers of the tables may not.
            let may_be_zero = matches!(name, "coronary_contraction_volume_m3" | "wall_viscosity_scale");
            let allowed = if may_be_zero { value >= 0.0 } else { value > 0.0 };
            if !(value.is_finite() && allowed) {
                let what = if may_be_zero { "finite and not negative" } else { "finite and positive" };
                problems.push(format!("network.{name} must be {what}, got {value}"));
            }
        }
        if !positive(self.resistance_scale) {
            problems.push(format!("resistance_scale must be positive, got {}", self.resistance_scale));
        }
        let p = &self.pressures;
        let all = [
            ("systemic_arterial_reference_pa", p.systemic_arterial_reference_pa),
            ("venous_reference_pa", p.venous_reference_pa),
            ("pulmonary_arterial_reference_pa", p.pulmonary_arterial_reference_pa),
            ("pulmonary_venous_reference_pa", p.pulmonary_venous_reference_pa),
            ("zero_flow_pa", p.zero_flow_pa),
            ("systemic_bed_reference_pa", p.systemic_bed_reference_pa),
            ("pulmonary_bed_reference_pa", p.pulmonary_bed_reference_pa),
            ("initial_systemic_arterial_bed_pa", p.initial_systemic_arterial_bed_pa),
            ("initial_systemic_venous_bed_pa", p.initial_systemic_venous_bed_pa),
            ("initial_pulmonary_arterial_bed_pa", p.initial_pulmonary_arterial_bed_pa),
            ("initial_pulmonary_venous_bed_pa", p.initial_pulmonary_venous_bed_pa),
        ];
        for (name, value) in all {
            if !value.is_finite() {
                problems.push(format!("pressures.{name} must be finite"));
            }
        }
        if !(p.systemic_bed_reference_pa > p.zero_flow_pa && p.pulmonary_bed_reference_pa > p.zero_flow_pa) {
            problems.push("pressures: the bed reference pressures must exceed the zero-flow pressure".into());
        }
        problems
    }

    /// The arterial path length (m) from the aortic valve (the aortic root's inlet) to the point
    /// at relative position `position` of `segment`, with the subject's segment lengths.
    pub fn path_length_m(&self, tables: &crate::Tables, segment: &str, position: f64) -> Option<f64> {
        let path = tables.arterial_path(segment)?;
        let (last, before) = path.split_last()?;
        let length = |row: &crate::SegmentRow| row.length_m * self.segment_scaling(&row.name).length;
        Some(before.iter().map(|row| length(row)).sum::<f64>() + position * length(last))
    }

    pub fn segment_scaling(&self, name: &str) -> SegmentScaling {
        self.segments.get(name).copied().unwrap_or_default()
    }

    pub fn bed_scaling(&self, terminal: &str) -> BedScaling {
        self.beds.get(terminal).copied().unwrap_or_default()
    }

    /// The heart of the closed loop: chambers, septa, pericardium, mitral and tricuspid
    /// valves and the beats (the aortic and pulmonary valves sit between segments).
    pub fn heart_spec(&self) -> circulation::lumped_models::HeartSpec {
        circulation::lumped_models::HeartSpec {
            chambers: self.heart.chambers,
            ventricular_septum_elastance_pa_m3: self.heart.ventricular_septum_elastance_pa_m3,
            atrial_septum_elastance_pa_m3: self.heart.atrial_septum_elastance_pa_m3,
            av_piston_pa_s_m6: self.heart.av_piston_pa_s_m6,
            pericardium: self.heart.pericardium,
            mitral: self.heart.valves.mitral,
            tricuspid: self.heart.valves.tricuspid,
            first_onset_s: self.first_onset_s,
            beats: self.beats.clone(),
        }
    }

    /// The R-wave times: the ventricular onsets of every beat.
    pub fn onsets(&self) -> Vec<f64> {
        self.heart_spec().onsets()
    }

    /// The end of the last beat.
    pub fn duration_s(&self) -> f64 {
        self.first_onset_s + self.beats.iter().map(|b| b.duration_s).sum::<f64>()
    }
}
