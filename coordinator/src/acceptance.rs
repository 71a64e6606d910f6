//! The acceptance statistics of a study's database against the paper's: how many subjects each
//! filter rejected, with 95 % Wilson intervals, and what the brachial criteria would have
//! rejected had the probe sat at each recorded position. `coordinator calibrate` reports these
//! after each evaluation; the paper's figures are those of its text for its 9986 training
//! subjects (section 3, "Generation of the virtual database").

use std::collections::BTreeMap;

use protocol::farm::Acceptance;
use serde::{Deserialize, Serialize};
use sqlx::Row;

use crate::queue::{QueueError, Store};

/// The paper's training subjects.
pub const PAPER_SUBJECTS: u64 = 9986;

/// One line of the report: a count, and what the paper and the calibration issue ask of it.
#[derive(Clone, Copy, Debug)]
pub struct Criterion {
    /// The key in [`AcceptanceCounts::counts`].
    pub key: &'static str,
    pub label: &'static str,
    /// The paper's count among its 9986 training subjects, where its text states or implies one.
    pub paper: Option<u64>,
    /// The band (percent) a calibrated population must fall in.
    pub band_percent: (f64, f64),
}

/// The report's lines, in order: accepted, then each filter (a subject rejected by several
/// filters counts under each, as in the paper), then the two counts the population's history
/// matching (issue 29) adds: PP below 25 alone (the paper reports PP only as "too large") and the
/// subjects rejected although their R_f passes — 9986 − 5222 − 4543 = 221 in the paper, so that
/// in the paper PP, SBP and DBP failures almost always come with an abnormal R_f.
pub const CRITERIA: [Criterion; 7] = [
    Criterion { key: "accepted", label: "accepted", paper: Some(5222), band_percent: (47.0, 57.0) },
    Criterion { key: "reflection", label: "rejected: R_f beyond ±0.3", paper: Some(4543), band_percent: (40.0, 50.0) },
    Criterion {
        key: "pp",
        label: "rejected: brachial PP outside 25–100",
        paper: Some(1115),
        band_percent: (8.0, 14.0),
    },
    Criterion { key: "sbp", label: "rejected: brachial SBP ≥ 200", paper: Some(9), band_percent: (0.0, 1.0) },
    Criterion { key: "dbp", label: "rejected: brachial DBP ≤ 40", paper: Some(70), band_percent: (0.0, 2.0) },
    Criterion { key: "pp_below_25", label: "rejected: brachial PP below 25", paper: None, band_percent: (0.0, 1.0) },
    Criterion {
        key: "rejected_passing_reflection",
        label: "rejected although |R_f| ≤ 0.3",
        paper: Some(221),
        band_percent: (0.0, 4.0),
    },
];

/// The brachial criteria had the probe been at one position.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProbeCounts {
    pub position: f64,
    /// Subjects with PP above 100 or below 25 mmHg at either arm.
    pub pp: u64,
    pub pp_above_100: u64,
    pub pp_below_25: u64,
    pub sbp: u64,
    pub dbp: u64,
    /// Subjects the four filters would accept with the probe here.
    pub accepted: u64,
}

/// A database's acceptance statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AcceptanceCounts {
    /// Subjects with a result.
    pub subjects: u64,
    /// Jobs that failed permanently (no result: not in `subjects`).
    pub failed: u64,
    /// By [`Criterion::key`], and `pp_above_100`.
    pub counts: BTreeMap<String, u64>,
    /// One per recorded probe position (results of workers before 2026-12-17 have none).
    pub probes: Vec<ProbeCounts>,
    /// The workers' code versions that made the results.
    pub code_versions: Vec<String>,
}

/// The 95 % Wilson score interval of k successes in n, in percent.
pub fn wilson_percent(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 100.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.959_963_984_540_054);
    let p = k / n;
    let denominator = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denominator;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denominator;
    (100.0 * (centre - half).max(0.0), 100.0 * (centre + half).min(1.0))
}

#[derive(Deserialize)]
struct StoredVerdict {
    acceptance: Acceptance,
}

fn is_pp(criterion: &str) -> bool {
    // `brachial_pp_outside_25_100`: results of workers before PP high and low were separated.
    matches!(criterion, "brachial_pp_above_100" | "brachial_pp_below_25" | "brachial_pp_outside_25_100")
}

