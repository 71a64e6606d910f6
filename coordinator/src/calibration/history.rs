//! The history match over one or more waves of a design: every evaluated point's outputs, an
//! emulator per output with its leave-one-out check, the largest implausibility over a cloud of
//! points of the knobs' cube, the non-implausible region's share, its maps, the least implausible
//! point, and the next wave's points inside the region.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use history_matching::{
    fit_emulator, implausibility, leave_one_out, maximin_subset, pair_maps, sample_cube, Dimension, LeaveOneOut,
    PairMap, NON_IMPLAUSIBLE,
};
use protocol::design_file::DesignFile;
use serde_json::{json, Value};

use super::design::{dimensions, read_design_csv};
use super::targets::{outputs, Output};
use crate::acceptance::AcceptanceCounts;

/// One point of a design and what its evaluation found.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The design (wave) it belongs to, and its number there.
    pub wave: String,
    pub point: usize,
    pub folder: PathBuf,
    pub values: Vec<f64>,
    pub unit: Vec<f64>,
    /// None: the population was not run (its baseline did not run).
    pub counts: Option<AcceptanceCounts>,
    /// The baseline's summary; None: it did not run (`failure` says why).
    pub baseline: Option<BTreeMap<String, f64>>,
    pub failure: Option<String>,
}

/// A design's folder: its design file (as `coordinator calibrate --design` copied it), its points
/// and the evaluations that have finished (a point still running is left out and counted).
pub fn read_wave(folder: &Path) -> Result<(DesignFile, Vec<Evaluation>, usize), String> {
    let design_path = folder.join("design.toml");
    let text = std::fs::read_to_string(&design_path).map_err(|e| format!("{}: {e}", design_path.display()))?;
    let design = DesignFile::from_toml(&text).map_err(|e| format!("{}: {e}", design_path.display()))?;
    let dims = dimensions(&design);
    let csv_path = folder.join("design.csv");
    let csv = std::fs::read_to_string(&csv_path).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let mut evaluations = Vec::new();
    let mut pending = 0;
    for (point, evaluation, values) in
        read_design_csv(&csv, dims.len()).map_err(|e| format!("{}: {e}", csv_path.display()))?
    {
        let report = folder.join(&evaluation).join("acceptance.json");
        let text = match std::fs::read_to_string(&report) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                pending += 1;
                continue;
            }
            Err(e) => return Err(format!("{}: {e}", report.display())),
        };
        let value: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", report.display()))?;
        let counts = match value.get("counts") {
            Some(Value::Null) | None => None,
            Some(c) => {
                Some(serde_json::from_value(c.clone()).map_err(|e| format!("{}: counts: {e}", report.display()))?)
            }
        };
        let baseline: Option<BTreeMap<String, f64>> = value
            .pointer("/baseline/summary")
            .map(|s| serde_json::from_value(s.clone()))
            .transpose()
            .map_err(|e| format!("{}: baseline.summary: {e}", report.display()))?;
        let failure = value.pointer("/baseline/error").and_then(Value::as_str).map(String::from);
        let unit = values.iter().zip(&dims).map(|(v, d)| d.unit(*v)).collect();
        evaluations.push(Evaluation {
            wave: design.name.clone(),
            point,
            folder: folder.join(&evaluation),
            values,
            unit,
            counts,
            baseline,
            failure,
        });
    }
    Ok((design, evaluations, pending))
}

/// One output's emulator check.
#[derive(Clone, Debug)]
pub struct EmulatorCheck {
    pub output: Output,
    pub points: usize,
    pub length_scales: Vec<f64>,
    pub leave_one_out: Vec<LeaveOneOut>,
}

impl EmulatorCheck {
    /// The share of standardised leave-one-out errors within ±`bound`.
    pub fn share_within(&self, bound: f64) -> f64 {
        let n = self.leave_one_out.len().max(1) as f64;
        self.leave_one_out.iter().filter(|c| c.standardised_error().abs() <= bound).count() as f64 / n
    }

    pub fn rms_error(&self) -> f64 {
        let n = self.leave_one_out.len().max(1) as f64;
        (self.leave_one_out.iter().map(|c| (c.observed - c.mean).powi(2)).sum::<f64>() / n).sqrt()
    }
}

