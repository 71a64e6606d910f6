//! The named verification cases and the runner that turns a network file into waveforms and
//! metrics: run a number of cycles, record the probes over the last two, compare the last with
//! the benchmark's reference where there is one, check the volume balance and periodicity.

use std::str::FromStr;

use circulation::{Recorder, Simulation, SimulationError, SimulationSettings};
use network_file::{parse_network_file, NetworkFile};
use serde::Serialize;

use crate::boileau::{
    flow_errors, measures_within, parse_reference, periodic_sample, pressure_errors, ErrorMeasures, PublishedSpread,
    CCA_MIDPOINT, IBIF_AORTA_MID, IBIF_ILIAC_MID, IBIF_JUNCTION, UTA_MIDPOINT,
};
use crate::convergence::{default_meshes, ConvergenceAtOrder, ConvergenceProblem};

/// A verification case by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseName {
    Convergence,
    Cca,
    Uta,
    Ibif,
    Adan56,
    Matthys37,
    Nektar55,
}

impl CaseName {
    pub const ALL: [CaseName; 7] = [
        CaseName::Convergence,
        CaseName::Cca,
        CaseName::Uta,
        CaseName::Ibif,
        CaseName::Adan56,
        CaseName::Matthys37,
        CaseName::Nektar55,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            CaseName::Convergence => "convergence",
            CaseName::Cca => "cca",
            CaseName::Uta => "uta",
            CaseName::Ibif => "ibif",
            CaseName::Adan56 => "adan56",
            CaseName::Matthys37 => "matthys37",
            CaseName::Nektar55 => "nektar55",
        }
    }

    /// Whether the case is run until periodic and checked for it. The Nektar++ 55-artery case is
    /// a speed case with reflection-free outlets and Nektar's short test run; it is run for a
    /// fixed number of cycles.
    pub fn runs_to_periodic_state(self) -> bool {
        !matches!(self, CaseName::Nektar55 | CaseName::Convergence)
    }

    /// The network file of a network case (compiled in).
    pub fn network_text(self) -> Option<&'static str> {
        Some(match self {
            CaseName::Convergence => return None,
            CaseName::Cca => include_str!("../cases/cca.toml"),
            CaseName::Uta => include_str!("../cases/uta.toml"),
            CaseName::Ibif => include_str!("../cases/ibif.toml"),
            CaseName::Adan56 => include_str!("../cases/adan56.toml"),
            CaseName::Matthys37 => include_str!("../cases/matthys37.toml"),
            CaseName::Nektar55 => include_str!("../cases/nektar55.toml"),
        })
    }

    /// The 3D references of the Boileau cases: (probe, file text, phase of the file's t = 0 in
    /// the inflow cycle, published spread of the 1D schemes).
    fn references(self) -> Vec<(&'static str, &'static str, f64, PublishedSpread)> {
        match self {
            CaseName::Cca => {
                vec![("midpoint", include_str!("../data/boileau2015/cca_midpoint.txt"), 0.056, CCA_MIDPOINT)]
            }
            CaseName::Uta => {
                vec![("midpoint", include_str!("../data/boileau2015/uta_midpoint.txt"), 0.002, UTA_MIDPOINT)]
            }
            CaseName::Ibif => vec![
                ("aorta_mid", include_str!("../data/boileau2015/ibif_aorta_mid.txt"), 0.001, IBIF_AORTA_MID),
                ("junction", include_str!("../data/boileau2015/ibif_junction.txt"), 0.001, IBIF_JUNCTION),
                ("iliac_mid", include_str!("../data/boileau2015/ibif_iliac_mid.txt"), 0.001, IBIF_ILIAC_MID),
            ],
            _ => Vec::new(),
        }
    }
}

impl FromStr for CaseName {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CaseName::ALL.iter().copied().find(|c| c.as_str() == s).ok_or_else(|| {
            let names: Vec<_> = CaseName::ALL.iter().map(|c| c.as_str()).collect();
            format!("unknown case {s:?}; the cases are {}", names.join(", "))
        })
    }
}

/// Overrides of a case's own settings.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CaseOptions {
    pub time_step_s: Option<f64>,
    pub cycles: Option<u32>,
    /// Output sampling interval; default 1 ms.
    pub sample_interval_s: Option<f64>,
}

/// One recorded site over the final cycle, time from 0.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SiteWaveform {
    pub name: String,
    pub time_s: Vec<f64>,
    pub pressure_pa: Vec<f64>,
    pub flow_m3_s: Vec<f64>,
    pub area_m2: Vec<f64>,
}

