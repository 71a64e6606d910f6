//! The baseline subject's network builds, holds the whole circulation, and runs.

use anatomy::{adult_circulation, Mesh, Subject, Tables};
use circulation::{ComponentKind, Simulation, SimulationSettings};

#[test]
fn the_baseline_network_is_valid_and_complete() {
    let tables = Tables::load().unwrap();
    let network =
        adult_circulation(&tables, &Subject::baseline(), &Mesh::PAPER_TRAIN).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(network.segments.len(), tables.segments.len() + 5);
    let count = |f: fn(&ComponentKind) -> bool| network.components.iter().filter(|c| f(&c.kind)).count();
    assert_eq!(count(|k| matches!(k, ComponentKind::Heart { .. })), 1);
    assert_eq!(count(|k| matches!(k, ComponentKind::Valve(_))), 2);
    assert_eq!(count(|k| matches!(k, ComponentKind::CoronaryBed(_))), 3);
    assert_eq!(count(|k| matches!(k, ComponentKind::HepaticBed(_))), 1);
    assert!(network.boundaries.is_empty(), "a closed loop has no boundaries");
}

#[test]
fn the_baseline_runs_a_beat_and_conserves_blood() {
    let tables = Tables::load().unwrap();
    let mut subject = Subject::baseline();
    subject.beats.truncate(2);
    let network = adult_circulation(&tables, &subject, &Mesh::PAPER_TRAIN).unwrap();
    let dt = 1.0e-5;
    let mut simulation = Simulation::new(&network, SimulationSettings::new(dt, None)).unwrap_or_else(|e| panic!("{e}"));
    let initial = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
    for _ in 0..(0.8 / dt) as usize {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let total = simulation.segment_volume_m3() + simulation.lumped_volume_m3();
    assert!(((total - initial) / initial).abs() < 1e-10, "{initial} → {total}");
}

#[test]
fn sensor_path_lengths_of_the_baseline() {
    // The paper's sensors: LCA at 0.65 L of the left common carotid, RFem at 0.5 L of the right
    // femoral; it reports 17.0 ± 1.8 cm and 88.9 ± 9.1 cm over its population.
    let tables = Tables::load().unwrap();
    let subject = Subject::baseline();
    let lca = subject.path_length_m(&tables, "left_common_carotid", 0.65).unwrap() * 100.0;
    let rfem = subject.path_length_m(&tables, "right_femoral", 0.5).unwrap() * 100.0;
    assert!((lca - 17.04).abs() < 0.05, "LCA {lca} cm");
    assert!((rfem - 89.0).abs() < 0.1, "RFem {rfem} cm");
    let mut longer = subject.clone();
    longer.segments.insert("aortic_root".into(), anatomy::SegmentScaling { length: 1.5, ..Default::default() });
    let shifted = longer.path_length_m(&tables, "left_common_carotid", 0.65).unwrap() * 100.0;
    assert!((shifted - lca - 1.0).abs() < 1e-9, "a 2 cm root lengthened by half adds 1 cm");
}
