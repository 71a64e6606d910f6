//! The haemodynamic summary of a run's final beat. Definitions:
//! - SV: the integral of the aortic-valve flow over the beat (the left ventricle's net output,
//!   regurgitation included; the coronary ostia sit behind the valve, so this includes the
//!   coronary flow); CO = SV · HR.
//! - aortic SBP, DBP, MBP: max, min, mean of p at the aortic-root inlet; brachial ones at the
//!   brachial sites; radial and femoral SBP and MBP at the left radial and the right femoral PPG
//!   sensors (`ppg_sensors`: 0.9 and 0.5 of the segment), where the mean pressure's fall from the
//!   aorta shows the arm's and the leg's friction; pulmonary at the main pulmonary artery inlet.
//! - aortic-valve opening: the valley of p at the aortic-root inlet before peak flow (the
//!   paper's definition); PEP: from the R-wave (onset of the LV free-wall elastance) to it;
//!   LVET: from it to the first time after peak flow that the valve flow is no longer positive.
//! - aPWV: the wave speed c averaged over the beat at the centre of the arch segment between
//!   the brachiocephalic and left carotid branchings.
//! - periodicity: max |p_last − p_previous| at the aortic root over the beat / pulse pressure.

use simulate::SubjectRun;

pub const MMHG: f64 = 133.322_387_415;
const ML: f64 = 1.0e-6;

/// The summary; every key of the run's summary.json.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Summary {
    pub hr_bpm: f64,
    pub sv_ml: f64,
    pub co_l_min: f64,
    pub aortic_sbp_mmhg: f64,
    pub aortic_dbp_mmhg: f64,
    pub aortic_mbp_mmhg: f64,
    pub brachial_left_sbp_mmhg: f64,
    pub brachial_left_dbp_mmhg: f64,
    pub brachial_right_sbp_mmhg: f64,
    pub brachial_right_dbp_mmhg: f64,
    pub radial_left_sbp_mmhg: f64,
    pub radial_left_mbp_mmhg: f64,
    pub femoral_right_sbp_mmhg: f64,
    pub femoral_right_mbp_mmhg: f64,
    pub apwv_m_s: f64,
    pub lvedp_mmhg: f64,
    pub ra_mean_mmhg: f64,
    pub pa_sbp_mmhg: f64,
    pub pa_dbp_mmhg: f64,
    pub pep_ms: f64,
    pub lvet_ms: f64,
    pub peak_aortic_flow_ml_s: f64,
    pub time_to_peak_flow_ms: f64,
    pub regurgitant_volume_ml: f64,
    pub coronary_flow_fraction: f64,
    pub blood_volume_drift_rel: f64,
    pub periodicity_rel: f64,
    /// RMS difference from Mynard & Smolich's baseline aortic-root flow after aligning valve
    /// opening, relative to that wave's peak.
    pub aortic_flow_rms_rel: f64,
    pub steps: u64,
}

/// The summary's keys ([`Summary::entries`]): the names summary.json and the stored results
/// carry, for whoever reads one of them back.
pub mod keys {
    pub const HR_BPM: &str = "hr_bpm";
    pub const SV_ML: &str = "sv_ml";
    pub const CO_L_MIN: &str = "co_l_min";
    pub const AORTIC_SBP_MMHG: &str = "aortic_sbp_mmhg";
    pub const AORTIC_DBP_MMHG: &str = "aortic_dbp_mmhg";
    pub const AORTIC_MBP_MMHG: &str = "aortic_mbp_mmhg";
    pub const BRACHIAL_LEFT_SBP_MMHG: &str = "brachial_left_sbp_mmhg";
    pub const BRACHIAL_LEFT_DBP_MMHG: &str = "brachial_left_dbp_mmhg";
    pub const BRACHIAL_RIGHT_SBP_MMHG: &str = "brachial_right_sbp_mmhg";
    pub const BRACHIAL_RIGHT_DBP_MMHG: &str = "brachial_right_dbp_mmhg";
    pub const RADIAL_LEFT_SBP_MMHG: &str = "radial_left_sbp_mmhg";
    pub const RADIAL_LEFT_MBP_MMHG: &str = "radial_left_mbp_mmhg";
    pub const FEMORAL_RIGHT_SBP_MMHG: &str = "femoral_right_sbp_mmhg";
    pub const FEMORAL_RIGHT_MBP_MMHG: &str = "femoral_right_mbp_mmhg";
    pub const APWV_M_S: &str = "apwv_m_s";
    pub const LVEDP_MMHG: &str = "lvedp_mmhg";
    pub const RA_MEAN_MMHG: &str = "ra_mean_mmhg";
    pub const PA_SBP_MMHG: &str = "pa_sbp_mmhg";
    pub const PA_DBP_MMHG: &str = "pa_dbp_mmhg";
    pub const PEP_MS: &str = "pep_ms";
    pub const LVET_MS: &str = "lvet_ms";
    pub const PEAK_AORTIC_FLOW_ML_S: &str = "peak_aortic_flow_ml_s";
    pub const TIME_TO_PEAK_FLOW_MS: &str = "time_to_peak_flow_ms";
    pub const REGURGITANT_VOLUME_ML: &str = "regurgitant_volume_ml";
    pub const CORONARY_FLOW_FRACTION: &str = "coronary_flow_fraction";
    pub const BLOOD_VOLUME_DRIFT_REL: &str = "blood_volume_drift_rel";
    pub const PERIODICITY_REL: &str = "periodicity_rel";
    pub const AORTIC_FLOW_RMS_REL: &str = "aortic_flow_rms_rel";
    pub const STEPS: &str = "steps";
}

