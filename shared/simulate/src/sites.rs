//! The recording sites: segment, relative position and the file name a run writes them under.

/// One recording site.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Site {
    /// File stem and key in summaries, e.g. `aortic_root`.
    pub name: &'static str,
    pub segment: &'static str,
    /// Relative position along the segment.
    pub position: f64,
}

impl Site {
    /// The recording site of a PPG sensor.
    pub const fn sensor(sensor: ppg_sensors::Sensor) -> Site {
        Site { name: sensor.recorded_site, segment: sensor.segment, position: sensor.position }
    }
}

/// The sites every run records; the carotid, radial and femoral ones are the paper's PPG
/// sensors (`ppg_sensors::SENSORS`, its Table 1).
pub const SITES: &[Site] = &[
    Site { name: "aortic_root", segment: "aortic_root", position: 0.0 },
    Site { name: "aortic_arch", segment: "aortic_arch_1", position: 0.5 },
    Site::sensor(ppg_sensors::LEFT_CAROTID),
    Site::sensor(ppg_sensors::RIGHT_CAROTID),
    Site { name: "left_brachial", segment: "left_brachial", position: 0.5 },
    Site { name: "right_brachial", segment: "right_brachial", position: 0.5 },
    // The acceptance filter's other brachial probe positions (`pulse::acceptance`).
    Site { name: "left_brachial_proximal", segment: "left_brachial", position: 0.25 },
    Site { name: "right_brachial_proximal", segment: "right_brachial", position: 0.25 },
    Site { name: "left_brachial_distal", segment: "left_brachial", position: 0.75 },
    Site { name: "right_brachial_distal", segment: "right_brachial", position: 0.75 },
    Site::sensor(ppg_sensors::LEFT_RADIAL),
    Site::sensor(ppg_sensors::RIGHT_RADIAL),
    Site::sensor(ppg_sensors::LEFT_FEMORAL),
    Site::sensor(ppg_sensors::RIGHT_FEMORAL),
    Site { name: "main_pulmonary_artery", segment: "main_pulmonary_artery", position: 0.0 },
    Site { name: "left_main_coronary", segment: "left_main_coronary", position: 0.0 },
    Site { name: "right_coronary", segment: "right_coronary", position: 0.0 },
    // The aortic–iliac bifurcation, for its reflection coefficient: the distal abdominal aorta's
    // outlet and the proximal common iliacs.
    Site { name: "distal_abdominal_aorta", segment: "abdominal_aorta_5", position: 1.0 },
    Site { name: "left_common_iliac", segment: "left_common_iliac", position: 0.0 },
    Site { name: "right_common_iliac", segment: "right_common_iliac", position: 0.0 },
];