/// The comparison of one site with its 3D reference.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SiteComparison {
    pub site: String,
    pub pressure: ErrorMeasures,
    pub flow: ErrorMeasures,
    pub published: PublishedSpread,
    pub within_published_spread: bool,
}

/// Summary figures of a site over the last cycle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SiteSummary {
    pub site: String,
    pub systolic_mmhg: f64,
    pub diastolic_mmhg: f64,
    pub mean_mmhg: f64,
    pub mean_flow_ml_s: f64,
    /// max |p_last − p_previous| over the cycle / pulse pressure.
    pub periodicity_rel: f64,
}

/// Volume accounting over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MassBalance {
    pub initial_volume_m3: f64,
    pub volume_change_m3: f64,
    pub boundary_inflow_m3: f64,
    /// |ΔV − ∫ inflow| / initial volume.
    pub relative_error: f64,
    pub max_junction_relative_imbalance: f64,
}

/// Everything a case measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseMetrics {
    pub case: String,
    pub segments: usize,
    pub elements: usize,
    pub time_step_s: f64,
    pub cycles: u32,
    pub cardiac_period_s: f64,
    pub steps: u64,
    pub element_steps: u64,
    pub mass_balance: Option<MassBalance>,
    pub sites: Vec<SiteSummary>,
    pub benchmark: Vec<SiteComparison>,
    pub convergence: Vec<ConvergenceAtOrder>,
    pub checks: Vec<Check>,
}

/// One pass/fail criterion with the measured value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    pub name: String,
    pub value: f64,
    pub limit: String,
    pub passed: bool,
}

/// What running a case gives.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseReport {
    pub metrics: CaseMetrics,
    pub waveforms: Vec<SiteWaveform>,
}

impl CaseReport {
    pub fn passed(&self) -> bool {
        self.metrics.checks.iter().all(|c| c.passed)
    }

    pub fn failures(&self) -> Vec<&Check> {
        self.metrics.checks.iter().filter(|c| !c.passed).collect()
    }
}

/// Why a case could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum CaseError {
    Network(String),
    Simulation(SimulationError),
    Settings(String),
}

