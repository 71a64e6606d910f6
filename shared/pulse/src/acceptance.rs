//! The paper's prediction targets and acceptance filters of a subject's final beat (section 3,
//! "Generation of the virtual database" and "Extraction of aPWV, DBP, SBP and SV").
//!
//! - Targets: aPWV = the local wave speed c averaged over the beat at the centre of the arch
//!   segment between the brachiocephalic and left carotid branchings; DBP and SBP = min and max
//!   of p at the aortic-root inlet; SV = ∫ q over the beat there.
//! - Acceptance (after Willemet et al.): at both brachial arteries DBP > 40 mmHg, SBP < 200 mmHg
//!   and 25 ≤ PP ≤ 100 mmHg; at the aortic–iliac bifurcation |R_f| ≤ 0.3 with
//!   R_f = (Y_abd − Y_il,l − Y_il,r)/(Y_abd + Y_il,l + Y_il,r) and Y = A_d/(ρ c_d). "Diastole" is
//!   read here as the interval from aortic-valve closure (the first non-positive valve flow after
//!   peak ejection) to the end of the beat, and A_d, c_d as their means over it.
//!   Every failing criterion is recorded, not only the first; PP above 100 and PP below 25 are
//!   separate criteria.
//! - The brachial probe. The paper says only "at the brachial arteries". The criteria read the
//!   probe at [`BRACHIAL_PROBE_POSITION`] of the brachial segment; the verdict also carries the
//!   pressures at every position of [`BRACHIAL_PROBE_POSITIONS`], so the effect of the choice on
//!   the acceptance counts can be measured (`coordinator calibrate`).

use serde::{Deserialize, Serialize};
use simulate::BeatRecord;

use crate::haemodynamics::{SummaryError, MMHG};

/// The relative positions along each brachial segment at which the verdict reports pressures,
/// with the recording site of each (`<side>_brachial<suffix>`).
pub const BRACHIAL_PROBE_POSITIONS: [(f64, &str); 3] = [(0.25, "_proximal"), (0.5, ""), (0.75, "_distal")];

/// The position whose pressures the criteria read.
pub const BRACHIAL_PROBE_POSITION: f64 = 0.5;

/// Brachial pressures at one probe position of both arms, mmHg (also the database row's and the
/// wire format's).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrachialProbe {
    pub position: f64,
    pub left_sbp_mmhg: f64,
    pub left_dbp_mmhg: f64,
    pub right_sbp_mmhg: f64,
    pub right_dbp_mmhg: f64,
}

/// The four quantities the paper predicts (also the database row's and the wire format's).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Targets {
    pub apwv_m_s: f64,
    pub dbp_mmhg: f64,
    pub sbp_mmhg: f64,
    pub sv_ml: f64,
}

