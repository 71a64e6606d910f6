//! A synthetic subjects dataset at the paper's size, in the export's CSV layout, for the tables
//! bench. It is not the virtual database (that costs ≈ 1400 core-hours to simulate): the rows are
//! drawn from a seeded generator and only shaped like ours, so that the optimiser meets the same
//! kind of problem as on real data.
//!
//! Each subject has a body size, an aortic PWV (the target aPWV), PWVs of the carotid, arm and
//! leg arteries loosely tied to it, and HR. A site's foot PTT is the sum of path length / PWV over
//! the aortic and branch parts of its path, plus jitter; the peak, steepest rise and dicrotic
//! notch follow the foot by HR-dependent amounts that are partly shared across sites (one ejection
//! per beat), as in `learn`'s `gp_fit` bench. PAT = PTT + PEP. The differences are second site −
//! first site, as the worker computes them. SV falls with HR, DBP and SBP rise with aPWV (SBP also
//! with SV), each with noise; PEP shortens with SV, so PAT carries a little of it.
//!
//! Train: 9986 subjects of which 5222 accepted; test: 1792 of which 930 accepted (≈ 52 %, the
//! paper's rates). Subjects that are not accepted sometimes lack their dicrotic notch, as real
//! rejected beats do; accepted ones are complete, so every model fits on 5222 rows and scores 930.

use random_streams::Xoshiro256StarStar;

pub const TRAIN_SIMULATED: usize = 9986;
pub const TRAIN_ACCEPTED: usize = 5222;
pub const TEST_SIMULATED: usize = 1792;
pub const TEST_ACCEPTED: usize = 930;

/// The fiducials in the layout's order and their column suffixes.

/// Uniforms and normals from xoshiro256**.
struct Draws(Xoshiro256StarStar);

impl Draws {
    fn new(seed: u64) -> Self {
        Draws(Xoshiro256StarStar::from_splitmix_seed(&mut seed.clone()))
    }

    /// Uniform on [0, 1) from the top 53 bits.
    fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller, one of the pair).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// One site's path: metres of aorta (at aPWV) and of branch artery (at the branch's PWV).
struct Path {
    site: &'static str,
    aorta_m: f64,
    branch_m: f64,
    branch: Branch,
    /// Extra delay of the peak and notch behind the foot at this site (peripheral waves are
    /// steeper and their notch later), in ms.
    peak_extra_ms: f64,
    notch_extra_ms: f64,
}

#[derive(Clone, Copy)]
enum Branch {
    Carotid,
    Arm,
    Leg,
}

/// (site, metres of aorta, metres of branch, branch, peak extra ms, notch extra ms).
const PATHS: [Path; 6] = [
    path("LCA", 0.07, 0.13, Branch::Carotid, 0.0, 0.0),
    path("RCA", 0.04, 0.16, Branch::Carotid, 0.0, 0.0),
    path("LRad", 0.09, 0.70, Branch::Arm, -8.0, 15.0),
    path("RRad", 0.04, 0.74, Branch::Arm, -8.0, 15.0),
    path("RFem", 0.55, 0.30, Branch::Leg, -12.0, 25.0),
    path("LFem", 0.55, 0.31, Branch::Leg, -12.0, 25.0),
];

const fn path(site: &'static str, aorta_m: f64, branch_m: f64, branch: Branch, peak: f64, notch: f64) -> Path {
    Path { site, aorta_m, branch_m, branch, peak_extra_ms: peak, notch_extra_ms: notch }
}

