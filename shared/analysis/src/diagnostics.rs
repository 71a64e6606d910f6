//! Diagnostics of the database that are not regressions. The peak fiducial: the paper's "peak" is
//! the beat's maximum, and many PPGs have two near-equal maxima (an early systolic and a late
//! one; docs/model.md), so PTT_p is bimodal across subjects. [`peak_fiducial`] splits each
//! site's accepted subjects into an early-peak and a late-peak group by the time from the foot to
//! the peak (the split that minimises the within-group sum of squares: two-means in one
//! dimension, exact) and gives r(PTT_p, aortic β) within each group and over all, beside
//! r(PTT_ff, β): whether the peak carries stiffness information once the mode is known.
//! [`notch_pulse_length`]: r(PTT_DAT, 60/HR) at each site, a population statistic the paper
//! states (0.96–0.98).

use learn::pearson;

use crate::grid::{paper_setups, Input, Setup};
use crate::Dataset;

/// The sampled aortic stiffening β of the export's parameter columns.
pub const AORTIC_STIFFENING_COLUMN: &str = "aortic_stiffening";

/// One group of subjects of a site.
#[derive(Clone, Debug, PartialEq)]
pub struct PeakGroup {
    /// `early`, `late` or `all`.
    pub name: &'static str,
    pub subjects: usize,
    /// The range of the foot-to-peak time (ms) within the group.
    pub foot_to_peak_ms: (f64, f64),
    pub mean_ptt_p_ms: f64,
    /// r(PTT_p, β); `None` with fewer than three subjects or no spread.
    pub r_peak_beta: Option<f64>,
    /// r(PTT_ff, β), for comparison.
    pub r_foot_beta: Option<f64>,
}

/// The peak diagnostic of one PTT site.
#[derive(Clone, Debug, PartialEq)]
pub struct PeakDiagnostic {
    pub site: &'static str,
    /// The foot-to-peak time (ms) that separates the groups: the midpoint of the gap.
    pub split_ms: f64,
    /// early, late, all.
    pub groups: Vec<PeakGroup>,
}

/// The index that splits sorted `values` into `[..k]` and `[k..]` with the least within-group
/// sum of squares (both groups non-empty); `None` for fewer than two values.
fn two_means_split(sorted: &[f64]) -> Option<usize> {
    let n = sorted.len();
    if n < 2 {
        return None;
    }
    let total: f64 = sorted.iter().sum();
    let mut left = 0.0;
    let mut best: Option<(usize, f64)> = None;
    for k in 1..n {
        left += sorted[k - 1];
        let right = total - left;
        // Within SS = Σx² − (Σ_left)²/k − (Σ_right)²/(n − k); Σx² is common, so maximise the rest.
        let score = left * left / k as f64 + right * right / (n - k) as f64;
        if best.is_none_or(|(_, s)| score > s) {
            best = Some((k, score));
        }
    }
    best.map(|(k, _)| k)
}

fn correlation(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() < 3 {
        return None;
    }
    pearson(x, y).ok().filter(|r| r.is_finite())
}