/// One failed acceptance criterion, with the value that failed it.
#[derive(Clone, Debug, PartialEq)]
pub enum Rejection {
    BrachialDiastolicTooLow { side: &'static str, dbp_mmhg: f64 },
    BrachialSystolicTooHigh { side: &'static str, sbp_mmhg: f64 },
    BrachialPulsePressureTooHigh { side: &'static str, pp_mmhg: f64 },
    BrachialPulsePressureTooLow { side: &'static str, pp_mmhg: f64 },
    ReflectionCoefficientTooLarge { reflection_coefficient: f64 },
}

/// Every criterion's name ([`Rejection::criterion`]), in the paper's order of the filters.
pub const CRITERIA: [&str; 5] = [
    "brachial_dbp_below_40",
    "brachial_sbp_above_200",
    "brachial_pp_above_100",
    "brachial_pp_below_25",
    "reflection_coefficient_above_0_3",
];

impl Rejection {
    /// A short stable name for counting (the paper reports counts per criterion), one of
    /// [`CRITERIA`].
    pub fn criterion(&self) -> &'static str {
        match self {
            Rejection::BrachialDiastolicTooLow { .. } => "brachial_dbp_below_40",
            Rejection::BrachialSystolicTooHigh { .. } => "brachial_sbp_above_200",
            Rejection::BrachialPulsePressureTooHigh { .. } => "brachial_pp_above_100",
            Rejection::BrachialPulsePressureTooLow { .. } => "brachial_pp_below_25",
            Rejection::ReflectionCoefficientTooLarge { .. } => "reflection_coefficient_above_0_3",
        }
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::BrachialDiastolicTooLow { side, dbp_mmhg } => {
                write!(f, "{side} brachial DBP {dbp_mmhg:.1} mmHg ≤ 40")
            }
            Rejection::BrachialSystolicTooHigh { side, sbp_mmhg } => {
                write!(f, "{side} brachial SBP {sbp_mmhg:.1} mmHg ≥ 200")
            }
            Rejection::BrachialPulsePressureTooHigh { side, pp_mmhg } => {
                write!(f, "{side} brachial PP {pp_mmhg:.1} mmHg > 100")
            }
            Rejection::BrachialPulsePressureTooLow { side, pp_mmhg } => {
                write!(f, "{side} brachial PP {pp_mmhg:.1} mmHg < 25")
            }
            Rejection::ReflectionCoefficientTooLarge { reflection_coefficient } => {
                write!(f, "|R_f| = {:.3} > 0.3 at the aortic–iliac bifurcation", reflection_coefficient.abs())
            }
        }
    }
}

/// The acceptance verdict ([`crate::row::Acceptance`] is its record in the database row).
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    pub accepted: bool,
    pub reasons: Vec<Rejection>,
    pub reflection_coefficient: f64,
    /// The brachial pressures at every position of [`BRACHIAL_PROBE_POSITIONS`].
    pub brachial_probes: Vec<BrachialProbe>,
}

/// The SBP and DBP (mmHg) of a recorded pressure.
fn systolic_diastolic(p: &[f64]) -> (f64, f64) {
    let sbp = p.iter().copied().fold(f64::NEG_INFINITY, f64::max) / MMHG;
    let dbp = p.iter().copied().fold(f64::INFINITY, f64::min) / MMHG;
    (sbp, dbp)
}

/// The brachial criteria at one probe: every one that fails.
pub fn brachial_rejections(probe: &BrachialProbe) -> Vec<Rejection> {
    let mut reasons = Vec::new();
    for (side, sbp, dbp) in
        [("left", probe.left_sbp_mmhg, probe.left_dbp_mmhg), ("right", probe.right_sbp_mmhg, probe.right_dbp_mmhg)]
    {
        if !(dbp > 40.0) {
            reasons.push(Rejection::BrachialDiastolicTooLow { side, dbp_mmhg: dbp });
        }
        if !(sbp < 200.0) {
            reasons.push(Rejection::BrachialSystolicTooHigh { side, sbp_mmhg: sbp });
        }
        let pp_mmhg = sbp - dbp;
        if !(pp_mmhg <= 100.0) {
            reasons.push(Rejection::BrachialPulsePressureTooHigh { side, pp_mmhg });
        } else if !(pp_mmhg >= 25.0) {
            reasons.push(Rejection::BrachialPulsePressureTooLow { side, pp_mmhg });
        }
    }
    reasons
}

/// The reflection criterion: |R_f| ≤ 0.3 at the aortic–iliac bifurcation (a non-finite value fails).
pub fn reflection_rejection(reflection_coefficient: f64) -> Option<Rejection> {
    (!(reflection_coefficient.abs() <= 0.3))
        .then_some(Rejection::ReflectionCoefficientTooLarge { reflection_coefficient })
}

fn site<'a>(beat: &'a BeatRecord, name: &str) -> Result<&'a simulate::SiteRecord, SummaryError> {
    beat.site(name).ok_or_else(|| SummaryError(format!("the run recorded no site {name}")))
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The paper's targets of the final beat.
pub fn targets(beat: &BeatRecord) -> Result<Targets, SummaryError> {
    let root = site(beat, "aortic_root")?;
    let arch = site(beat, "aortic_arch")?;
    if root.pressure_pa.is_empty() || arch.wave_speed_m_s.is_empty() {
        return Err(SummaryError("the final beat has no samples".into()));
    }
    Ok(Targets {
        apwv_m_s: mean(&arch.wave_speed_m_s),
        dbp_mmhg: root.pressure_pa.iter().copied().fold(f64::INFINITY, f64::min) / MMHG,
        sbp_mmhg: root.pressure_pa.iter().copied().fold(f64::NEG_INFINITY, f64::max) / MMHG,
        sv_ml: root.flow_m3_s.iter().sum::<f64>() * beat.sample_interval_s * 1e6,
    })
}

/// The acceptance filters of the final beat; `density` is blood's, kg/m³.
pub fn acceptance(beat: &BeatRecord, density: f64) -> Result<Verdict, SummaryError> {
    let mut brachial_probes = Vec::with_capacity(BRACHIAL_PROBE_POSITIONS.len());
    for (position, suffix) in BRACHIAL_PROBE_POSITIONS {
        let (left_sbp_mmhg, left_dbp_mmhg) =
            systolic_diastolic(&site(beat, &format!("left_brachial{suffix}"))?.pressure_pa);
        let (right_sbp_mmhg, right_dbp_mmhg) =
            systolic_diastolic(&site(beat, &format!("right_brachial{suffix}"))?.pressure_pa);
        brachial_probes.push(BrachialProbe { position, left_sbp_mmhg, left_dbp_mmhg, right_sbp_mmhg, right_dbp_mmhg });
    }
    let probe = brachial_probes
        .iter()
        .find(|p| p.position == BRACHIAL_PROBE_POSITION)
        .expect("the criteria's probe position is one of the recorded ones");
    let mut reasons = brachial_rejections(probe);
    let valve = &beat.aortic_valve_flow_m3_s;
    let peak = (0..valve.len()).max_by(|&a, &b| valve[a].total_cmp(&valve[b])).unwrap_or(0);
    let closure = (peak..valve.len()).find(|&k| valve[k] <= 0.0).unwrap_or(valve.len());
    if closure + 2 > valve.len() {
        return Err(SummaryError("the aortic valve does not close within the beat: no diastole to measure".into()));
    }
    let admittance = |name: &str| -> Result<f64, SummaryError> {
        let s = site(beat, name)?;
        let area = mean(&s.area_m2[closure..]);
        let speed = mean(&s.wave_speed_m_s[closure..]);
        Ok(area / (density * speed))
    };
    let (abdominal, left, right) =
        (admittance("distal_abdominal_aorta")?, admittance("left_common_iliac")?, admittance("right_common_iliac")?);
    let reflection_coefficient = (abdominal - left - right) / (abdominal + left + right);
    reasons.extend(reflection_rejection(reflection_coefficient));
    Ok(Verdict { accepted: reasons.is_empty(), reasons, reflection_coefficient, brachial_probes })
}
