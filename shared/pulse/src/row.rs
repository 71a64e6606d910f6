//! The subject's database row: PTT/PAT of every feature at every PPG sensor, the pair
//! differences, the paper's targets, the acceptance verdict and the sensors' path lengths — the
//! types the wire format and summary.json carry, and [`database_row`], their one computation.
//!
//! Sensors, pairs and features are `ppg_sensors`'s; a timing is in milliseconds, or the reason
//! its feature could not be located (never guessed).

use std::collections::BTreeMap;

use anatomy::{Subject, Tables};
use ppg_sensors::{Feature, Origin, PAIRS, SENSORS};
use serde::{Deserialize, Serialize};
use simulate::SubjectRun;

pub use crate::acceptance::{BrachialProbe, Targets};
use crate::fiducials::{arrival_time, beat_timings, transit_time, Fiducial, FiducialOptions, Fiducials, Found};

/// A timing in milliseconds, or the reason the feature could not be found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Timing {
    Value(f64),
    Missing { missing: String },
}

impl Timing {
    pub fn value(&self) -> Option<f64> {
        match self {
            Timing::Value(v) => Some(*v),
            Timing::Missing { .. } => None,
        }
    }

    fn of(found: Found) -> Timing {
        match found {
            Ok(located) => Timing::Value(located.time_s * 1e3),
            Err(missing) => Timing::Missing { missing: missing.code().to_string() },
        }
    }
}

/// The timings of one sensor; `dat_ms` is the PTT of the dicrotic notch (the paper's DAT).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteTimings {
    pub ptt_ff_ms: Timing,
    pub ptt_p_ms: Timing,
    pub ptt_d_ms: Timing,
    pub dat_ms: Timing,
    pub pat_ff_ms: Timing,
    pub pat_p_ms: Timing,
    pub pat_d_ms: Timing,
    pub pat_dat_ms: Timing,
}

impl SiteTimings {
    /// The timing of a feature from an origin.
    pub fn get(&self, origin: Origin, feature: Feature) -> &Timing {
        match (origin, feature) {
            (Origin::ValveOpening, Feature::Foot) => &self.ptt_ff_ms,
            (Origin::ValveOpening, Feature::Peak) => &self.ptt_p_ms,
            (Origin::ValveOpening, Feature::SteepestRise) => &self.ptt_d_ms,
            (Origin::ValveOpening, Feature::DicroticNotch) => &self.dat_ms,
            (Origin::RWave, Feature::Foot) => &self.pat_ff_ms,
            (Origin::RWave, Feature::Peak) => &self.pat_p_ms,
            (Origin::RWave, Feature::SteepestRise) => &self.pat_d_ms,
            (Origin::RWave, Feature::DicroticNotch) => &self.pat_dat_ms,
        }
    }

    /// (field name, timing), in the order of the struct.
    pub fn fields(&self) -> [(&'static str, &Timing); 8] {
        [
            ("ptt_ff_ms", &self.ptt_ff_ms),
            ("ptt_p_ms", &self.ptt_p_ms),
            ("ptt_d_ms", &self.ptt_d_ms),
            ("dat_ms", &self.dat_ms),
            ("pat_ff_ms", &self.pat_ff_ms),
            ("pat_p_ms", &self.pat_p_ms),
            ("pat_d_ms", &self.pat_d_ms),
            ("pat_dat_ms", &self.pat_dat_ms),
        ]
    }
}

/// The time a feature takes from the first sensor of a pair to the second.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Differences {
    pub ff_ms: Timing,
    pub p_ms: Timing,
    pub d_ms: Timing,
    pub dat_ms: Timing,
}

impl Differences {
    pub fn get(&self, feature: Feature) -> &Timing {
        match feature {
            Feature::Foot => &self.ff_ms,
            Feature::Peak => &self.p_ms,
            Feature::SteepestRise => &self.d_ms,
            Feature::DicroticNotch => &self.dat_ms,
        }
    }

    pub fn fields(&self) -> [(&'static str, &Timing); 4] {
        [("ff_ms", &self.ff_ms), ("p_ms", &self.p_ms), ("d_ms", &self.d_ms), ("dat_ms", &self.dat_ms)]
    }
}

/// The acceptance verdict as the row records it: every failing criterion with its detail.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Acceptance {
    pub accepted: bool,
    pub reasons: Vec<AcceptanceReason>,
    pub reflection_coefficient: Option<f64>,
    /// The brachial pressures at each probe position along the brachial segments (the criteria
    /// read one of them; [`crate::acceptance::BRACHIAL_PROBE_POSITION`]). Absent in results of
    /// workers before 2026-12-17.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub brachial_probes: Vec<BrachialProbe>,
}

/// One failed criterion: its name ([`crate::acceptance::CRITERIA`]) and what failed it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AcceptanceReason {
    pub criterion: String,
    pub detail: String,
}

impl Acceptance {
    /// Whether a criterion rejected the subject.
    pub fn rejected_by(&self, criterion: &str) -> bool {
        self.reasons.iter().any(|reason| reason.criterion == criterion)
    }
}

