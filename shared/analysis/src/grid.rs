//! The experiment grid of Huttunen et al. (2019), section "Results" and the appendix tables:
//! measurement setups × the 23 input combinations × the four targets, and the dataset column
//! each of them reads.
//!
//! The paper's tables combine the timings ff (foot), p (peak), D (steepest rise) and DAT (dicrotic
//! notch) with HR, but never DAT together with HR: the two are nearly collinear (the paper's
//! r = 0.96–0.98 between DAT and 1/HR, section 3), so the 31 non-empty subsets of the five inputs
//! less the 8 that hold both leave exactly 23. HR enters as HR in beats per minute ("PTT/PAT times
//! and/or HR (input)", section 4); 1/HR appears in the paper only to explain that collinearity.

use std::fmt;

/// One input of a regressor, in the order the paper names them (`ff`, `p`, `D`, `DAT`, `HR`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Input {
    Foot,
    Peak,
    SteepestRise,
    DicroticNotch,
    HeartRate,
}

impl Input {
    pub const ALL: [Input; 5] = [Input::Foot, Input::Peak, Input::SteepestRise, Input::DicroticNotch, Input::HeartRate];

    /// The name in an input combination (`ff+p+DAT`).
    pub fn label(self) -> &'static str {
        match self {
            Input::Foot => "ff",
            Input::Peak => "p",
            Input::SteepestRise => "D",
            Input::DicroticNotch => "DAT",
            Input::HeartRate => "HR",
        }
    }

    /// The fiducial's part of a timing column name (`LCA_ptt_<this>_ms`); HR has none.
    fn column_suffix(self) -> Option<&'static str> {
        match self {
            Input::Foot => Some("ff"),
            Input::Peak => Some("p"),
            Input::SteepestRise => Some("d"),
            Input::DicroticNotch => Some("dat"),
            Input::HeartRate => None,
        }
    }
}

/// A set of inputs, always kept in the paper's order.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InputCombination(Vec<Input>);

impl InputCombination {
    /// The combination of these inputs (order and repeats do not matter); `None` when empty.
    pub fn new(inputs: &[Input]) -> Option<InputCombination> {
        let mut sorted = inputs.to_vec();
        sorted.sort();
        sorted.dedup();
        (!sorted.is_empty()).then_some(InputCombination(sorted))
    }

    /// Parses `ff+p+DAT` (the labels of [`Input::label`] joined by `+`).
    pub fn parse(text: &str) -> Option<InputCombination> {
        let inputs: Option<Vec<Input>> =
            text.split('+').map(|part| Input::ALL.into_iter().find(|input| input.label() == part.trim())).collect();
        InputCombination::new(&inputs?)
    }

    pub fn inputs(&self) -> &[Input] {
        &self.0
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl fmt::Display for InputCombination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let labels: Vec<&str> = self.0.iter().map(|input| input.label()).collect();
        f.write_str(&labels.join("+"))
    }
}

/// The paper's 23 input combinations, in table order: by number of inputs, then in the order of
/// the inputs' names (ff < p < D < DAT < HR) position by position.
pub fn paper_input_combinations() -> Vec<InputCombination> {
    let mut combinations: Vec<InputCombination> = (1u32..32)
        .map(|mask| Input::ALL.into_iter().enumerate().filter(move |(bit, _)| mask & (1 << bit) != 0).map(|(_, i)| i))
        .map(|inputs| InputCombination::new(&inputs.collect::<Vec<_>>()).expect("mask is non-zero"))
        .filter(|c| !(c.inputs().contains(&Input::DicroticNotch) && c.inputs().contains(&Input::HeartRate)))
        .collect();
    combinations.sort_by(|a, b| a.len().cmp(&b.len()).then_with(|| a.inputs().cmp(b.inputs())));
    combinations
}

/// A regression target and its dataset column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    AorticPulseWaveVelocity,
    DiastolicPressure,
    SystolicPressure,
    StrokeVolume,
}

impl Target {
    pub const ALL: [Target; 4] =
        [Target::AorticPulseWaveVelocity, Target::DiastolicPressure, Target::SystolicPressure, Target::StrokeVolume];

