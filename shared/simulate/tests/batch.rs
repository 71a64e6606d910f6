//! Subjects of the adult circulation in lockstep: sampled subjects, each meshed by the paper's
//! rule on its own lengths (so their element counts differ), on one substep plan (the
//! baseline's), each at its own stable step, give bit-for-bit in any lane of a batch what each
//! gives alone — heart, valves, beds and junctions included.

use anatomy::{adult_circulation, Mesh, Subject, Tables};
use circulation::{
    plan_time_steps, time_step_for_substeps, BatchSimulation, LaneStatus, Network, SegmentId, Simulation,
    SimulationSettings,
};
use population::{sample_subject, PopulationSpec};
use simulate::{FAST_BOUNDS, FAST_MAX_SUBSTEPS, FAST_PREVIOUS};

const MESH: Mesh = Mesh::PAPER_TRAIN;

fn network(tables: &Tables, subject: &Subject) -> Network {
    adult_circulation(tables, subject, &MESH).expect("the subject builds")
}

/// The baseline's plan at the fast presets' AB2 phase: the substeps every lane shares.
fn shared_substeps(tables: &Tables) -> Vec<u32> {
    let baseline = network(tables, &Subject::baseline());
    plan_time_steps(&baseline, &FAST_BOUNDS, FAST_PREVIOUS.scheme, FAST_PREVIOUS.largest_step_s, FAST_MAX_SUBSTEPS)
        .expect("a plan")
        .substeps
}

/// A subject's simulation on the shared plan at its own stable step (a function of the subject
/// alone, never of the batch).
fn simulation(tables: &Tables, subject: &Subject, substeps: &[u32]) -> Simulation {
    let network = network(tables, subject);
    let scheme = FAST_PREVIOUS.scheme;
    let step = time_step_for_substeps(&network, &FAST_BOUNDS, scheme, substeps, FAST_PREVIOUS.largest_step_s)
        .expect("a stable step");
    let mut simulation = Simulation::new(&network, SimulationSettings::new(step, None)).expect("valid settings");
    simulation.change_time_step_with_substeps(step, scheme, substeps).expect("the shared plan");
    simulation
}

fn fingerprint(simulation: &Simulation) -> Vec<u64> {
    let mut bits = vec![simulation.time_s().to_bits(), simulation.steps()];
    for i in 0..simulation.network().segments.len() {
        for position in [0.0, 0.5, 1.0] {
            let sample = simulation.sample(&simulation.probe_point(SegmentId(i), position));
            bits.extend([sample.area_m2.to_bits(), sample.velocity_m_s.to_bits()]);
        }
    }
    bits.extend(simulation.lumped_values().iter().map(|(_, _, v)| v.to_bits()));
    bits.push(simulation.segment_volume_m3().to_bits());
    bits
}

#[test]
fn sampled_subjects_in_a_batch_are_bit_for_bit_their_runs_alone() {
    let tables = Tables::load().expect("the tables load");
    let substeps = shared_substeps(&tables);
    let subjects: Vec<Subject> =
        (0..5).map(|index| sample_subject(&PopulationSpec::default(), 2026, index).expect("a subject")).collect();
    let steps = 300;
    let alone: Vec<Vec<u64>> = subjects
        .iter()
        .map(|subject| {
            let mut simulation = simulation(&tables, subject, &substeps);
            for _ in 0..steps {
                simulation.step().unwrap_or_else(|e| panic!("{e}"));
            }
            fingerprint(&simulation)
        })
        .collect();
    assert!(alone.windows(2).all(|w| w[0] != w[1]), "the subjects differ");
    let counts = |subject: &Subject| network(&tables, subject).total_elements();
    assert!(subjects.iter().any(|s| counts(s) != counts(&subjects[0])), "their element counts differ");
    // Four lanes (one vector), in reverse order, and five (a vector and a scalar lane).
    for order in [vec![3, 2, 1, 0], vec![4, 0, 2, 1, 3]] {
        let lanes = order.iter().map(|&s| simulation(&tables, &subjects[s], &substeps)).collect();
        let mut batch = BatchSimulation::new(lanes).expect("one structure");
        for _ in 0..steps {
            batch.step();
        }
        for (k, &s) in order.iter().enumerate() {
            assert_eq!(*batch.status(k), LaneStatus::Running);
            assert!(fingerprint(batch.lane(k)) == alone[s], "subject {s} in lane {k} of {}", order.len());
        }
    }
}

#[test]
fn subjects_on_other_orders_are_refused_a_batch_by_name() {
    let tables = Tables::load().expect("the tables load");
    let subject = sample_subject(&PopulationSpec::default(), 7, 0).unwrap();
    let at = |mesh: &Mesh| {
        let network = adult_circulation(&tables, &subject, mesh).unwrap();
        Simulation::new(&network, SimulationSettings::new(1e-5, None)).unwrap()
    };
    let error = BatchSimulation::new(vec![at(&Mesh::PAPER_TRAIN), at(&Mesh::PAPER_TEST)]).err().expect("other orders");
    assert!(error.to_string().contains("has order 4"), "{error}");
}