fn group(name: &'static str, rows: &[(f64, f64, f64, f64)]) -> PeakGroup {
    let d: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let p: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let ff: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let beta: Vec<f64> = rows.iter().map(|r| r.3).collect();
    PeakGroup {
        name,
        subjects: rows.len(),
        foot_to_peak_ms: (
            d.iter().copied().fold(f64::INFINITY, f64::min),
            d.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
        mean_ptt_p_ms: p.iter().sum::<f64>() / p.len().max(1) as f64,
        r_peak_beta: correlation(&p, &beta),
        r_foot_beta: correlation(&ff, &beta),
    }
}

/// The diagnostic at each PTT site of the paper's setups, over the accepted subjects of both
/// splits that have the foot, the peak and β; `None` when the dataset has no β column.
pub fn peak_fiducial(dataset: &Dataset) -> Option<Vec<PeakDiagnostic>> {
    let beta = dataset.column(AORTIC_STIFFENING_COLUMN)?;
    let mut out = Vec::new();
    for site in paper_transit_sites() {
        let setup = Setup::TransitTime { site };
        let (Some(peak), Some(foot)) =
            (dataset.column(&setup.column(Input::Peak)), dataset.column(&setup.column(Input::Foot)))
        else {
            continue;
        };
        let mut rows: Vec<(f64, f64, f64, f64)> = (0..dataset.rows())
            .filter(|&row| dataset.accepted(row))
            .filter_map(|row| Some((peak[row]? - foot[row]?, peak[row]?, foot[row]?, beta[row]?)))
            .collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(k) = two_means_split(&rows.iter().map(|r| r.0).collect::<Vec<_>>()) else { continue };
        out.push(PeakDiagnostic {
            site,
            split_ms: 0.5 * (rows[k - 1].0 + rows[k].0),
            groups: vec![group("early", &rows[..k]), group("late", &rows[k..]), group("all", &rows)],
        });
    }
    Some(out)
}

/// The diagnostic as CSV: `site,group,subjects,foot_to_peak_min_ms,foot_to_peak_max_ms,
/// mean_ptt_p_ms,r_ptt_p_beta,r_ptt_ff_beta,split_ms`.
pub fn peak_fiducial_csv(diagnostics: &[PeakDiagnostic]) -> String {
    let cell = |r: Option<f64>| r.map_or(String::new(), |r| format!("{r:.4}"));
    let mut text = String::from(
        "site,group,subjects,foot_to_peak_min_ms,foot_to_peak_max_ms,mean_ptt_p_ms,r_ptt_p_beta,r_ptt_ff_beta,split_ms\n",
    );
    for d in diagnostics {
        for g in &d.groups {
            text.push_str(&format!(
                "{},{},{},{:.2},{:.2},{:.2},{},{},{:.2}\n",
                d.site,
                g.name,
                g.subjects,
                g.foot_to_peak_ms.0,
                g.foot_to_peak_ms.1,
                g.mean_ptt_p_ms,
                cell(g.r_peak_beta),
                cell(g.r_foot_beta),
                d.split_ms
            ));
        }
    }
    text
}

/// r(PTT_DAT, pulse length 60/HR) at one site, over the accepted training subjects (the paper's
/// "Extraction of aPWV, DBP, SBP and SV": r = 0.96–0.98, the reason DAT and HR predict alike).
#[derive(Clone, Debug, PartialEq)]
pub struct NotchPulseLength {
    pub site: &'static str,
    pub subjects: usize,
    /// `None` with fewer than three subjects or no spread.
    pub r: Option<f64>,
}

/// The PTT sites of the paper's setups (LCA, RCA, LRad, RFem), in its order.
fn paper_transit_sites() -> Vec<&'static str> {
    paper_setups()
        .into_iter()
        .filter_map(|setup| match setup {
            Setup::TransitTime { site } => Some(site),
            _ => None,
        })
        .collect()
}

/// The notch diagnostic at each PTT site of the paper's setups where some accepted training
/// subject has the notch and HR.
pub fn notch_pulse_length(dataset: &Dataset) -> Vec<NotchPulseLength> {
    paper_transit_sites()
        .into_iter()
        .filter_map(|site| {
            let setup = Setup::TransitTime { site };
            let (notch, hr) = (
                dataset.column(&setup.column(Input::DicroticNotch))?,
                dataset.column(&setup.column(Input::HeartRate))?,
            );
            let (dat, length): (Vec<f64>, Vec<f64>) = (0..dataset.rows())
                .filter(|&row| dataset.accepted(row) && dataset.split(row) == crate::Split::Train)
                .filter_map(|row| Some((notch[row]?, 60.0 / hr[row].filter(|h| *h > 0.0)?)))
                .unzip();
            (!dat.is_empty()).then(|| NotchPulseLength { site, subjects: dat.len(), r: correlation(&dat, &length) })
        })
        .collect()
}