/// Counts of one subject's verdict, added to `counts`.
fn add_verdict(counts: &mut AcceptanceCounts, acceptance: &Acceptance) {
    let has = |pred: &dyn Fn(&str) -> bool| acceptance.reasons.iter().any(|r| pred(&r.criterion));
    let mut add = |key: &str, yes: bool| *counts.counts.entry(key.to_string()).or_default() += u64::from(yes);
    add("accepted", acceptance.accepted);
    add("reflection", has(&|c| c == "reflection_coefficient_above_0_3"));
    add("pp", has(&is_pp));
    add("pp_above_100", has(&|c| c == "brachial_pp_above_100"));
    add("pp_below_25", has(&|c| c == "brachial_pp_below_25"));
    add("sbp", has(&|c| c == "brachial_sbp_above_200"));
    add("dbp", has(&|c| c == "brachial_dbp_below_40"));
    let reflection_fails = has(&|c| c == "reflection_coefficient_above_0_3");
    add("rejected_passing_reflection", !acceptance.accepted && !reflection_fails);
    for probe in &acceptance.brachial_probes {
        let reasons = pulse::acceptance::brachial_rejections(probe);
        let criteria: Vec<&str> = reasons.iter().map(|r| r.criterion()).collect();
        let index = match counts.probes.iter().position(|p| p.position == probe.position) {
            Some(i) => i,
            None => {
                counts.probes.push(ProbeCounts { position: probe.position, ..ProbeCounts::default() });
                counts.probes.sort_by(|a, b| a.position.total_cmp(&b.position));
                counts.probes.iter().position(|p| p.position == probe.position).expect("just pushed")
            }
        };
        let p = &mut counts.probes[index];
        p.pp += u64::from(criteria.iter().any(|c| is_pp(c)));
        p.pp_above_100 += u64::from(criteria.contains(&"brachial_pp_above_100"));
        p.pp_below_25 += u64::from(criteria.contains(&"brachial_pp_below_25"));
        p.sbp += u64::from(criteria.contains(&"brachial_sbp_above_200"));
        p.dbp += u64::from(criteria.contains(&"brachial_dbp_below_40"));
        p.accepted += u64::from(criteria.is_empty() && !reflection_fails);
    }
}

/// The acceptance statistics of every result in the database.
pub async fn acceptance_counts(store: &Store) -> Result<AcceptanceCounts, QueueError> {
    let mut counts = AcceptanceCounts::default();
    for key in CRITERIA.iter().map(|c| c.key).chain(["pp_above_100"]) {
        counts.counts.insert(key.to_string(), 0);
    }
    let rows = sqlx::query("SELECT job_id, result_json FROM results ORDER BY job_id").fetch_all(&store.reader).await?;
    for row in rows {
        let job: i64 = row.try_get("job_id")?;
        let text: String = row.try_get("result_json")?;
        let verdict: StoredVerdict = serde_json::from_str(&text).map_err(|e| {
            QueueError::Study(format!("the result of job {job} has no readable acceptance verdict: {e}"))
        })?;
        counts.subjects += 1;
        add_verdict(&mut counts, &verdict.acceptance);
    }
    counts.code_versions = sqlx::query_scalar("SELECT DISTINCT code_version FROM results ORDER BY code_version")
        .fetch_all(&store.reader)
        .await?;
    counts.failed = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE kind = 'simulate' AND failed_permanently = 1")
        .fetch_one(&store.reader)
        .await
        .map(|n: i64| n as u64)?;
    Ok(counts)
}

impl AcceptanceCounts {
    pub fn count(&self, key: &str) -> u64 {
        self.counts.get(key).copied().unwrap_or(0)
    }

    /// Whether every line lies in its band.
    pub fn within_bands(&self) -> bool {
        CRITERIA.iter().all(|c| {
            let percent = 100.0 * self.count(c.key) as f64 / self.subjects.max(1) as f64;
            (c.band_percent.0..=c.band_percent.1).contains(&percent)
        })
    }

