//! # ppg-sensors — where the paper measures, and what each timing is called
//!
//! The one owner of the measurement layout of Huttunen et al. (2019), Table 1 and section 2.4:
//! - the six PPG [`SENSORS`]: the key the database uses (`LCA`), the site the solver records
//!   (`left_carotid`), its segment and relative position along it;
//! - the three site [`PAIRS`] whose differences are the paper's two-sensor setups;
//! - the four timed [`Feature`]s of a pulse (foot, peak, steepest rise, dicrotic notch);
//! - the dataset column of every timing ([`site_column`], [`pair_column`], [`timing_columns`]).
//!
//! The solver's recording sites, the row a worker computes, the wire format's keys, the export's
//! columns and the final stage's setups all read these; nothing else spells them. No I/O, no
//! dependencies.

/// One PPG sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    /// The key in the database row, the wire format and the dataset's columns (`LCA`).
    pub key: &'static str,
    /// The recording site the solver writes (`simulate::SITES`).
    pub recorded_site: &'static str,
    pub segment: &'static str,
    /// Relative position along the segment (the paper's Table 1).
    pub position: f64,
}

pub const LEFT_CAROTID: Sensor =
    Sensor { key: "LCA", recorded_site: "left_carotid", segment: "left_common_carotid", position: 0.65 };
pub const RIGHT_CAROTID: Sensor =
    Sensor { key: "RCA", recorded_site: "right_carotid", segment: "right_common_carotid", position: 0.6 };
pub const LEFT_RADIAL: Sensor =
    Sensor { key: "LRad", recorded_site: "left_radial", segment: "left_radial", position: 0.9 };
pub const RIGHT_RADIAL: Sensor =
    Sensor { key: "RRad", recorded_site: "right_radial", segment: "right_radial", position: 0.9 };
pub const RIGHT_FEMORAL: Sensor =
    Sensor { key: "RFem", recorded_site: "right_femoral", segment: "right_femoral", position: 0.5 };
/// Not in the paper's Table 1: the left femoral, for symmetry and the extra setups.
pub const LEFT_FEMORAL: Sensor =
    Sensor { key: "LFem", recorded_site: "left_femoral", segment: "left_femoral", position: 0.5 };

/// Every sensor, in the layout's order.
pub const SENSORS: [Sensor; 6] = [LEFT_CAROTID, RIGHT_CAROTID, LEFT_RADIAL, RIGHT_RADIAL, RIGHT_FEMORAL, LEFT_FEMORAL];

/// The sensors' keys, in the layout's order.
pub const SENSOR_KEYS: [&str; 6] =
    [SENSORS[0].key, SENSORS[1].key, SENSORS[2].key, SENSORS[3].key, SENSORS[4].key, SENSORS[5].key];

/// The sensor of a key.
pub fn sensor(key: &str) -> Option<&'static Sensor> {
    SENSORS.iter().find(|sensor| sensor.key == key)
}

/// Two sensors whose difference is a setup: the time a feature takes from the first to the second.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pair {
    /// The paper's name, `LCA-Fem` (the key in the database row and the wire format).
    pub name: &'static str,
    pub first: &'static str,
    pub second: &'static str,
}

impl Pair {
    /// The stem of the pair's dataset columns: `LCA-Fem` → `LCA_Fem`, a name pandas, R and SQL
    /// take as it is (the setup keeps the paper's `PTT_LCA-Fem`).
    pub fn column_stem(&self) -> String {
        self.name.replace('-', "_")
    }
}

/// The paper's two-sensor setups: LCA−Fem (the right femoral), LCA−RCA and LRad−RRad.
pub const PAIRS: [Pair; 3] = [
    Pair { name: "LCA-Fem", first: LEFT_CAROTID.key, second: RIGHT_FEMORAL.key },
    Pair { name: "LCA-RCA", first: LEFT_CAROTID.key, second: RIGHT_CAROTID.key },
    Pair { name: "LRad-RRad", first: LEFT_RADIAL.key, second: RIGHT_RADIAL.key },
];