/// One subject's values in the layout's column order (see [`header`]); `None` is an empty cell.
fn subject_values(draws: &mut Draws, accepted: bool) -> Vec<Option<f64>> {
    let hr = 55.0 + 45.0 * draws.uniform();
    let apwv = (8.0 + 1.5 * draws.normal()).clamp(4.5, 14.0);
    let size = 1.0 + 0.05 * draws.normal();
    let carotid_pwv = 0.6 * apwv + 2.0 + 0.5 * draws.normal();
    let arm_pwv = 8.5 + 0.3 * (apwv - 8.0) + 0.8 * draws.normal();
    let leg_pwv = 9.5 + 0.4 * (apwv - 8.0) + 0.8 * draws.normal();
    let sv = (75.0 - 0.25 * (hr - 75.0) + 12.0 * draws.normal()).clamp(35.0, 130.0);
    let dbp = 72.0 + 2.5 * (apwv - 8.0) + 0.15 * (hr - 75.0) + 7.0 * draws.normal();
    let pulse_pressure = (42.0 + 4.0 * (apwv - 8.0) + 0.3 * (sv - 75.0) + 7.0 * draws.normal()).max(15.0);
    let pep_ms = 95.0 - 0.4 * (hr - 75.0) - 0.2 * (sv - 75.0) + 6.0 * draws.normal();
    // The shared part of the wave shape: rise time and ejection (notch) time of this beat.
    let rise_ms = 60.0 - 0.3 * hr + 3.0 * draws.normal();
    let ejection_ms = 320.0 - 1.6 * hr + 6.0 * draws.normal();
    let lacks_notch = !accepted && draws.uniform() < 0.2;

    let mut fiducials = Vec::new();
    for path in &PATHS {
        let branch_pwv = match path.branch {
            Branch::Carotid => carotid_pwv,
            Branch::Arm => arm_pwv + 0.2 * draws.normal(),
            Branch::Leg => leg_pwv + 0.2 * draws.normal(),
        };
        let aorta_m = size * path.aorta_m * (1.0 + 0.03 * draws.normal());
        let branch_m = size * path.branch_m * (1.0 + 0.03 * draws.normal());
        let foot = 1000.0 * (aorta_m / apwv + branch_m / branch_pwv) + 1.5 * draws.normal();
        let peak = foot + rise_ms + path.peak_extra_ms + 3.0 * draws.normal();
        let steepest = foot + 15.0 + 0.02 * apwv * apwv + 2.0 * draws.normal();
        let notch = foot + ejection_ms + path.notch_extra_ms + 5.0 * draws.normal();
        fiducials.push((path.site, [foot, peak, steepest, notch]));
    }
    let at = |site: &str| fiducials.iter().find(|(s, _)| *s == site).expect("a path per site").1;

    let mut values: Vec<Option<f64>> = vec![Some(hr), Some(apwv), Some(dbp), Some(dbp + pulse_pressure), Some(sv)];
    let notch_or_empty = |k: usize, value: f64| (k != 3 || !lacks_notch).then_some(value);
    for (_, ptt) in &fiducials {
        values.extend(ptt.iter().enumerate().map(|(k, &t)| notch_or_empty(k, t)));
        values.extend(ptt.iter().enumerate().map(|(k, &t)| notch_or_empty(k, t + pep_ms)));
    }
    for pair in &ppg_sensors::PAIRS {
        let (a, b) = (at(pair.first), at(pair.second));
        values.extend((0..4).map(|k| notch_or_empty(k, b[k] - a[k])));
    }
    values
}

/// The header: identity, HR and targets, then the 60 timing columns in the export's order.
fn header() -> Vec<String> {
    let mut names: Vec<String> =
        ["subject", "split", "accepted", "hr_bpm", "apwv_m_s", "dbp_mmhg", "sbp_mmhg", "sv_ml"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    // The sensors of PATHS are in ppg_sensors::SENSORS's order.
    names.extend(ppg_sensors::timing_columns());
    names
}

/// The dataset as CSV text: train rows, then test rows; in each split exactly `accepted` of the
/// `simulated` rows are accepted, at random positions (selection sampling).
pub fn dataset_csv(seed: u64) -> String {
    let mut draws = Draws::new(seed);
    let mut out = header().join(",");
    out.push('\n');
    let mut subject = 0usize;
    for (split, simulated, accepted) in
        [("train", TRAIN_SIMULATED, TRAIN_ACCEPTED), ("test", TEST_SIMULATED, TEST_ACCEPTED)]
    {
        let mut still_to_accept = accepted;
        for row in 0..simulated {
            let is_accepted = draws.uniform() * ((simulated - row) as f64) < still_to_accept as f64;
            still_to_accept -= usize::from(is_accepted);
            let values = subject_values(&mut draws, is_accepted);
            out.push_str(&format!("S{subject:05},{split},{is_accepted}"));
            for value in values {
                out.push(',');
                if let Some(value) = value {
                    out.push_str(&format!("{value:.4}"));
                }
            }
            out.push('\n');
            subject += 1;
        }
    }
    out
}
