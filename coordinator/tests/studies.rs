//! Every study file shipped with the coordinator (`coordinator/studies/`) reads and validates,
//! and its population overrides apply.

use coordinator::queue::population_spec;
use protocol::farm::StudyFile;

#[test]
fn the_shipped_study_files_read_and_their_populations_apply() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut read = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let study = StudyFile::from_toml(&std::fs::read_to_string(&path).unwrap())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            population_spec(&study).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            read += 1;
        }
    }
    assert!(read >= 1, "no study files in {}", dir.display());
}

/// The subject file's physical ranges admit every subject the farm can hand out: the first 150
/// subjects of each shipped study, and the baseline with each calibration knob at either end of
/// its range (each knob's extreme, alone).
#[test]
fn every_sampled_subject_and_every_knob_extreme_lies_within_the_subject_files_ranges() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let study = StudyFile::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let sampler = population::Sampler::new(population_spec(&study).unwrap()).unwrap();
        for index in 0..150 {
            let subject = sampler.sample(study.seed, index).unwrap().subject;
            let text = protocol::subject_to_json(&subject).to_string();
            protocol::subject_from_json(&text).unwrap_or_else(|e| panic!("{} subject {index}: {e}", path.display()));
            checked += 1;
        }
    }
    assert!(checked >= 200, "{checked}");
    let tables = anatomy::Tables::load().unwrap();
    for knob in anatomy::KNOBS {
        for value in [knob.low, knob.high] {
            let knobs = std::collections::BTreeMap::from([(knob.name.to_string(), value)]);
            let Ok(subject) = anatomy::Subject::baseline_with(&tables, &knobs) else { continue };
            let text = protocol::subject_to_json(&subject).to_string();
            protocol::subject_from_json(&text).unwrap_or_else(|e| panic!("{} = {value}: {e}", knob.name));
        }
    }
}

/// Every calibration design shipped (`coordinator/studies/calibration-design/`) reads and
/// validates, its study exists, and its points (a hypercube, or its points CSV) are in its cube;
/// the waves of one history match share their knobs and ranges.
#[test]
fn the_shipped_calibration_designs_read_and_their_points_lie_in_their_cubes() {
    use coordinator::calibration::design::{dimensions, unit_points};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/calibration-design");
    let mut knobs = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let design = protocol::design_file::DesignFile::from_toml(&std::fs::read_to_string(&path).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let study = dir.join(&design.study);
        StudyFile::from_toml(&std::fs::read_to_string(&study).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", study.display()));
        let csv = design.points_csv.as_ref().map(|f| std::fs::read_to_string(dir.join(f)).unwrap());
        let points = unit_points(&design, csv.as_deref()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!points.is_empty(), "{}", path.display());
        assert_eq!(dimensions(&design).len(), design.knobs.len());
        for point in &points {
            assert!(point.iter().all(|u| (0.0..=1.0).contains(u)), "{}: {point:?}", path.display());
        }
        knobs.push((path, design.knobs));
    }
    assert!(knobs.len() >= 4, "{knobs:?}");
    for (path, k) in &knobs {
        assert_eq!(k, &knobs[0].1, "{} and {} are waves of one match", path.display(), knobs[0].0.display());
    }
}
