//! Sampled subjects are valid `anatomy` subjects: no problems, and they build into the
//! closed-loop network at the paper's training discretization. A bad spec or an impossible
//! distribution is an error, never a panic.

use anatomy::{adult_circulation, Mesh, Subject, Tables};
use population::{sample_subject, PopulationSpec, RelativeNormal, Sampler, SamplingError};

#[test]
fn sampled_subjects_have_no_problems() {
    let sampler = Sampler::new(PopulationSpec::default()).unwrap();
    for index in 0..2000 {
        let subject = sampler.sample(3, index).unwrap().subject;
        let problems = subject.problems();
        assert!(problems.is_empty(), "subject {index}: {problems:#?}");
        assert_eq!(subject.beats.len(), 11);
        // Every segment (tables and outflow tracts) and every bed is scaled.
        assert_eq!(subject.segments.len(), sampler.segments().len());
        assert_eq!(subject.beds.len(), 49);
        assert_eq!(subject.resistance_scale, Subject::baseline().resistance_scale);
        assert_eq!(subject.heart.valves.aortic.min_area_m2, 0.0);
    }
}

#[test]
fn sampled_subjects_build_into_the_closed_loop() {
    let tables = Tables::load().unwrap();
    for index in 0..10 {
        let subject = sample_subject(&PopulationSpec::default(), 4, index).unwrap();
        if let Err(e) = adult_circulation(&tables, &subject, &Mesh::PAPER_TRAIN) {
            panic!("subject {index} does not build: {e:?}");
        }
    }
}

#[test]
fn a_bad_spec_is_reported_whole() {
    let spec = PopulationSpec {
        valve: RelativeNormal { mean: 1.0, percent: -10.0 },
        bed_compliance: RelativeNormal { mean: -1.0, percent: 5.0 },
        beats: 0,
        ..PopulationSpec::default()
    };
    match sample_subject(&spec, 0, 0) {
        Err(SamplingError::InvalidSpec(problems)) => assert_eq!(problems.len(), 3, "{problems:#?}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_impossible_distribution_is_an_error() {
    // HR 𝒩(20, 1 %) is never ≥ 50.
    let spec = PopulationSpec { heart_rate_per_min: RelativeNormal { mean: 20.0, percent: 1.0 }, ..Default::default() };
    match sample_subject(&spec, 0, 0) {
        Err(SamplingError::NoPhysicalDraw { parameter, attempts }) => {
            assert_eq!(parameter, "heart_rate_per_min");
            assert_eq!(attempts, population::MAX_ATTEMPTS);
        }
        other => panic!("{other:?}"),
    }
}
