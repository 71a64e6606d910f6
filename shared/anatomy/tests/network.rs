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

#[test]
fn the_network_constants_scale_their_groups_alone_and_the_coronary_layers_keep_their_bed() {
    let tables = Tables::load().unwrap();
    let mesh = Mesh::PAPER_TRAIN;
    // From the literature subject, whose network constants are the tables' (the baseline's
    // calibration scales the radii already).
    let baseline = adult_circulation(&tables, &Subject::literature(), &mesh).unwrap();
    let mut subject = Subject::literature();
    subject.network.systemic_arterial_radius_scale = 1.2;
    subject.network.venous_k1_scale = 3.0;
    subject.network.venous_k2_scale = 0.5;
    subject.network.coronary_epicardial_ratio = 0.8;
    subject.network.coronary_midwall_ratio = 0.9;
    subject.network.coronary_contraction_volume_m3 = 7e-6;
    subject.network.wall_viscosity_scale = 2.0;
    let changed = adult_circulation(&tables, &subject, &mesh).unwrap();
    let segment =
        |network: &circulation::Network, name: &str| network.segment(network.segment_id(name).unwrap()).clone();
    let ratio = |name: &str| segment(&changed, name).radius_at(0.3) / segment(&baseline, name).radius_at(0.3);
    for artery in ["aortic_root", "left_radial", "right_femoral"] {
        assert!((ratio(artery) - 1.2).abs() < 1e-12, "{artery}: {}", ratio(artery));
    }
    for other in ["left_main_coronary", "main_pulmonary_artery", "right_femoral_vein"] {
        assert_eq!(ratio(other), 1.0, "{other}");
    }
    let wall = |network: &circulation::Network, name: &str| match segment(network, name).wall {
        circulation::WallLaw::Olufsen { k1_pa, k2_per_m, k3_pa } => (k1_pa, k2_per_m, k3_pa),
        other => panic!("{other:?}"),
    };
    let (k1, k2, k3) = wall(&changed, "right_femoral_vein");
    let (b1, b2, b3) = wall(&baseline, "right_femoral_vein");
    assert_eq!((k1 / b1, k2 / b2, k3 / b3), (3.0, 0.5, 1.0));
    assert_eq!(wall(&changed, "right_femoral"), wall(&baseline, "right_femoral"), "arteries keep their wall");
    // The viscoelastic option: twice MS2015's Γ on the aorta, the systemic and the coronary
    // arteries; every other vessel, and every vessel of the baseline, elastic.
    let twice = Some(circulation::WallViscosity::MYNARD_SMOLICH_2015.scaled(2.0));
    for artery in ["aortic_root", "left_radial", "right_femoral", "left_main_coronary"] {
        assert_eq!(segment(&changed, artery).wall_viscosity, twice, "{artery}");
    }
    for other in ["main_pulmonary_artery", "right_femoral_vein", "left_ventricular_outflow_tract"] {
        assert_eq!(segment(&changed, other).wall_viscosity, None, "{other}");
    }
    assert!(baseline.segments.iter().all(|s| s.wall_viscosity.is_none()), "the baseline's wall is the paper's");
    // Each coronary bed: the layers in the ratios 1 : 0.9 : 0.8, in parallel the bed's conductance
    // and compliance as before, and the contraction term in every layer.
    let coronary = |network: &circulation::Network| -> Vec<circulation::lumped_models::CoronaryBedSpec> {
        network
            .components
            .iter()
            .filter_map(|c| match &c.kind {
                ComponentKind::CoronaryBed(spec) => Some(spec.clone()),
                _ => None,
            })
            .collect()
    };
    for (before, after) in coronary(&baseline).iter().zip(coronary(&changed)) {
        let conductance = |s: &circulation::lumped_models::CoronaryBedSpec| -> f64 {
            s.layers.iter().map(|l| 1.0 / (l.r1_pa_s_m3 + 2.0 * l.rm_pa_s_m3 + l.r2_pa_s_m3)).sum()
        };
        let compliance = |s: &circulation::lumped_models::CoronaryBedSpec| -> f64 {
            s.layers.iter().map(|l| l.c1_m3_pa + l.c2_m3_pa).sum()
        };
        assert!((conductance(&after) / conductance(before) - 1.0).abs() < 1e-12);
        assert!((compliance(&after) / compliance(before) - 1.0).abs() < 1e-12);
        let r = |i: usize| after.layers[i].r1_pa_s_m3;
        assert!((r(1) / r(0) - 0.9).abs() < 1e-12 && (r(2) / r(0) - 0.8).abs() < 1e-12);
        let c = |i: usize| after.layers[i].c2_m3_pa;
        assert!((c(1) / c(0) - 0.9).abs() < 1e-12 && (c(2) / c(0) - 0.8).abs() < 1e-12);
        assert!(after.layers.iter().all(|l| l.contraction_volume_m3 == 7e-6));
        assert!(before.layers.iter().all(|l| l.contraction_volume_m3 == 0.0));
    }
}
