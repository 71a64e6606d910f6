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
