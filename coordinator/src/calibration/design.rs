//! A calibration design on disk: its points (a maximin Latin hypercube, or a later wave's CSV), the
//! knobs each point sets, each point's evaluation study, and `design.csv`, the list of points
//! beside the evaluations' folders.

use std::collections::BTreeMap;

use history_matching::Dimension;
use protocol::design_file::DesignFile;
use protocol::farm::StudyFile;

/// The design's dimensions, in its order.
pub fn dimensions(design: &DesignFile) -> Vec<Dimension> {
    design.knobs.iter().map(|k| Dimension { low: k.low, high: k.high, logarithmic: k.log }).collect()
}

/// The design's points in the unit cube: its maximin Latin hypercube, or the rows of its points
/// CSV (`csv`, the file's text) mapped into the cube; a row outside a range is refused by line.
pub fn unit_points(design: &DesignFile, csv: Option<&str>) -> Result<Vec<Vec<f64>>, String> {
    let dimensions = dimensions(design);
    let Some(text) = csv else {
        return Ok(history_matching::maximin_latin_hypercube(
            design.points,
            dimensions.len(),
            design.seed,
            design.tries,
        ));
    };
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().ok_or("the points CSV is empty")?.split(',').map(str::trim).collect();
    let names: Vec<&str> = design.knobs.iter().map(|k| k.name()).collect();
    if header != names {
        return Err(format!(
            "the points CSV's header must be the design's knobs, {}; got {}",
            names.join(","),
            header.join(",")
        ));
    }
    let mut points = Vec::new();
    for (i, line) in lines.enumerate() {
        let at = i + 2;
        let values: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse::<f64>().map_err(|_| format!("points CSV line {at}: {v:?} is not a number")))
            .collect::<Result<_, _>>()?;
        if values.len() != dimensions.len() {
            return Err(format!("points CSV line {at}: {} values for {} knobs", values.len(), dimensions.len()));
        }
        let mut unit = Vec::new();
        for ((value, dimension), name) in values.iter().zip(&dimensions).zip(&names) {
            if !(dimension.low..=dimension.high).contains(value) {
                return Err(format!(
                    "points CSV line {at}: {name} = {value} outside {} … {}",
                    dimension.low, dimension.high
                ));
            }
            unit.push(dimension.unit(*value));
        }
        points.push(unit);
    }
    if points.is_empty() {
        return Err("the points CSV has no points".into());
    }
    Ok(points)
}

/// The knobs a point sets: each dimension's value for every knob it names.
pub fn point_knobs(design: &DesignFile, unit: &[f64]) -> BTreeMap<String, f64> {
    let mut knobs = BTreeMap::new();
    for (knob, (dimension, &u)) in design.knobs.iter().zip(dimensions(design).iter().zip(unit)) {
        for name in &knob.set {
            knobs.insert(name.clone(), dimension.value(u));
        }
    }
    knobs
}

/// The study of one evaluation: `base` with the knobs added to its `[model]`, named for them (the
/// first eight hex digits of the knobs' SHA-256), so that the same knobs find the same folder.
pub fn evaluation_study(base: &StudyFile, knobs: &BTreeMap<String, f64>) -> Result<StudyFile, String> {
    let mut study = base.clone();
    for (name, value) in knobs {
        study.model.insert(name.clone(), *value);
    }
    let text = toml::to_string(&study.model).map_err(|e| e.to_string())?;
    let hash = crate::sha256_hex(text.as_bytes())[..8].to_string();
    let stem: String = study.name.chars().take(64 - 9).collect();
    study.name = format!("{stem}-{hash}");
    let problems = study.problems();
    if !problems.is_empty() {
        return Err(format!("the evaluation's study is invalid: {}", problems.join("; ")));
    }
    Ok(study)
}

/// `design.csv`: one row per point — its number, its evaluation's folder, its knob values.
pub fn design_csv(design: &DesignFile, points: &[Vec<f64>], evaluations: &[String]) -> String {
    let dimensions = dimensions(design);
    let mut text = String::from("point,evaluation");
    for knob in &design.knobs {
        text.push(',');
        text.push_str(knob.name());
    }
    text.push('\n');
    for (i, (unit, evaluation)) in points.iter().zip(evaluations).enumerate() {
        text.push_str(&format!("{i},{evaluation}"));
        for (dimension, u) in dimensions.iter().zip(unit) {
            text.push_str(&format!(",{}", dimension.value(*u)));
        }
        text.push('\n');
    }
    text
}

