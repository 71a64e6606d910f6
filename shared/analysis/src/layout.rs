//! The dataset's columns, named once: what `coordinator export` writes and what the final stage,
//! `coordinator manifest` and the figures read (layout `pulsefarm-dataset/2`; docs/farm-api.md
//! lists it in order). The timing columns are `ppg_sensors`' ([`ppg_sensors::site_column`],
//! [`ppg_sensors::pair_column`]), the targets' are [`crate::grid::Target::column`], the sampled
//! parameters are the population's names; everything else is here.

/// The layout's name, in `subjects.json` and a Parquet file's metadata: 2 has integer ids, the
/// acceptance flags and underscore pair names (`LCA_Fem`); 1 (`LCA-Fem`, no flags) is still read.
pub const FORMAT: &str = "pulsefarm-dataset/2";

// Identity.
/// The seed's subject index (an integer).
pub const SUBJECT: &str = "subject";
/// `train` or `test`.
pub const SPLIT: &str = "split";
/// Whether the subject passed the acceptance filters (`false` without a result).
pub const ACCEPTED: &str = "accepted";
/// Whether the subject has a result (a permanent failure or an unrun job has none).
pub const SIMULATED: &str = "simulated";

/// The flag of one acceptance criterion: `rejected_<criterion>`.
pub fn rejected(criterion: &str) -> String {
    format!("{REJECTED_PREFIX}{criterion}")
}

/// What every criterion's flag column starts with.
pub const REJECTED_PREFIX: &str = "rejected_";

// The subject's measures.
/// The heart rate of the analysed (last) beat, 60 over its own duration, per minute: the paper's
/// HR input. Not the sampled mean rate, which is the parameter column `heart_rate_per_min`.
pub const HEART_RATE: &str = "hr_bpm";
/// The aortic mean pressure of the analysed beat (the summary's), mmHg.
pub const AORTIC_MEAN_PRESSURE: &str = "mbp_mmhg";

// What the acceptance filters read, so that the published data can be filtered again.
pub const BRACHIAL_LEFT_SBP: &str = "brachial_left_sbp_mmhg";
pub const BRACHIAL_LEFT_DBP: &str = "brachial_left_dbp_mmhg";
pub const BRACHIAL_RIGHT_SBP: &str = "brachial_right_sbp_mmhg";
pub const BRACHIAL_RIGHT_DBP: &str = "brachial_right_dbp_mmhg";
pub const REFLECTION_COEFFICIENT: &str = "reflection_coefficient";

// The run.
/// The worker's wall time of the subject's run, s (its core-seconds: one run a core).
pub const WALL_TIME: &str = "wall_time_s";
/// The run's last time step, s.
pub const TIME_STEP: &str = "time_step_s";

/// The arterial path length from the aortic valve to a sensor, cm: `<sensor>_path_length_cm`.
pub fn path_length(sensor_key: &str) -> String {
    format!("{sensor_key}_path_length_cm")
}

// Provenance, as text: what must agree for chunks to be one database.
pub const SEED: &str = "seed";
pub const POPULATION_ID: &str = "population_id";
pub const CODE_VERSION: &str = "code_version";