/// The pairs' names, in the layout's order.
pub const PAIR_NAMES: [&str; 3] = [PAIRS[0].name, PAIRS[1].name, PAIRS[2].name];

/// The pair of a name.
pub fn pair(name: &str) -> Option<&'static Pair> {
    PAIRS.iter().find(|pair| pair.name == name)
}

/// A timed feature of the pulse, after the paper's subscripts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Feature {
    Foot,
    Peak,
    SteepestRise,
    DicroticNotch,
}

impl Feature {
    pub const ALL: [Feature; 4] = [Feature::Foot, Feature::Peak, Feature::SteepestRise, Feature::DicroticNotch];

    /// The feature's part of a column name: `ff`, `p`, `d`, `dat`.
    pub fn suffix(self) -> &'static str {
        match self {
            Feature::Foot => "ff",
            Feature::Peak => "p",
            Feature::SteepestRise => "d",
            Feature::DicroticNotch => "dat",
        }
    }
}

/// What a site's timing is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Origin {
    /// Pulse transit time: from the aortic-valve opening.
    ValveOpening,
    /// Pulse arrival time: from the R-wave.
    RWave,
}

impl Origin {
    pub const ALL: [Origin; 2] = [Origin::ValveOpening, Origin::RWave];

    /// `ptt` or `pat`.
    pub fn abbreviation(self) -> &'static str {
        match self {
            Origin::ValveOpening => "ptt",
            Origin::RWave => "pat",
        }
    }
}

/// The dataset column of a site's timing: `LCA_ptt_ff_ms`.
pub fn site_column(key: &str, origin: Origin, feature: Feature) -> String {
    format!("{key}_{}_{}_ms", origin.abbreviation(), feature.suffix())
}

/// The dataset column of a pair's difference: `LCA_Fem_ptt_ff_ms`.
pub fn pair_column(pair: &Pair, feature: Feature) -> String {
    format!("{}_ptt_{}_ms", pair.column_stem(), feature.suffix())
}

/// Every timing column, in the layout's order: for each sensor its PTTs then its PATs (each by
/// feature), then each pair's differences.
pub fn timing_columns() -> Vec<String> {
    let mut columns = Vec::with_capacity(SENSORS.len() * 8 + PAIRS.len() * 4);
    for sensor in &SENSORS {
        for origin in Origin::ALL {
            columns.extend(Feature::ALL.map(|feature| site_column(sensor.key, origin, feature)));
        }
    }
    for pair in &PAIRS {
        columns.extend(Feature::ALL.map(|feature| pair_column(pair, feature)));
    }
    columns
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_pairs_name_sensors_of_the_layout() {
        let mut keys = SENSOR_KEYS.to_vec();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), SENSORS.len(), "sensor keys are unique");
        for pair in &PAIRS {
            assert!(sensor(pair.first).is_some() && sensor(pair.second).is_some(), "{pair:?}");
            assert_ne!(pair.first, pair.second);
        }
        assert_eq!(pair("LCA-Fem").map(|p| p.second), Some("RFem"), "the paper's femoral is the right one");
    }

    #[test]
    fn the_timing_columns_are_the_layouts() {
        let columns = timing_columns();
        assert_eq!(columns.len(), 60);
        assert_eq!(columns[0], "LCA_ptt_ff_ms");
        assert_eq!(columns[7], "LCA_pat_dat_ms");
        assert_eq!(columns[8], "RCA_ptt_ff_ms");
        assert_eq!(columns[48], "LCA_Fem_ptt_ff_ms");
        assert_eq!(columns[59], "LRad_RRad_ptt_dat_ms");
        let mut unique = columns.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), columns.len());
    }

    #[test]
    fn positions_are_the_papers_table_1() {
        assert_eq!(LEFT_CAROTID.position, 0.65);
        assert_eq!(RIGHT_CAROTID.position, 0.6);
        assert_eq!(LEFT_RADIAL.position, 0.9);
        assert_eq!(RIGHT_FEMORAL.position, 0.5);
        assert!(SENSORS.iter().all(|s| (0.0..=1.0).contains(&s.position)));
    }
}