    pub fn label(self) -> &'static str {
        match self {
            Target::AorticPulseWaveVelocity => "aPWV",
            Target::DiastolicPressure => "DBP",
            Target::SystolicPressure => "SBP",
            Target::StrokeVolume => "SV",
        }
    }

    pub fn column(self) -> &'static str {
        match self {
            Target::AorticPulseWaveVelocity => "apwv_m_s",
            Target::DiastolicPressure => "dbp_mmhg",
            Target::SystolicPressure => "sbp_mmhg",
            Target::StrokeVolume => "sv_ml",
        }
    }

    /// The unit shown on figure axes.
    pub fn unit(self) -> &'static str {
        match self {
            Target::AorticPulseWaveVelocity => "m/s",
            Target::DiastolicPressure | Target::SystolicPressure => "mmHg",
            Target::StrokeVolume => "mL",
        }
    }

    pub fn parse(text: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|target| target.label() == text)
    }
}

/// The PPG sensor sites (the paper's Table 1, plus the left femoral).
pub const SITES: [&str; 6] = ["LCA", "RCA", "LRad", "RRad", "RFem", "LFem"];

/// Two-sensor differences: the paper's LCA−Fem (right femoral), LCA−RCA and LRad−RRad.
pub const DIFFERENCES: [&str; 3] = ["LCA-Fem", "LCA-RCA", "LRad-RRad"];