impl Summary {
    /// (key, value) pairs in a fixed order, for writing.
    pub fn entries(&self) -> Vec<(&'static str, f64)> {
        use keys::*;
        vec![
            (HR_BPM, self.hr_bpm),
            (SV_ML, self.sv_ml),
            (CO_L_MIN, self.co_l_min),
            (AORTIC_SBP_MMHG, self.aortic_sbp_mmhg),
            (AORTIC_DBP_MMHG, self.aortic_dbp_mmhg),
            (AORTIC_MBP_MMHG, self.aortic_mbp_mmhg),
            (BRACHIAL_LEFT_SBP_MMHG, self.brachial_left_sbp_mmhg),
            (BRACHIAL_LEFT_DBP_MMHG, self.brachial_left_dbp_mmhg),
            (BRACHIAL_RIGHT_SBP_MMHG, self.brachial_right_sbp_mmhg),
            (BRACHIAL_RIGHT_DBP_MMHG, self.brachial_right_dbp_mmhg),
            (RADIAL_LEFT_SBP_MMHG, self.radial_left_sbp_mmhg),
            (RADIAL_LEFT_MBP_MMHG, self.radial_left_mbp_mmhg),
            (FEMORAL_RIGHT_SBP_MMHG, self.femoral_right_sbp_mmhg),
            (FEMORAL_RIGHT_MBP_MMHG, self.femoral_right_mbp_mmhg),
            (APWV_M_S, self.apwv_m_s),
            (LVEDP_MMHG, self.lvedp_mmhg),
            (RA_MEAN_MMHG, self.ra_mean_mmhg),
            (PA_SBP_MMHG, self.pa_sbp_mmhg),
            (PA_DBP_MMHG, self.pa_dbp_mmhg),
            (PEP_MS, self.pep_ms),
            (LVET_MS, self.lvet_ms),
            (PEAK_AORTIC_FLOW_ML_S, self.peak_aortic_flow_ml_s),
            (TIME_TO_PEAK_FLOW_MS, self.time_to_peak_flow_ms),
            (REGURGITANT_VOLUME_ML, self.regurgitant_volume_ml),
            (CORONARY_FLOW_FRACTION, self.coronary_flow_fraction),
            (BLOOD_VOLUME_DRIFT_REL, self.blood_volume_drift_rel),
            (PERIODICITY_REL, self.periodicity_rel),
            (AORTIC_FLOW_RMS_REL, self.aortic_flow_rms_rel),
            (STEPS, self.steps as f64),
        ]
    }
}