/// What the emulators say of one point of the cube.
#[derive(Clone, Debug)]
pub struct PointVerdict {
    pub unit: Vec<f64>,
    pub values: Vec<f64>,
    pub largest: f64,
    /// Per emulated output: (name, mean, sd, implausibility).
    pub outputs: Vec<(String, f64, f64, f64)>,
}

/// The history match.
#[derive(Clone, Debug)]
pub struct HistoryMatch {
    pub dimensions: Vec<(String, Dimension)>,
    pub evaluations: usize,
    pub failed_baselines: Vec<(String, usize, String)>,
    pub subjects: u64,
    pub emulators: Vec<EmulatorCheck>,
    /// Outputs with too few values to emulate (name, why).
    pub not_emulated: Vec<(String, String)>,
    pub samples: usize,
    /// The share of the cube with largest implausibility ≤ 3.
    pub share: f64,
    /// Per output: the share of the cube where it alone is non-implausible.
    pub output_shares: Vec<(String, f64)>,
    /// The share of the cube where both of two outputs are non-implausible, for every pair.
    pub pair_shares: Vec<(String, String, f64)>,
    pub best: PointVerdict,
    pub maps: Vec<PairMap>,
    /// The next wave's points (unit cube), inside the region when it is not empty.
    pub next_wave: Vec<Vec<f64>>,
    pub next_wave_from_region: bool,
    /// The outputs left out by request.
    pub left_out: Vec<String>,
    /// Each evaluated point's largest implausibility from its own (observed) outputs.
    pub observed: Vec<(String, usize, f64, String)>,
}