/// The rows of a `design.csv`: (point, evaluation folder, knob values).
pub fn read_design_csv(text: &str, dimensions: usize) -> Result<Vec<(usize, String, Vec<f64>)>, String> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1).filter(|(_, l)| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != dimensions + 2 {
            return Err(format!("design.csv line {}: {} fields, expected {}", i + 1, fields.len(), dimensions + 2));
        }
        let point = fields[0].parse().map_err(|_| format!("design.csv line {}: bad point {:?}", i + 1, fields[0]))?;
        let values = fields[2..]
            .iter()
            .map(|v| v.parse::<f64>().map_err(|_| format!("design.csv line {}: {v:?} is not a number", i + 1)))
            .collect::<Result<_, _>>()?;
        rows.push((point, fields[1].to_string(), values));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DESIGN: &str = r#"
name = "wave-1"
study = "calibration.toml"
seed = 29
points = 12
tries = 20
[[knob]]
set = ["la_min_elastance_mmhg_per_ml", "ra_min_elastance_mmhg_per_ml"]
low = 0.04
high = 0.15
source = "lineage"
[[knob]]
set = ["source_resistance_s_per_ml"]
low = 0.0001
high = 0.0012
log = true
source = "evaluations"
"#;

    const STUDY: &str = "name = \"calibration\"\nseed = 777\ntrain_subjects = 200\ntest_subjects = 0\nbeats = 11\ntrain_discretization = \"fast-train\"\ntest_discretization = \"fast-train\"\n";

    #[test]
    fn a_design_s_points_set_its_knobs_and_read_back_from_its_csv() {
        let design = DesignFile::from_toml(DESIGN).unwrap();
        let points = unit_points(&design, None).unwrap();
        assert_eq!(points.len(), 12);
        let knobs = point_knobs(&design, &points[3]);
        assert_eq!(knobs.len(), 3);
        assert_eq!(knobs["la_min_elastance_mmhg_per_ml"], knobs["ra_min_elastance_mmhg_per_ml"]);
        let base = StudyFile::from_toml(STUDY).unwrap();
        let study = evaluation_study(&base, &knobs).unwrap();
        assert!(study.name.starts_with("calibration-") && study.name.len() == "calibration-".len() + 8);
        assert_eq!(evaluation_study(&base, &knobs).unwrap().name, study.name, "the same knobs, the same folder");
        let names: Vec<String> = (0..12).map(|i| format!("e{i}")).collect();
        let csv = design_csv(&design, &points, &names);
        let rows = read_design_csv(&csv, 2).unwrap();
        assert_eq!(rows.len(), 12);
        assert_eq!(rows[3].1, "e3");
        let dims = dimensions(&design);
        for (row, unit) in rows.iter().zip(&points) {
            for ((value, dimension), u) in row.2.iter().zip(&dims).zip(unit) {
                assert!((dimension.unit(*value) - u).abs() < 1e-12);
            }
        }
        // A later wave's points as explicit values.
        let wave = "la_min_elastance_mmhg_per_ml,source_resistance_s_per_ml\n0.05,0.0007\n0.1,0.0002\n";
        let explicit = unit_points(&design, Some(wave)).unwrap();
        assert_eq!(explicit.len(), 2);
        assert!((point_knobs(&design, &explicit[0])["source_resistance_s_per_ml"] - 0.0007).abs() < 1e-15);
        let outside =
            unit_points(&design, Some("la_min_elastance_mmhg_per_ml,source_resistance_s_per_ml\n0.2,0.0007\n"));
        assert!(outside.unwrap_err().contains("line 2: la_min_elastance_mmhg_per_ml = 0.2 outside 0.04 … 0.15"));
        assert!(unit_points(&design, Some("a,b\n1,2\n")).unwrap_err().contains("header"));
    }
}