fn max(values: &[f64]) -> f64 {
    values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

fn min(values: &[f64]) -> f64 {
    values.iter().copied().fold(f64::INFINITY, f64::min)
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Why a beat cannot be summarised.
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryError(pub String);

impl std::fmt::Display for SummaryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SummaryError {}

/// The physiological targets of the baseline subject at HR 75 (the closed-loop issue's; docs/
/// model.md, "Calibration of the baseline"): (summary key, low, high).
pub const BASELINE_TARGETS: &[(&str, f64, f64)] = &[
    ("sv_ml", 75.0, 91.0),
    ("co_l_min", 5.6, 6.8),
    ("peak_aortic_flow_ml_s", 467.0, 587.0),
    ("time_to_peak_flow_ms", 65.0, 95.0),
    ("lvet_ms", 257.0, 307.0),
    ("regurgitant_volume_ml", 0.5, 3.0),
    ("aortic_sbp_mmhg", 110.0, 130.0),
    ("aortic_dbp_mmhg", 70.0, 90.0),
    ("lvedp_mmhg", 8.0, 12.0),
    ("ra_mean_mmhg", 2.0, 6.0),
    ("pa_sbp_mmhg", 20.0, 30.0),
    ("pa_dbp_mmhg", 5.0, 15.0),
    ("pep_ms", 50.0, 110.0),
    ("apwv_m_s", 4.0, 7.0),
    ("coronary_flow_fraction", 0.03, 0.06),
    ("periodicity_rel", 0.0, 0.01),
    ("aortic_flow_rms_rel", 0.0, 0.15),
];

/// A band of the baseline for the population's history matching (issue 29): a quantity of the
/// summary, or a difference of two of its entries.
#[derive(Clone, Copy, Debug)]
pub struct BaselineBand {
    /// The quantity's name in reports and in the emulators' outputs.
    pub name: &'static str,
    pub description: &'static str,
    /// The summary entry, minus `minus` where it is a difference.
    pub key: &'static str,
    pub minus: Option<&'static str>,
    /// Either end may be infinite.
    pub low: f64,
    pub high: f64,
}

impl BaselineBand {
    /// The quantity in a summary (`value` gives an entry by key); None if an entry is missing.
    pub fn value(&self, value: impl Fn(&str) -> Option<f64>) -> Option<f64> {
        Some(value(self.key)? - self.minus.map_or(Some(0.0), &value)?)
    }
}

/// The baseline's bands beyond [`BASELINE_TARGETS`]: MS2015's own outputs as PWDB's code states
/// them (`AorticFlowWave.m`, "Mynard's": SV 82.7 mL at HR 75 from CO 6.2 L/min, peak aortic-root
/// flow 526.8 mL/s at 80 ms, LVET 282 ms; confidence A in the project's notes) within 5 % or
/// 10 ms, and what people at rest show between the aorta and the wrist or the groin: the mean
/// pressure falls by a few mmHg (≤ 5 here) and the radial SBP exceeds the aortic SBP
/// (amplification). Where a key is also in [`BASELINE_TARGETS`], both bands apply.
pub const MS2015_BASELINE_BANDS: &[BaselineBand] = &[
    BaselineBand {
        name: "sv_ml",
        description: "SV (mL), MS2015 82.7 ± 5 %",
        key: keys::SV_ML,
        minus: None,
        low: 78.6,
        high: 86.8,
    },
    BaselineBand {
        name: "co_l_min",
        description: "CO (L/min), MS2015 6.2 ± 5 %",
        key: keys::CO_L_MIN,
        minus: None,
        low: 5.89,
        high: 6.51,
    },
    BaselineBand {
        name: "peak_aortic_flow_ml_s",
        description: "peak aortic flow (mL/s), MS2015 527 ± 5 %",
        key: keys::PEAK_AORTIC_FLOW_ML_S,
        minus: None,
        low: 500.5,
        high: 553.1,
    },
    BaselineBand {
        name: "lvet_ms",
        description: "LVET (ms), MS2015 282 ± 10",
        key: keys::LVET_MS,
        minus: None,
        low: 272.0,
        high: 292.0,
    },
    BaselineBand {
        name: "time_to_peak_flow_ms",
        description: "time to peak flow (ms), MS2015 80 ± 10",
        key: keys::TIME_TO_PEAK_FLOW_MS,
        minus: None,
        low: 70.0,
        high: 90.0,
    },
    BaselineBand {
        name: "regurgitant_volume_ml",
        description: "regurgitant volume (mL), MS2015 1.28",
        key: keys::REGURGITANT_VOLUME_ML,
        minus: None,
        low: 0.5,
        high: 3.0,
    },
    BaselineBand {
        name: "radial_mbp_fall_mmhg",
        description: "mean pressure's fall from the aortic root to the left radial sensor (mmHg)",
        key: keys::AORTIC_MBP_MMHG,
        minus: Some(keys::RADIAL_LEFT_MBP_MMHG),
        low: f64::NEG_INFINITY,
        high: 5.0,
    },
    BaselineBand {
        name: "femoral_mbp_fall_mmhg",
        description: "mean pressure's fall from the aortic root to the right femoral sensor (mmHg)",
        key: keys::AORTIC_MBP_MMHG,
        minus: Some(keys::FEMORAL_RIGHT_MBP_MMHG),
        low: f64::NEG_INFINITY,
        high: 5.0,
    },
    BaselineBand {
        name: "radial_sbp_amplification_mmhg",
        description: "left radial SBP over aortic SBP (mmHg)",
        key: keys::RADIAL_LEFT_SBP_MMHG,
        minus: Some(keys::AORTIC_SBP_MMHG),
        low: 0.0,
        high: f64::INFINITY,
    },
];

/// Every band of [`MS2015_BASELINE_BANDS`] a summary misses, as `name = value outside [low, high]`.
pub fn ms2015_band_misses(value: impl Fn(&str) -> Option<f64>) -> Vec<String> {
    MS2015_BASELINE_BANDS
        .iter()
        .filter_map(|band| match band.value(&value) {
            Some(v) if (band.low..=band.high).contains(&v) => None,
            Some(v) => Some(format!("{} = {v:.4} outside [{}, {}]", band.name, band.low, band.high)),
            None => Some(format!("{}: not in the summary", band.name)),
        })
        .collect()
}

/// Every baseline target a summary misses, as `key = value outside [low, high]`, and whether
/// brachial PP exceeds aortic PP; `value` gives a summary entry by key (a missing key is a miss).
pub fn baseline_target_misses(value: impl Fn(&str) -> Option<f64>) -> Vec<String> {
    let mut misses: Vec<String> = BASELINE_TARGETS
        .iter()
        .filter_map(|&(key, low, high)| match value(key) {
            Some(v) if (low..=high).contains(&v) => None,
            Some(v) => Some(format!("{key} = {v:.4} outside [{low}, {high}]")),
            None => Some(format!("{key}: not in the summary")),
        })
        .collect();
    let pp = |sbp: &str, dbp: &str| Some(value(sbp)? - value(dbp)?);
    match (pp("brachial_left_sbp_mmhg", "brachial_left_dbp_mmhg"), pp("aortic_sbp_mmhg", "aortic_dbp_mmhg")) {
        (Some(brachial), Some(aortic)) if brachial > aortic => {}
        (brachial, aortic) => misses.push(format!("brachial PP {brachial:?} must exceed aortic PP {aortic:?}")),
    }
    misses
}

/// Summarises the final beat of a run.
pub fn summarise(run: &SubjectRun) -> Result<Summary, SummaryError> {
    let beat = &run.last_beat;
    let dt = beat.sample_interval_s;
    let site = |name: &str| beat.site(name).ok_or_else(|| SummaryError(format!("the run recorded no site {name}")));
    let root = site("aortic_root")?;
    if root.pressure_pa.len() < 10 {
        return Err(SummaryError("the final beat has fewer than ten samples".into()));
    }
    let valve = &beat.aortic_valve_flow_m3_s;
    let stroke_volume = valve.iter().sum::<f64>() * dt;
    let hr = 60.0 / beat.duration_s;
    let peak_index = (0..valve.len()).max_by(|&a, &b| valve[a].total_cmp(&valve[b])).unwrap_or(0);
    let opening_index =
        (0..=peak_index).min_by(|&a, &b| root.pressure_pa[a].total_cmp(&root.pressure_pa[b])).unwrap_or(0);
    let closing_index = (peak_index..valve.len()).find(|&k| valve[k] <= 0.0).unwrap_or(valve.len() - 1);
    let regurgitant: f64 = valve.iter().filter(|&&q| q < 0.0).map(|q| -q).sum::<f64>() * dt;
    let coronary: f64 = ["left_main_coronary", "right_coronary"]
        .iter()
        .map(|n| site(n).map(|s| s.flow_m3_s.iter().sum::<f64>() * dt))
        .sum::<Result<f64, _>>()?;
    let (sbp, dbp) = (max(&root.pressure_pa), min(&root.pressure_pa));
    let previous = &run.previous_beat_aortic_pressure_pa;
    let common = previous.len().min(root.pressure_pa.len());
    let drift = (0..common).map(|k| (root.pressure_pa[k] - previous[k]).abs()).fold(0.0, f64::max);
    let chamber =
        |name: &str| beat.chamber(name).ok_or_else(|| SummaryError(format!("the run recorded no chamber {name}")));
    let (left_brachial, right_brachial) = (site("left_brachial")?, site("right_brachial")?);
    let pulmonary = site("main_pulmonary_artery")?;
    let radial = site(ppg_sensors::LEFT_RADIAL.recorded_site)?;
    let femoral = site(ppg_sensors::RIGHT_FEMORAL.recorded_site)?;
    Ok(Summary {
        hr_bpm: hr,
        sv_ml: stroke_volume / ML,
        co_l_min: stroke_volume * hr * 1e3,
        aortic_sbp_mmhg: sbp / MMHG,
        aortic_dbp_mmhg: dbp / MMHG,
        aortic_mbp_mmhg: mean(&root.pressure_pa) / MMHG,
        brachial_left_sbp_mmhg: max(&left_brachial.pressure_pa) / MMHG,
        brachial_left_dbp_mmhg: min(&left_brachial.pressure_pa) / MMHG,
        brachial_right_sbp_mmhg: max(&right_brachial.pressure_pa) / MMHG,
        brachial_right_dbp_mmhg: min(&right_brachial.pressure_pa) / MMHG,
        radial_left_sbp_mmhg: max(&radial.pressure_pa) / MMHG,
        radial_left_mbp_mmhg: mean(&radial.pressure_pa) / MMHG,
        femoral_right_sbp_mmhg: max(&femoral.pressure_pa) / MMHG,
        femoral_right_mbp_mmhg: mean(&femoral.pressure_pa) / MMHG,
        apwv_m_s: mean(&site("aortic_arch")?.wave_speed_m_s),
        lvedp_mmhg: chamber("left_ventricle")?.pressure_pa[0] / MMHG,
        ra_mean_mmhg: mean(&chamber("right_atrium")?.pressure_pa) / MMHG,
        pa_sbp_mmhg: max(&pulmonary.pressure_pa) / MMHG,
        pa_dbp_mmhg: min(&pulmonary.pressure_pa) / MMHG,
        pep_ms: opening_index as f64 * dt * 1e3,
        lvet_ms: (closing_index - opening_index) as f64 * dt * 1e3,
        peak_aortic_flow_ml_s: valve[peak_index] / ML,
        time_to_peak_flow_ms: (peak_index - opening_index) as f64 * dt * 1e3,
        regurgitant_volume_ml: regurgitant / ML,
        coronary_flow_fraction: coronary / stroke_volume,
        blood_volume_drift_rel: run.blood_volume_drift_rel,
        periodicity_rel: drift / (sbp - dbp),
        aortic_flow_rms_rel: flow_difference(
            valve,
            dt,
            &anatomy::calibration::mynard2015_aortic_root_flow(),
            anatomy::calibration::AORTIC_ROOT_FLOW_INTERVAL_S,
        ),
        steps: run.steps,
    })
}

/// The index where a flow first exceeds 5 % of its peak: the start of ejection.
fn ejection_start(flow: &[f64]) -> usize {
    let peak = max(flow);
    flow.iter().position(|&q| q > 0.05 * peak).unwrap_or(0)
}

/// RMS of (ours − reference) over the reference's samples after aligning the starts of
/// ejection, ours read periodically and linearly interpolated, relative to the reference's peak.
pub fn flow_difference(ours: &[f64], ours_dt: f64, reference: &[f64], reference_dt: f64) -> f64 {
    if ours.len() < 2 || reference.is_empty() {
        return f64::NAN;
    }
    let (start_ours, start_reference) =
        (ejection_start(ours) as f64 * ours_dt, ejection_start(reference) as f64 * reference_dt);
    let period = ours.len() as f64 * ours_dt;
    let sample = |t: f64| {
        let x = t.rem_euclid(period) / ours_dt;
        let i = x.floor() as usize % ours.len();
        let f = x - x.floor();
        ours[i] + f * (ours[(i + 1) % ours.len()] - ours[i])
    };
    let sum: f64 = reference
        .iter()
        .enumerate()
        .map(|(k, q)| (sample(k as f64 * reference_dt - start_reference + start_ours) - q).powi(2))
        .sum();
    (sum / reference.len() as f64).sqrt() / max(reference)
}
