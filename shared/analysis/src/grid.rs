//! The experiment grid of Huttunen et al. (2019), section "Results" and the appendix tables:
//! measurement setups × the 23 input combinations × the four targets, and the dataset column
//! each of them reads.
//!
//! The paper's tables list exactly 23 combinations of the timings ff (foot), p (peak), D
//! (steepest rise) and DAT (dicrotic notch) with HR, in a fixed row order
//! ([`PAPER_INPUT_COMBINATIONS`]): each single input, then each timing with HR, then ff with
//! the other timings (each with and without HR). DAT does appear with HR; p, D and DAT without
//! ff appear only alone or with HR. The five subsets of p, D and DAT that the paper leaves out
//! ([`EXTRA_INPUT_COMBINATIONS`]) can be fitted too, as an option ([`Combinations::All`]). HR
//! enters as HR in beats per minute ("PTT/PAT times and/or HR (input)", section 4).

use std::fmt;

use ppg_sensors::{Feature, Origin, SENSOR_KEYS};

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

    /// The timed feature of the pulse the input is; HR is none.
    fn feature(self) -> Option<Feature> {
        match self {
            Input::Foot => Some(Feature::Foot),
            Input::Peak => Some(Feature::Peak),
            Input::SteepestRise => Some(Feature::SteepestRise),
            Input::DicroticNotch => Some(Feature::DicroticNotch),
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

/// The paper's 23 input combinations, in the row order of its appendix tables.
pub const PAPER_INPUT_COMBINATIONS: [&str; 23] = [
    "HR",
    "ff",
    "p",
    "D",
    "DAT",
    "ff+HR",
    "p+HR",
    "D+HR",
    "DAT+HR",
    "ff+p",
    "ff+p+HR",
    "ff+D",
    "ff+D+HR",
    "ff+DAT",
    "ff+DAT+HR",
    "ff+p+D",
    "ff+p+D+HR",
    "ff+p+DAT",
    "ff+p+DAT+HR",
    "ff+D+DAT",
    "ff+D+DAT+HR",
    "ff+p+D+DAT",
    "ff+p+D+DAT+HR",
];

/// The combinations of two or three of p, D and DAT (with HR for p+D) that the paper does not
/// fit: an option beyond its tables, after its 23.
pub const EXTRA_INPUT_COMBINATIONS: [&str; 5] = ["p+D", "p+DAT", "D+DAT", "p+D+HR", "p+D+DAT"];

/// The paper's 23 input combinations, in its tables' row order.
pub fn paper_input_combinations() -> Vec<InputCombination> {
    Combinations::Paper.list()
}

/// Which input combinations a grid fits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Combinations {
    /// The paper's 23, in its order.
    #[default]
    Paper,
    /// The paper's 23, then [`EXTRA_INPUT_COMBINATIONS`].
    All,
}

impl Combinations {
    pub fn parse(text: &str) -> Option<Combinations> {
        match text {
            "paper" => Some(Combinations::Paper),
            "all" => Some(Combinations::All),
            _ => None,
        }
    }

    pub fn list(self) -> Vec<InputCombination> {
        let extra: &[&str] = match self {
            Combinations::Paper => &[],
            Combinations::All => &EXTRA_INPUT_COMBINATIONS,
        };
        PAPER_INPUT_COMBINATIONS
            .iter()
            .chain(extra)
            .map(|label| InputCombination::parse(label).expect("the compiled-in combinations parse"))
            .collect()
    }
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

    pub const fn column(self) -> &'static str {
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
        let Some(feature) = input.feature() else { return crate::layout::HEART_RATE.to_string() };
        match self {
            Setup::TransitTime { site } => ppg_sensors::site_column(site, Origin::ValveOpening, feature),
            Setup::ArrivalTime { site } => ppg_sensors::site_column(site, Origin::RWave, feature),
            Setup::Difference { pair } => match ppg_sensors::pair(pair) {
                Some(pair) => ppg_sensors::pair_column(pair, feature),
                None => format!("{pair}_ptt_{}_ms", feature.suffix()),
            },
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
    setups.extend(SENSOR_KEYS.iter().filter(|&&site| site != "LCA").map(|&site| Setup::ArrivalTime { site }));
    setups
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

/// Every model of these setups over the paper's 23 combinations: setup-major, then
/// combination, then target (the tables' order).
pub fn grid(setups: &[Setup]) -> Vec<ModelKey> {
    grid_with(setups, Combinations::Paper)
}

/// [`grid`] over a choice of combinations.
pub fn grid_with(setups: &[Setup], combinations: Combinations) -> Vec<ModelKey> {
    let combinations = combinations.list();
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
        assert_eq!(by_size, [5, 7, 6, 4, 1]);
        assert_eq!(paper_setups().len(), 8);
        assert_eq!(all_setups().len(), 15);
        assert_eq!(grid(&paper_setups()).len(), 736, "the paper's ≈ 740 point-estimate fits");
        assert_eq!(grid_with(&paper_setups(), Combinations::All).len(), 8 * 28 * 4);
        assert_eq!(ppg_sensors::timing_columns().len(), 60);
    }

    #[test]
    fn the_grid_names_the_papers_23_combinations_in_its_order() {
        let names: Vec<String> = paper_input_combinations().iter().map(|c| c.to_string()).collect();
        assert_eq!(
            names,
            [
                "HR",
                "ff",
                "p",
                "D",
                "DAT",
                "ff+HR",
                "p+HR",
                "D+HR",
                "DAT+HR",
                "ff+p",
                "ff+p+HR",
                "ff+D",
                "ff+D+HR",
                "ff+DAT",
                "ff+DAT+HR",
                "ff+p+D",
                "ff+p+D+HR",
                "ff+p+DAT",
                "ff+p+DAT+HR",
                "ff+D+DAT",
                "ff+D+DAT+HR",
                "ff+p+D+DAT",
                "ff+p+D+DAT+HR",
            ]
        );
        // Every label is already in the inputs' canonical order, so it round-trips.
        for label in PAPER_INPUT_COMBINATIONS.iter().chain(&EXTRA_INPUT_COMBINATIONS) {
            assert_eq!(InputCombination::parse(label).unwrap().to_string(), *label);
        }
        // Without ff, p, D and DAT appear only alone or with HR.
        for c in paper_input_combinations() {
            let timings = c.inputs().iter().filter(|&&i| i != Input::HeartRate).count();
            if timings > 1 {
                assert!(c.inputs().contains(&Input::Foot), "{c}");
            }
        }
        // The extras are new, distinct, and the rest of the 31 subsets less those pairing DAT
        // with HR and without ff — no others.
        let all = Combinations::All.list();
        assert_eq!(all.len(), 28);
        let mut unique = all.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), 28);
        assert_eq!(Combinations::parse("all"), Some(Combinations::All));
        assert_eq!(Combinations::parse("paper"), Some(Combinations::Paper));
        assert_eq!(Combinations::parse("23"), None);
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
        assert_eq!(key.setup.columns(&key.inputs), ["LCA_Fem_ptt_ff_ms", "LCA_Fem_ptt_d_ms", "hr_bpm"]);
        assert_eq!(Setup::ArrivalTime { site: "RRad" }.column(Input::DicroticNotch), "RRad_pat_dat_ms");
        assert!(ModelKey::parse("PTT_LCA/ff+x/SBP").is_none());
        assert!(Setup::parse("PTT_Aorta").is_none());
    }
}