/// The row's parts; serialised, the database-row part of summary.json.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatabaseRow {
    /// Aortic-valve opening from the R-wave: the origin of every PTT.
    #[serde(rename = "valve_opening_ms")]
    pub valve_opening: Timing,
    /// By sensor key (`ppg_sensors::SENSOR_KEYS`).
    pub timings: BTreeMap<String, SiteTimings>,
    /// By pair name (`ppg_sensors::PAIR_NAMES`).
    pub differences: BTreeMap<String, Differences>,
    pub targets: Targets,
    pub acceptance: Acceptance,
    /// The arterial path length from the aortic valve to each sensor, cm.
    pub path_length_cm: BTreeMap<String, f64>,
}

impl From<Feature> for Fiducial {
    fn from(feature: Feature) -> Fiducial {
        match feature {
            Feature::Foot => Fiducial::Foot,
            Feature::Peak => Fiducial::Peak,
            Feature::SteepestRise => Fiducial::SteepestRise,
            Feature::DicroticNotch => Fiducial::DicroticNotch,
        }
    }
}

fn site_timings(fiducials: &Fiducials, valve_opening: Found) -> SiteTimings {
    let ptt = |feature: Feature| Timing::of(transit_time(fiducials.get(feature.into()), valve_opening));
    let pat = |feature: Feature| Timing::of(arrival_time(fiducials.get(feature.into())));
    SiteTimings {
        ptt_ff_ms: ptt(Feature::Foot),
        ptt_p_ms: ptt(Feature::Peak),
        ptt_d_ms: ptt(Feature::SteepestRise),
        dat_ms: ptt(Feature::DicroticNotch),
        pat_ff_ms: pat(Feature::Foot),
        pat_p_ms: pat(Feature::Peak),
        pat_d_ms: pat(Feature::SteepestRise),
        pat_dat_ms: pat(Feature::DicroticNotch),
    }
}

fn differences(first: &Fiducials, second: &Fiducials) -> Differences {
    let difference = |feature: Feature| match (first.get(feature.into()), second.get(feature.into())) {
        (Ok(x), Ok(y)) => Timing::Value((y.time_s - x.time_s) * 1e3),
        (Err(m), _) | (_, Err(m)) => Timing::Missing { missing: m.code().to_string() },
    };
    Differences {
        ff_ms: difference(Feature::Foot),
        p_ms: difference(Feature::Peak),
        d_ms: difference(Feature::SteepestRise),
        dat_ms: difference(Feature::DicroticNotch),
    }
}

/// The database row of a finished run: its last beat's timings, targets and verdict, and the
/// subject's path lengths.
pub fn database_row(run: &SubjectRun, subject: &Subject, tables: &Tables) -> Result<DatabaseRow, String> {
    let beat = &run.last_beat;
    let sites: Vec<&str> = SENSORS.iter().map(|s| s.recorded_site).collect();
    let timings =
        beat_timings(beat, &sites, &FiducialOptions::default()).map_err(|e| format!("the pulse timings: {e}"))?;
    let fiducials_of = |key: &str| {
        let site = ppg_sensors::sensor(key)?.recorded_site;
        timings.sites.iter().find(|(name, _)| name == site).map(|(_, f)| f)
    };
    let mut site_rows = BTreeMap::new();
    for sensor in &SENSORS {
        if let Some(fiducials) = fiducials_of(sensor.key) {
            site_rows.insert(sensor.key.to_string(), site_timings(fiducials, timings.valve_opening));
        }
    }
    let mut difference_rows = BTreeMap::new();
    for pair in &PAIRS {
        if let (Some(a), Some(b)) = (fiducials_of(pair.first), fiducials_of(pair.second)) {
            difference_rows.insert(pair.name.to_string(), differences(a, b));
        }
    }
    let targets = crate::acceptance::targets(beat).map_err(|e| e.to_string())?;
    let verdict =
        crate::acceptance::acceptance(beat, circulation::Fluid::blood().density_kg_m3).map_err(|e| e.to_string())?;
    let mut paths = BTreeMap::new();
    for sensor in &SENSORS {
        let length = subject
            .path_length_m(tables, sensor.segment, sensor.position)
            .ok_or_else(|| format!("no arterial path to {}", sensor.segment))?;
        paths.insert(sensor.key.to_string(), length * 100.0);
    }
    Ok(DatabaseRow {
        valve_opening: Timing::of(timings.valve_opening),
        timings: site_rows,
        differences: difference_rows,
        targets,
        acceptance: Acceptance {
            accepted: verdict.accepted,
            reasons: verdict
                .reasons
                .iter()
                .map(|r| AcceptanceReason { criterion: r.criterion().to_string(), detail: r.to_string() })
                .collect(),
            reflection_coefficient: Some(verdict.reflection_coefficient).filter(|r| r.is_finite()),
            brachial_probes: verdict.brachial_probes,
        },
        path_length_cm: paths,
    })
}