/// `site,subjects,r_ptt_dat_pulse_length`.
pub fn notch_pulse_length_csv(rows: &[NotchPulseLength]) -> String {
    let lines = rows.iter().map(|row| {
        [row.site.to_string(), row.subjects.to_string(), row.r.map_or(String::new(), |r| format!("{r:.4}"))]
    });
    crate::csv_text::to_string(["site", "subjects", "r_ptt_dat_pulse_length"], lines)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Split, SubjectRecord};
    use std::collections::BTreeMap;

    #[test]
    fn the_notch_follows_the_pulse_length_over_accepted_training_subjects() {
        let mut records = Vec::new();
        for i in 0..30 {
            let hr = 50.0 + 3.0 * i as f64;
            // DAT = 0.3 · T + a small wobble: r close to 1 but not exactly.
            let dat = 0.3 * 60_000.0 / hr + if i % 2 == 0 { 2.0 } else { -2.0 };
            let values = BTreeMap::from([("hr_bpm".to_string(), hr), ("LCA_ptt_dat_ms".to_string(), dat)]);
            records.push(SubjectRecord { subject: i.to_string(), split: Split::Train, accepted: true, values });
        }
        // Neither a rejected nor a test subject counts.
        for (split, accepted) in [(Split::Train, false), (Split::Test, true)] {
            let values = BTreeMap::from([("hr_bpm".to_string(), 60.0), ("LCA_ptt_dat_ms".to_string(), 900.0)]);
            records.push(SubjectRecord { subject: format!("{split:?}{accepted}"), split, accepted, values });
        }
        let rows = notch_pulse_length(&Dataset::from_records(&records).unwrap());
        assert_eq!(rows.len(), 1, "only LCA has values");
        assert_eq!((rows[0].site, rows[0].subjects), ("LCA", 30));
        let r = rows[0].r.unwrap();
        assert!(r > 0.99 && r < 1.0, "{r}");
        assert_eq!(notch_pulse_length_csv(&rows), format!("site,subjects,r_ptt_dat_pulse_length\nLCA,30,{r:.4}\n"));
    }

    #[test]
    fn two_means_finds_the_gap() {
        assert_eq!(two_means_split(&[1.0, 1.1, 1.2, 5.0, 5.2]), Some(3));
        assert_eq!(two_means_split(&[1.0, 2.0]), Some(1));
        assert_eq!(two_means_split(&[1.0]), None);
    }

    #[test]
    fn a_bimodal_peak_is_split_and_each_mode_correlates_within_itself() {
        // Early peaks 60–70 ms after the foot, late ones 180–190 ms; within each, PTT_p falls
        // with β exactly; across modes the jump hides it.
        let mut records = Vec::new();
        for i in 0..40 {
            let beta = 1.0 + 1.5 * (i as f64) / 39.0;
            let late = i % 2 == 0;
            let foot = 40.0 - 5.0 * beta;
            let rise = if late { 190.0 } else { 70.0 } - 6.0 * beta;
            let values = BTreeMap::from([
                ("LCA_ptt_ff_ms".to_string(), foot),
                ("LCA_ptt_p_ms".to_string(), foot + rise),
                ("aortic_stiffening".to_string(), beta),
            ]);
            records.push(SubjectRecord { subject: i.to_string(), split: Split::Train, accepted: true, values });
        }
        // A rejected subject does not count.
        records.push(SubjectRecord {
            subject: "x".into(),
            split: Split::Test,
            accepted: false,
            values: BTreeMap::from([
                ("LCA_ptt_ff_ms".to_string(), 0.0),
                ("LCA_ptt_p_ms".to_string(), 500.0),
                ("aortic_stiffening".to_string(), 1.0),
            ]),
        });
        let dataset = Dataset::from_records(&records).unwrap();
        let diagnostics = peak_fiducial(&dataset).unwrap();
        assert_eq!(diagnostics.len(), 1, "only LCA has the columns");
        let d = &diagnostics[0];
        assert_eq!((d.site, d.groups[0].subjects, d.groups[1].subjects, d.groups[2].subjects), ("LCA", 20, 20, 40));
        assert!(d.split_ms > 70.0 && d.split_ms < 180.0, "{}", d.split_ms);
        for g in &d.groups[..2] {
            assert!((g.r_peak_beta.unwrap() + 1.0).abs() < 1e-9, "{g:?}");
        }
        assert!(d.groups[2].r_peak_beta.unwrap() > -0.5, "{:?}", d.groups[2]);
        let csv = peak_fiducial_csv(&diagnostics);
        assert_eq!(csv.lines().count(), 4);
        assert!(csv.lines().nth(1).unwrap().starts_with("LCA,early,20,"));
        // Without β there is nothing to say.
        let no_beta: Vec<SubjectRecord> = records
            .iter()
            .map(|r| {
                let mut r = r.clone();
                r.values.remove("aortic_stiffening");
                r
            })
            .collect();
        assert!(peak_fiducial(&Dataset::from_records(&no_beta).unwrap()).is_none());
    }
}