/// The history match over these evaluations of one design's dimensions, with every output of
/// [`outputs`] but those named in `left_out` (an output found out of reach of every knob, matched
/// without it to see what the others allow; an unknown name is refused).
pub fn history_match(
    dims: &[(String, Dimension)],
    evaluations: &[Evaluation],
    samples: usize,
    seed: u64,
    wave_points: usize,
    left_out: &[String],
) -> Result<HistoryMatch, String> {
    let every_output = outputs();
    if let Some(unknown) = left_out.iter().find(|name| !every_output.iter().any(|o| &o.name == *name)) {
        return Err(format!(
            "--leave-out {unknown}: no such output (known: {})",
            every_output.iter().map(|o| o.name.as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    let all_outputs: Vec<Output> = every_output.into_iter().filter(|o| !left_out.contains(&o.name)).collect();
    let subjects = {
        let mut n: Vec<u64> = evaluations.iter().filter_map(|e| e.counts.as_ref().map(|c| c.subjects)).collect();
        n.sort();
        n.get(n.len() / 2).copied().unwrap_or(0)
    };
    let empty = BTreeMap::new();
    let mut emulators = Vec::new();
    let mut fitted = Vec::new();
    let mut not_emulated = Vec::new();
    for output in &all_outputs {
        let rows: Vec<(Vec<f64>, f64)> = evaluations
            .iter()
            .filter_map(|e| {
                Some((e.unit.clone(), output.value(e.counts.as_ref(), e.baseline.as_ref().unwrap_or(&empty))?))
            })
            .collect();
        let (x, y): (Vec<Vec<f64>>, Vec<f64>) = rows.into_iter().unzip();
        let emulator = match fit_emulator(&output.name, &x, &y) {
            Ok(emulator) => emulator,
            Err(e) => {
                not_emulated.push((output.name.clone(), e.to_string()));
                continue;
            }
        };
        let checks = leave_one_out(&emulator, &x, &y).map_err(|e| e.to_string())?;
        emulators.push(EmulatorCheck {
            output: output.clone(),
            points: x.len(),
            length_scales: emulator.length_scales().to_vec(),
            leave_one_out: checks,
        });
        fitted.push((output.clone(), emulator));
    }
    if fitted.is_empty() {
        return Err(format!(
            "no output could be emulated: {}",
            not_emulated.iter().map(|(_, w)| w.as_str()).collect::<Vec<_>>().join("; ")
        ));
    }
    let cloud = sample_cube(samples, dims.len(), seed);
    let mut largest = vec![0.0f64; cloud.len()];
    let mut per_output: Vec<Vec<f64>> = Vec::new();
    let mut predictions: Vec<Vec<(f64, f64)>> = Vec::new();
    for (output, emulator) in &fitted {
        let predicted = emulator.predict(&cloud).map_err(|e| e.to_string())?;
        let target = output.target(subjects);
        let values: Vec<f64> = predicted.iter().map(|&(mean, sd)| implausibility(&target, mean, sd)).collect();
        for (l, v) in largest.iter_mut().zip(&values) {
            *l = l.max(*v);
        }
        per_output.push(values);
        predictions.push(predicted);
    }
    let share_where =
        |pred: &dyn Fn(usize) -> bool| (0..cloud.len()).filter(|&i| pred(i)).count() as f64 / cloud.len() as f64;
    let share = share_where(&|i| largest[i] <= NON_IMPLAUSIBLE);
    let output_shares = fitted
        .iter()
        .enumerate()
        .map(|(k, (o, _))| (o.name.clone(), share_where(&|i| per_output[k][i] <= NON_IMPLAUSIBLE)))
        .collect();
    let mut pair_shares = Vec::new();
    for a in 0..fitted.len() {
        for b in a + 1..fitted.len() {
            let s = share_where(&|i| per_output[a][i] <= NON_IMPLAUSIBLE && per_output[b][i] <= NON_IMPLAUSIBLE);
            pair_shares.push((fitted[a].0.name.clone(), fitted[b].0.name.clone(), s));
        }
    }
    let best_index = (0..cloud.len()).min_by(|&a, &b| largest[a].total_cmp(&largest[b])).unwrap_or(0);
    let values_of = |unit: &[f64]| unit.iter().zip(dims).map(|(u, (_, d))| d.value(*u)).collect::<Vec<f64>>();
    let best = PointVerdict {
        unit: cloud[best_index].clone(),
        values: values_of(&cloud[best_index]),
        largest: largest[best_index],
        outputs: fitted
            .iter()
            .enumerate()
            .map(|(k, (o, _))| {
                (o.name.clone(), predictions[k][best_index].0, predictions[k][best_index].1, per_output[k][best_index])
            })
            .collect(),
    };
    let maps = pair_maps(&cloud, &largest, 20);
    let mut candidates: Vec<usize> = (0..cloud.len()).filter(|&i| largest[i] <= NON_IMPLAUSIBLE).collect();
    let next_wave_from_region = !candidates.is_empty();
    if !next_wave_from_region {
        // No point is non-implausible: refine where the emulators come closest, the least
        // implausible half per cent of the cloud.
        let mut order: Vec<usize> = (0..cloud.len()).collect();
        order.sort_by(|&a, &b| largest[a].total_cmp(&largest[b]));
        candidates = order[..(cloud.len() / 200).max(1)].to_vec();
    }
    let candidate_points: Vec<Vec<f64>> = candidates.iter().map(|&i| cloud[i].clone()).collect();
    let existing: Vec<Vec<f64>> = evaluations.iter().map(|e| e.unit.clone()).collect();
    let next_wave = maximin_subset(&candidate_points, &existing, wave_points)
        .into_iter()
        .map(|i| candidate_points[i].clone())
        .collect();
    let observed = evaluations
        .iter()
        .map(|e| {
            let mut worst = (0.0f64, String::new());
            for output in &all_outputs {
                let Some(value) = output.value(e.counts.as_ref(), e.baseline.as_ref().unwrap_or(&empty)) else {
                    continue;
                };
                let i = implausibility(&output.target(subjects), value, 0.0);
                if i > worst.0 {
                    worst = (i, output.name.clone());
                }
            }
            if e.baseline.is_none() {
                worst = (f64::INFINITY, "the baseline did not run".to_string());
            }
            (e.wave.clone(), e.point, worst.0, worst.1)
        })
        .collect();
    Ok(HistoryMatch {
        dimensions: dims.to_vec(),
        evaluations: evaluations.len(),
        failed_baselines: evaluations
            .iter()
            .filter_map(|e| Some((e.wave.clone(), e.point, e.failure.clone()?)))
            .collect(),
        subjects,
        emulators,
        not_emulated,
        samples: cloud.len(),
        share,
        output_shares,
        pair_shares,
        best,
        maps,
        next_wave,
        next_wave_from_region,
        left_out: left_out.to_vec(),
        observed,
    })
}

fn number(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        }
    } else if v.abs() >= 1000.0 || (v != 0.0 && v.abs() < 0.01) {
        format!("{v:.3e}")
    } else {
        format!("{v:.3}")
    }
}

impl HistoryMatch {
    /// emulators.md: each output's emulator and its leave-one-out check.
    pub fn emulators_markdown(&self) -> String {
        let mut text = format!(
            "# Emulators and their leave-one-out checks\n\n{} evaluated points; one Gaussian process per output (Matérn 3/2 ARD, linear basis) over the knobs' unit cube. Leave-one-out: each point predicted by the others with the same hyperparameters; the standardised error (observed − predicted)/sd should lie within ±2 for about 95 % of the points and within ±3 for nearly all.\n\n| output | band | points | LOO RMSE | within ±2 | within ±3 | largest \\|e\\| | length scales ({}) |\n|---|---|---|---|---|---|---|---|\n",
            self.evaluations,
            self.dimensions.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ")
        );
        for e in &self.emulators {
            let largest = e.leave_one_out.iter().map(|c| c.standardised_error().abs()).fold(0.0, f64::max);
            text.push_str(&format!(
                "| {} | {} … {} | {} | {} | {:.0} % | {:.0} % | {:.2} | {} |\n",
                e.output.name,
                number(e.output.low),
                number(e.output.high),
                e.points,
                number(e.rms_error()),
                100.0 * e.share_within(2.0),
                100.0 * e.share_within(3.0),
                largest,
                e.length_scales.iter().map(|l| format!("{l:.2}")).collect::<Vec<_>>().join(" ")
            ));
        }
        for (name, why) in &self.not_emulated {
            text.push_str(&format!("\nNot emulated: {name} ({why}).\n"));
        }
        text
    }

    /// loo.csv: every leave-one-out prediction.
    pub fn leave_one_out_csv(&self) -> String {
        let mut text = String::from("output,observed,mean,sd,standardised_error\n");
        for e in &self.emulators {
            for c in &e.leave_one_out {
                text.push_str(&format!(
                    "{},{},{},{},{}\n",
                    e.output.name,
                    c.observed,
                    c.mean,
                    c.sd,
                    c.standardised_error()
                ));
            }
        }
        text
    }

    /// region.md: the region, the outputs that rule it out, the least implausible point.
    pub fn region_markdown(&self) -> String {
        let mut text = format!(
            "# The non-implausible region\n\nImplausibility of an output: its distance from its band over √(emulator variance + binomial variance of {} subjects + stated discrepancy²); a point is non-implausible where the largest over all {} emulated outputs is ≤ {NON_IMPLAUSIBLE}. Over {} uniform points of the knobs' cube: **{:.3} % non-implausible**.\n\n",
            self.subjects,
            self.emulators.len(),
            self.samples,
            100.0 * self.share
        );
        if !self.left_out.is_empty() {
            text.push_str(&format!(
                "Left out by request (`--leave-out`), so not a target here: {}.\n\n",
                self.left_out.join(", ")
            ));
        }
        text.push_str("| knob | low | high | log |\n|---|---|---|---|\n");
        for (name, d) in &self.dimensions {
            text.push_str(&format!(
                "| {name} | {} | {} | {} |\n",
                number(d.low),
                number(d.high),
                if d.logarithmic { "yes" } else { "no" }
            ));
        }
        text.push_str("\n## Where each output alone allows\n\n| output | band | share of the cube non-implausible for it alone |\n|---|---|---|\n");
        let mut shares = self.output_shares.clone();
        shares.sort_by(|a, b| a.1.total_cmp(&b.1));
        for (name, share) in &shares {
            let output = &self.emulators.iter().find(|e| &e.output.name == name).expect("emulated").output;
            text.push_str(&format!(
                "| {name} | {} … {} | {:.2} % |\n",
                number(output.low),
                number(output.high),
                100.0 * share
            ));
        }
        text.push_str("\n## The pairs that conflict most\n\nThe share of the cube where both are non-implausible, against the smaller of their shares alone (the ten pairs with the largest loss):\n\n| output | output | both | the smaller alone |\n|---|---|---|---|\n");
        let alone = |name: &str| self.output_shares.iter().find(|(n, _)| n == name).map_or(0.0, |s| s.1);
        let mut pairs: Vec<(String, String, f64, f64)> =
            self.pair_shares.iter().map(|(a, b, s)| (a.clone(), b.clone(), *s, alone(a).min(alone(b)))).collect();
        pairs.sort_by(|x, y| (y.3 - y.2).total_cmp(&(x.3 - x.2)));
        for (a, b, both, smaller) in pairs.iter().take(10) {
            text.push_str(&format!("| {a} | {b} | {:.2} % | {:.2} % |\n", 100.0 * both, 100.0 * smaller));
        }
        text.push_str(&format!(
            "\n## The least implausible point of the cloud\n\nLargest implausibility {:.2}.\n\n| knob | value |\n|---|---|\n",
            self.best.largest
        ));
        for ((name, _), v) in self.dimensions.iter().zip(&self.best.values) {
            text.push_str(&format!("| {name} | {} |\n", number(*v)));
        }
        text.push_str("\n| output | emulated | sd | band | implausibility |\n|---|---|---|---|---|\n");
        for (name, mean, sd, i) in &self.best.outputs {
            let output = &self.emulators.iter().find(|e| &e.output.name == name).expect("emulated").output;
            text.push_str(&format!(
                "| {name} | {} | {} | {} … {} | {i:.2} |\n",
                number(*mean),
                number(*sd),
                number(output.low),
                number(output.high)
            ));
        }
        text.push_str("\n## The evaluated points, by their own outputs\n\n| wave | point | largest implausibility (observed, no emulator) | from |\n|---|---|---|---|\n");
        let mut observed = self.observed.clone();
        observed.sort_by(|a, b| a.2.total_cmp(&b.2));
        for (wave, point, i, from) in &observed {
            text.push_str(&format!("| {wave} | {point} | {} | {from} |\n", number(*i)));
        }
        for (wave, point, why) in &self.failed_baselines {
            text.push_str(&format!("\n{wave} point {point}: the baseline did not run ({why}).\n"));
        }
        text.push_str(&format!(
            "\nThe next wave: {} points, {}.\n",
            self.next_wave.len(),
            if self.next_wave_from_region {
                "a maximin subset of the non-implausible points, away from the points already run"
            } else {
                "no point is non-implausible, so a maximin subset of the least implausible 0.5 % of the cloud"
            }
        ));
        text
    }

    /// region.json: the figures of region.md for machines.
    pub fn region_json(&self) -> Value {
        json!({
            "samples": self.samples,
            "subjects": self.subjects,
            "evaluations": self.evaluations,
            "non_implausible_share": self.share,
            "left_out": self.left_out,
            "knobs": self.dimensions.iter().map(|(n, d)| json!({"name": n, "low": d.low, "high": d.high, "log": d.logarithmic})).collect::<Vec<_>>(),
            "output_shares": self.output_shares.iter().map(|(n, s)| (n.clone(), json!(s))).collect::<serde_json::Map<_, _>>(),
            "best": {
                "values": self.best.values,
                "largest_implausibility": self.best.largest,
                "outputs": self.best.outputs.iter().map(|(n, m, s, i)| (n.clone(), json!({"mean": m, "sd": s, "implausibility": i}))).collect::<serde_json::Map<_, _>>(),
            },
            "next_wave_from_region": self.next_wave_from_region,
        })
    }

    /// The next wave's points as a design's points CSV.
    pub fn next_wave_csv(&self) -> String {
        let mut text = self.dimensions.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(",") + "\n";
        for unit in &self.next_wave {
            let values: Vec<String> =
                unit.iter().zip(&self.dimensions).map(|(u, (_, d))| format!("{}", d.value(*u))).collect();
            text.push_str(&(values.join(",") + "\n"));
        }
        text
    }

    /// The maps' figure.
    pub fn maps_svg(&self, heading: &str) -> String {
        let labels: Vec<history_matching::KnobLabel> = self
            .dimensions
            .iter()
            .map(|(name, d)| history_matching::KnobLabel {
                name: name.clone(),
                low: number(d.low),
                high: number(d.high),
            })
            .collect();
        history_matching::implausibility_maps_svg(&labels, &self.maps, heading)
    }
}