/// How a setup times the pulse.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Setup {
    /// Pulse transit time from aortic-valve opening to a site.
    TransitTime { site: &'static str },
    /// Pulse arrival time from the R-wave to a site.
    ArrivalTime { site: &'static str },
    /// The difference of the arrival of a feature at two sites.
    Difference { pair: &'static str },
}

impl Setup {
    /// `PTT_LCA`, `PAT_LCA`, `PTT_LCA-Fem`.
    pub fn name(&self) -> String {
        match self {
            Setup::TransitTime { site } => format!("PTT_{site}"),
            Setup::ArrivalTime { site } => format!("PAT_{site}"),
            Setup::Difference { pair } => format!("PTT_{pair}"),
        }
    }

    /// The dataset column of an input in this setup.
    pub fn column(&self, input: Input) -> String {
        let Some(suffix) = input.column_suffix() else { return "hr_bpm".to_string() };
        match self {
            Setup::TransitTime { site } => format!("{site}_ptt_{suffix}_ms"),
            Setup::ArrivalTime { site } => format!("{site}_pat_{suffix}_ms"),
            Setup::Difference { pair } => format!("{pair}_ptt_{suffix}_ms"),
        }
    }

    /// The columns of a combination, in its order.
    pub fn columns(&self, combination: &InputCombination) -> Vec<String> {
        combination.inputs().iter().map(|&input| self.column(input)).collect()
    }

    /// Whether the paper reports this setup (its eight appendix tables).
    pub fn in_paper(&self) -> bool {
        paper_setups().contains(self)
    }

    pub fn parse(name: &str) -> Option<Setup> {
        all_setups().into_iter().find(|setup| setup.name() == name)
    }
}

/// The paper's eight setups, in the order of its tables.
pub fn paper_setups() -> Vec<Setup> {
    vec![
        Setup::TransitTime { site: "LCA" },
        Setup::TransitTime { site: "RCA" },
        Setup::TransitTime { site: "LRad" },
        Setup::TransitTime { site: "RFem" },
        Setup::ArrivalTime { site: "LCA" },
        Setup::Difference { pair: "LCA-Fem" },
        Setup::Difference { pair: "LCA-RCA" },
        Setup::Difference { pair: "LRad-RRad" },
    ]
}

/// The paper's eight, then PTT at RRad and LFem and PAT at the other five sites.
pub fn all_setups() -> Vec<Setup> {
    let mut setups = paper_setups();
    setups.push(Setup::TransitTime { site: "RRad" });
    setups.push(Setup::TransitTime { site: "LFem" });
    setups.extend(SITES.iter().filter(|&&site| site != "LCA").map(|&site| Setup::ArrivalTime { site }));
    setups
}

/// Every timing column a dataset may hold: PTT and PAT of each fiducial at each site, then the
/// differences (the export's column order).
pub fn timing_columns() -> Vec<String> {
    let fiducials = [Input::Foot, Input::Peak, Input::SteepestRise, Input::DicroticNotch];
    let mut columns = Vec::new();
    for site in SITES {
        for setup in [Setup::TransitTime { site }, Setup::ArrivalTime { site }] {
            columns.extend(fiducials.iter().map(|&input| setup.column(input)));
        }
    }
    for pair in DIFFERENCES {
        columns.extend(fiducials.iter().map(|&input| Setup::Difference { pair }.column(input)));
    }
    columns
}

/// One regressor of the grid: a setup, an input combination and a target.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ModelKey {
    pub setup: Setup,
    pub inputs: InputCombination,
    pub target: Target,
}

impl ModelKey {
    /// `PTT_LCA/ff+p/aPWV`: unique, stable, and the name the results log and seeds use.
    pub fn name(&self) -> String {
        format!("{}/{}/{}", self.setup.name(), self.inputs, self.target.label())
    }

    pub fn parse(name: &str) -> Option<ModelKey> {
        let mut parts = name.split('/');
        let key = ModelKey {
            setup: Setup::parse(parts.next()?)?,
            inputs: InputCombination::parse(parts.next()?)?,
            target: Target::parse(parts.next()?)?,
        };
        parts.next().is_none().then_some(key)
    }
}

/// Every model of these setups: setup-major, then combination, then target (the tables' order).
pub fn grid(setups: &[Setup]) -> Vec<ModelKey> {
    let combinations = paper_input_combinations();
    let mut models = Vec::with_capacity(setups.len() * combinations.len() * Target::ALL.len());
    for setup in setups {
        for inputs in &combinations {
            for target in Target::ALL {
                models.push(ModelKey { setup: setup.clone(), inputs: inputs.clone(), target });
            }
        }
    }
    models
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_has_the_papers_counts() {
        let combinations = paper_input_combinations();
        assert_eq!(combinations.len(), 23);
        let by_size: Vec<usize> = (1..=5).map(|k| combinations.iter().filter(|c| c.len() == k).count()).collect();
        assert_eq!(by_size, [5, 9, 7, 2, 0]);
        assert_eq!(paper_setups().len(), 8);
        assert_eq!(all_setups().len(), 15);
        assert_eq!(grid(&paper_setups()).len(), 736, "the paper's ≈ 740 point-estimate fits");
        assert_eq!(timing_columns().len(), 60);
    }

    #[test]
    fn combinations_follow_the_papers_order_and_never_pair_dat_with_hr() {
        let names: Vec<String> = paper_input_combinations().iter().map(|c| c.to_string()).collect();
        assert_eq!(&names[..5], ["ff", "p", "D", "DAT", "HR"]);
        assert_eq!(names[5], "ff+p");
        assert_eq!(names[21], "ff+p+D+DAT");
        assert_eq!(names[22], "ff+p+D+HR");
        assert!(names.iter().all(|n| !(n.contains("DAT") && n.contains("HR"))));
        for figure_combination in ["ff+p+DAT", "ff+D+DAT", "ff+HR", "ff+D"] {
            assert!(names.iter().any(|n| n == figure_combination), "{figure_combination}");
        }
    }

    #[test]
    fn names_and_columns_round_trip() {
        let key = ModelKey {
            setup: Setup::Difference { pair: "LCA-Fem" },
            inputs: InputCombination::parse("D+ff+HR").unwrap(),
            target: Target::SystolicPressure,
        };
        assert_eq!(key.name(), "PTT_LCA-Fem/ff+D+HR/SBP");
        assert_eq!(ModelKey::parse(&key.name()), Some(key.clone()));
        assert_eq!(key.setup.columns(&key.inputs), ["LCA-Fem_ptt_ff_ms", "LCA-Fem_ptt_d_ms", "hr_bpm"]);
        assert_eq!(Setup::ArrivalTime { site: "RRad" }.column(Input::DicroticNotch), "RRad_pat_dat_ms");
        assert!(ModelKey::parse("PTT_LCA/ff+x/SBP").is_none());
        assert!(Setup::parse("PTT_Aorta").is_none());
    }
}