impl std::fmt::Display for CaseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaseError::Network(m) => write!(f, "{m}"),
            CaseError::Simulation(e) => write!(f, "{e}"),
            CaseError::Settings(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for CaseError {}

impl From<SimulationError> for CaseError {
    fn from(e: SimulationError) -> Self {
        CaseError::Simulation(e)
    }
}

const MMHG: f64 = 133.322_387_415;

/// Cycles are run until the pressure at every probe changes between the last two by at most
/// this fraction of its pulse pressure (the benchmark's references are periodic states).
pub const PERIODICITY_TOLERANCE: f64 = 1.0e-4;
/// The most cycles a case runs when it does not converge to a periodic state.
pub const MAX_CYCLES: u32 = 60;

/// max over probes of max_t |p_last − p_previous| / pulse pressure of the last cycle.
fn worst_periodicity(recorder: &Recorder, samples_per_cycle: usize) -> f64 {
    recorder
        .records()
        .iter()
        .map(|record| {
            let n = record.samples.len();
            if n < 2 * samples_per_cycle {
                return f64::INFINITY;
            }
            let last = &record.samples[n - samples_per_cycle..];
            let previous = &record.samples[n - 2 * samples_per_cycle..n - samples_per_cycle];
            let (hi, lo) =
                last.iter().fold((f64::MIN, f64::MAX), |(a, b), s| (a.max(s.pressure_pa), b.min(s.pressure_pa)));
            let drift =
                last.iter().zip(previous).map(|(a, b)| (a.pressure_pa - b.pressure_pa).abs()).fold(0.0, f64::max);
            drift / (hi - lo)
        })
        .fold(0.0, f64::max)
}

/// Runs a named case. `progress` is called with the fraction done, about every per cent.
pub fn run_case(case: CaseName, options: CaseOptions, progress: &mut dyn FnMut(f64)) -> Result<CaseReport, CaseError> {
    match case.network_text() {
        None => run_convergence(progress),
        Some(text) => {
            let file = parse_network_file(text).map_err(|e| CaseError::Network(e.to_string()))?;
            run_network_case(case, &file, options, progress)
        }
    }
}

fn check(checks: &mut Vec<Check>, name: String, value: f64, limit: String, passed: bool) {
    checks.push(Check { name, value, limit, passed });
}

fn run_convergence(progress: &mut dyn FnMut(f64)) -> Result<CaseReport, CaseError> {
    let problem = ConvergenceProblem::default();
    let mut studies = Vec::new();
    let mut checks = Vec::new();
    for order in 1..=4 {
        let study = problem.study(order, &default_meshes(order))?;
        let required = order as f64 + 1.0 - 0.3;
        check(
            &mut checks,
            format!("observed L2 order at p = {order}"),
            study.observed_order,
            format!(">= {required}"),
            study.observed_order >= required,
        );
        studies.push(study);
        progress(order as f64 / 4.0);
    }
    let steps = (problem.final_time_s / problem.time_step_s).round() as u64;
    let element_steps = studies.iter().flat_map(|s| &s.runs).map(|r| r.elements as u64 * steps).sum();
    // The finest p = 3 run's final state is the site waveform of this case: A along the vessel.
    let metrics = CaseMetrics {
        case: "convergence".into(),
        segments: 1,
        elements: 0,
        time_step_s: problem.time_step_s,
        cycles: 1,
        cardiac_period_s: problem.final_time_s,
        steps,
        element_steps,
        mass_balance: None,
        sites: Vec::new(),
        benchmark: Vec::new(),
        convergence: studies,
        checks,
    };
    Ok(CaseReport { metrics, waveforms: Vec::new() })
}

/// The time step a case runs with: its own, or a quarter of the CFL estimate capped at 10 µs.
pub fn case_time_step(file: &NetworkFile, options: &CaseOptions) -> f64 {
    options
        .time_step_s
        .or(file.run.as_ref().and_then(|r| r.time_step_s))
        .unwrap_or_else(|| (0.25 * Simulation::stable_time_step_estimate(&file.network)).min(1.0e-5))
}

fn run_network_case(
    case: CaseName,
    file: &NetworkFile,
    options: CaseOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<CaseReport, CaseError> {
    let network = &file.network;
    let run = file.run.clone().ok_or_else(|| CaseError::Settings("the case file has no [run] table".into()))?;
    let period = run
        .cardiac_period_s
        .ok_or_else(|| CaseError::Settings("the case file's [run] has no cardiac_period_s".into()))?;
    let dt = case_time_step(file, &options);
    let interval = options.sample_interval_s.unwrap_or(1.0e-3);
    let mut simulation = Simulation::new(network, SimulationSettings::new(dt, run.initial_pressure_pa))?;
    let probes = file
        .probes
        .iter()
        .map(|p| (p.name.clone(), simulation.probe_point(network.segment_id(&p.segment).unwrap(), p.position)))
        .collect();
    let mut recorder = Recorder::new(probes, interval, 0.0);
    let initial_volume = simulation.segment_volume_m3();
    let samples_per_cycle = (period / interval).round() as usize;
    // Like openBF: run cycle after cycle until the last two agree (or a cycle count is forced).
    let (min_cycles, max_cycles) = match options.cycles {
        Some(n) => (n.max(2), n.max(2)),
        None if !case.runs_to_periodic_state() => (run.cycles.max(2), run.cycles.max(2)),
        None => (run.cycles.clamp(2, MAX_CYCLES), MAX_CYCLES),
    };
    let cycling = Cycling { steps_per_cycle: period / dt, samples_per_cycle, min_cycles, max_cycles };
    let (steps, cycles) = run_cycles(&mut simulation, &mut recorder, &cycling, progress)?;
    let (sites, waveforms) = last_cycle(&recorder, samples_per_cycle, interval);
    let mass_balance = mass_balance(&simulation, initial_volume);
    let mut checks = conservation_checks(network, &mass_balance);
    let benchmark = compare_with_references(case, &waveforms, period, &mut checks)?;
    physiological_checks(case, &sites, &mut checks);
    let metrics = CaseMetrics {
        case: case.as_str().into(),
        segments: network.segments.len(),
        elements: network.total_elements(),
        time_step_s: dt,
        cycles,
        cardiac_period_s: period,
        steps,
        element_steps: steps * network.total_elements() as u64,
        mass_balance: Some(mass_balance),
        sites,
        benchmark,
        convergence: Vec::new(),
        checks,
    };
    Ok(CaseReport { metrics, waveforms })
}

/// How a case runs cycle after cycle.
struct Cycling {
    steps_per_cycle: f64,
    samples_per_cycle: usize,
    min_cycles: u32,
    max_cycles: u32,
}

/// Steps whole cycles, recording every step, until the last two cycles agree to
/// [`PERIODICITY_TOLERANCE`] (after at least `min_cycles`) or `max_cycles` have run; returns the
/// steps and cycles taken.
fn run_cycles(
    simulation: &mut Simulation,
    recorder: &mut Recorder,
    cycling: &Cycling,
    progress: &mut dyn FnMut(f64),
) -> Result<(u64, u32), CaseError> {
    let mut steps = 0u64;
    let mut cycles = 0;
    recorder.observe(simulation);
    while cycles < cycling.max_cycles {
        cycles += 1;
        let cycle_end = (cycles as f64 * cycling.steps_per_cycle).round() as u64;
        while steps < cycle_end {
            simulation.step()?;
            steps += 1;
            recorder.observe(simulation);
        }
        progress(cycles as f64 / cycling.max_cycles as f64);
        if cycles >= cycling.min_cycles
            && worst_periodicity(recorder, cycling.samples_per_cycle) <= PERIODICITY_TOLERANCE
        {
            break;
        }
    }
    progress(1.0);
    Ok((steps, cycles))
}

/// Every probe's last cycle: its pressure summary (with the drift from the cycle before) and its
/// waveform, time from 0.
fn last_cycle(recorder: &Recorder, samples_per_cycle: usize, interval: f64) -> (Vec<SiteSummary>, Vec<SiteWaveform>) {
    let mut waveforms = Vec::new();
    let mut sites = Vec::new();
    for record in recorder.records() {
        let n = record.samples.len();
        let last = &record.samples[n.saturating_sub(samples_per_cycle)..];
        let previous = &record.samples[n.saturating_sub(2 * samples_per_cycle)..n.saturating_sub(samples_per_cycle)];
        let pressure: Vec<f64> = last.iter().map(|s| s.pressure_pa).collect();
        let (max_p, min_p) = pressure.iter().fold((f64::MIN, f64::MAX), |(a, b), &p| (a.max(p), b.min(p)));
        let drift = last.iter().zip(previous).map(|(a, b)| (a.pressure_pa - b.pressure_pa).abs()).fold(0.0, f64::max);
        sites.push(SiteSummary {
            site: record.name.clone(),
            systolic_mmhg: max_p / MMHG,
            diastolic_mmhg: min_p / MMHG,
            mean_mmhg: pressure.iter().sum::<f64>() / pressure.len() as f64 / MMHG,
            mean_flow_ml_s: last.iter().map(|s| s.flow_m3_s).sum::<f64>() / last.len() as f64 * 1e6,
            periodicity_rel: drift / (max_p - min_p),
        });
        waveforms.push(SiteWaveform {
            name: record.name.clone(),
            time_s: (0..last.len()).map(|k| k as f64 * interval).collect(),
            pressure_pa: pressure,
            flow_m3_s: last.iter().map(|s| s.flow_m3_s).collect(),
            area_m2: last.iter().map(|s| s.area_m2).collect(),
        });
    }
    (sites, waveforms)
}

/// The segments' volume change against the boundaries' net inflow, and the junctions' worst
/// mass imbalance.
fn mass_balance(simulation: &Simulation, initial_volume: f64) -> MassBalance {
    let max_junction_relative_imbalance = simulation
        .coupling_diagnostics()
        .iter()
        .filter(|(label, _)| label.starts_with("junction"))
        .map(|(_, d)| d.relative_mass_imbalance())
        .fold(0.0, f64::max);
    let volume_change = simulation.segment_volume_m3() - initial_volume;
    let inflow = simulation.boundary_inflow_m3();
    MassBalance {
        initial_volume_m3: initial_volume,
        volume_change_m3: volume_change,
        boundary_inflow_m3: inflow,
        relative_error: (volume_change - inflow).abs() / initial_volume,
        max_junction_relative_imbalance,
    }
}

/// Mass conservation: over the network to 10⁻⁸ of its volume, at each junction to 10⁻¹⁰.
fn conservation_checks(network: &circulation::Network, mass_balance: &MassBalance) -> Vec<Check> {
    let mut checks = Vec::new();
    check(
        &mut checks,
        "volume change = boundary inflow (relative to the network volume)".into(),
        mass_balance.relative_error,
        "<= 1e-8".into(),
        mass_balance.relative_error <= 1e-8,
    );
    if !network.junctions.is_empty() {
        let imbalance = mass_balance.max_junction_relative_imbalance;
        check(
            &mut checks,
            "largest junction mass imbalance (relative)".into(),
            imbalance,
            "<= 1e-10".into(),
            imbalance <= 1e-10,
        );
    }
    checks
}

fn compare_with_references(
    case: CaseName,
    waveforms: &[SiteWaveform],
    period: f64,
    checks: &mut Vec<Check>,
) -> Result<Vec<SiteComparison>, CaseError> {
    let mut comparisons = Vec::new();
    for (site, text, phase, published) in case.references() {
        let reference = parse_reference(text).map_err(|e| CaseError::Settings(format!("reference {site}: {e}")))?;
        let waveform = waveforms
            .iter()
            .find(|w| w.name == site)
            .ok_or_else(|| CaseError::Settings(format!("the case records no probe named {site}")))?;
        let at = |values: &[f64]| -> Vec<f64> {
            reference.time_s.iter().map(|t| periodic_sample(values, period, t + phase)).collect()
        };
        let pressure = pressure_errors(&at(&waveform.pressure_pa), &reference.pressure_pa);
        let flow = flow_errors(&at(&waveform.flow_m3_s), &reference.flow_m3_s);
        let mut within = true;
        for (quantity, measures, ranges) in
            [("pressure", &pressure, &published.pressure), ("flow", &flow, &published.flow)]
        {
            for (measure, ok) in measures_within(measures, ranges, 0.25) {
                within &= ok;
                let value = match measure {
                    "rms" => measures.rms,
                    "max" => measures.max,
                    "sys" => measures.sys,
                    _ => measures.dias,
                };
                let worst = ranges[["rms", "max", "sys", "dias"].iter().position(|m| *m == measure).unwrap()]
                    .map(|r| r.low.abs().max(r.high.abs()))
                    .unwrap_or(f64::NAN);
                check(
                    checks,
                    format!("{site} {quantity} {measure} error vs 3D (%)"),
                    value,
                    format!("|value| <= 1.25 x worst published 1D scheme ({worst})"),
                    ok,
                );
            }
        }
        comparisons.push(SiteComparison {
            site: site.into(),
            pressure,
            flow,
            published,
            within_published_spread: within,
        });
    }
    Ok(comparisons)
}

fn physiological_checks(case: CaseName, sites: &[SiteSummary], checks: &mut Vec<Check>) {
    if !case.runs_to_periodic_state() {
        return;
    }
    for site in sites {
        check(
            checks,
            format!("{} periodicity (last two cycles)", site.site),
            site.periodicity_rel,
            format!("<= {PERIODICITY_TOLERANCE} of the pulse pressure"),
            site.periodicity_rel <= PERIODICITY_TOLERANCE,
        );
    }
    let find = |name: &str| sites.iter().find(|s| s.site == name);
    if case == CaseName::Matthys37 {
        // The in-vitro model is driven to physiological pressures (Matthys et al. 2007).
        if let Some(root) = find("v1_mid") {
            let (sys, dia) = (root.systolic_mmhg, root.diastolic_mmhg);
            check(checks, "aortic (v1) systolic (mmHg)".into(), sys, "90–160".into(), (90.0..=160.0).contains(&sys));
            check(checks, "aortic (v1) diastolic (mmHg)".into(), dia, "40–100".into(), (40.0..=100.0).contains(&dia));
        }
        return;
    }
    if case != CaseName::Adan56 {
        return;
    }
    if let Some(root) = find("aortic_root") {
        check(
            checks,
            "aortic root systolic (mmHg)".into(),
            root.systolic_mmhg,
            "90–160".into(),
            (90.0..=160.0).contains(&root.systolic_mmhg),
        );
        check(
            checks,
            "aortic root diastolic (mmHg)".into(),
            root.diastolic_mmhg,
            "50–100".into(),
            (50.0..=100.0).contains(&root.diastolic_mmhg),
        );
        if let Some(radial) = find("right_radial_mid") {
            let amplification =
                (radial.systolic_mmhg - radial.diastolic_mmhg) / (root.systolic_mmhg - root.diastolic_mmhg);
            check(checks, "radial / aortic pulse pressure".into(), amplification, ">= 1".into(), amplification >= 1.0);
            let drop = root.mean_mmhg - radial.mean_mmhg;
            check(
                checks,
                "mean pressure drop root → radial (mmHg)".into(),
                drop,
                "0–20".into(),
                (0.0..=20.0).contains(&drop),
            );
        }
    }
}