    /// The report as a Markdown table: ours with its interval, the paper's, the band.
    pub fn to_markdown(&self) -> String {
        let n = self.subjects;
        let mut text = format!(
            "{n} subjects with a result ({} failed permanently)\n\n| | ours | 95 % CI | paper ({PAPER_SUBJECTS}) | band |\n|---|---|---|---|---|\n",
            self.failed
        );
        for c in CRITERIA {
            let k = self.count(c.key);
            let (lo, hi) = wilson_percent(k, n);
            let ours = 100.0 * k as f64 / n.max(1) as f64;
            let paper = match c.paper {
                Some(count) => format!("{count} ({:.2} %)", 100.0 * count as f64 / PAPER_SUBJECTS as f64),
                None => "not stated".to_string(),
            };
            text.push_str(&format!(
                "| {} | {k} ({ours:.1} %) | {lo:.1}–{hi:.1} % | {paper} | {}–{} % |\n",
                c.label, c.band_percent.0, c.band_percent.1
            ));
        }
        if self.count("pp_above_100") + self.count("pp_below_25") > 0 {
            text.push_str(&format!(
                "\nPP above 100: {}, below 25: {}.\n",
                self.count("pp_above_100"),
                self.count("pp_below_25")
            ));
        }
        if !self.probes.is_empty() {
            text.push_str(
                "\n| brachial probe | PP out | PP > 100 | PP < 25 | SBP ≥ 200 | DBP ≤ 40 | accepted |\n|---|---|---|---|---|---|---|\n",
            );
            for p in &self.probes {
                let percent = |k: u64| 100.0 * k as f64 / n.max(1) as f64;
                text.push_str(&format!(
                    "| {:.2} L | {} ({:.1} %) | {} | {} | {} | {} | {} ({:.1} %) |\n",
                    p.position,
                    p.pp,
                    percent(p.pp),
                    p.pp_above_100,
                    p.pp_below_25,
                    p.sbp,
                    p.dbp,
                    p.accepted,
                    percent(p.accepted)
                ));
            }
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::farm::{AcceptanceReason, BrachialProbe};

    #[test]
    fn wilson_intervals_match_known_values() {
        // 52.3 % of 9986 (the paper's acceptance): ± 0.98 points.
        let (lo, hi) = wilson_percent(5222, 9986);
        assert!((lo - 51.31).abs() < 0.01 && (hi - 53.27).abs() < 0.01, "{lo} {hi}");
        // 0 of 200: [0, 1.88 %].
        let (lo, hi) = wilson_percent(0, 200);
        assert!(lo.abs() < 1e-9 && (hi - 1.884).abs() < 0.001, "{lo} {hi}");
        assert_eq!(wilson_percent(0, 0), (0.0, 100.0));
    }

    #[test]
    fn a_verdict_counts_once_per_criterion_and_each_probe_is_judged_again() {
        let reason = |c: &str| AcceptanceReason { criterion: c.into(), detail: String::new() };
        let probe = |position, sbp: f64| BrachialProbe {
            position,
            left_sbp_mmhg: sbp,
            left_dbp_mmhg: 70.0,
            right_sbp_mmhg: sbp - 1.0,
            right_dbp_mmhg: 70.0,
        };
        let mut counts = AcceptanceCounts::default();
        // PP 105 at 0.5 L on both arms, 95 at 0.25 L, 115 at 0.75 L; R_f fine.
        add_verdict(
            &mut counts,
            &Acceptance {
                accepted: false,
                reasons: vec![reason("brachial_pp_above_100"), reason("brachial_pp_above_100")],
                reflection_coefficient: Some(0.1),
                brachial_probes: vec![probe(0.5, 176.0), probe(0.25, 165.0), probe(0.75, 185.0)],
            },
        );
        // An old result: one PP criterion for both directions, R_f fails, no probes.
        add_verdict(
            &mut counts,
            &Acceptance {
                accepted: false,
                reasons: vec![reason("brachial_pp_outside_25_100"), reason("reflection_coefficient_above_0_3")],
                reflection_coefficient: Some(0.4),
                brachial_probes: vec![],
            },
        );
        assert_eq!((counts.count("pp"), counts.count("pp_above_100"), counts.count("reflection")), (2, 1, 1));
        assert_eq!(counts.count("accepted"), 0);
        // The first is rejected although its R_f passes; the second fails R_f.
        assert_eq!(counts.count("rejected_passing_reflection"), 1);
        let positions: Vec<f64> = counts.probes.iter().map(|p| p.position).collect();
        assert_eq!(positions, [0.25, 0.5, 0.75]);
        let at = |x: f64| counts.probes.iter().find(|p| p.position == x).unwrap();
        assert_eq!((at(0.25).pp, at(0.25).accepted), (0, 1));
        assert_eq!((at(0.5).pp, at(0.5).pp_above_100, at(0.5).accepted), (1, 1, 0));
        assert_eq!(at(0.75).pp, 1);
    }
}
