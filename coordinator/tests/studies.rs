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
