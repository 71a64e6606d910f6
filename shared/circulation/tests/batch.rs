//! Subjects in lockstep: each lane of a batch gives bit-for-bit what its simulation gives alone,
//! whatever its lane, the batch's width and the other lanes' parameters, time steps and
//! failures; a lane that fails fails alone, with the error its simulation alone returns.

mod common;

use circulation::{
    BatchSimulation, BoundaryKind, End, Fluid, Kernels, LaneStatus, Network, NetworkBuilder, Simulation,
    SimulationSettings, TimeScheme,
};
use common::*;

/// A network with short segments that take substeps (and so multirate couplings), a junction
/// of three, a windkessel and a reflection-free end; `variant` stretches and stiffens it and
/// changes its element counts (a batch's lanes need not share them).
fn network(variant: usize) -> Network {
    let f = 1.0 + 0.07 * variant as f64;
    let g = 1.0 - 0.04 * variant as f64;
    let stiff = |mut s: circulation::SegmentSpec| {
        s.wall = elastic(0.005 * f);
        s
    };
    NetworkBuilder::new("short", Fluid::blood())
        .segment(stiff(segment("upstream", 0.12 * g, 0.006, 0.0055 * f, 3, 6 - variant % 3)))
        .segment(segment("short", 0.005 * f, 0.0055, 0.0055, 3, 1))
        .segment(segment("branch", 0.004, 0.003 * g, 0.003, 3, 1 + variant % 2))
        .segment(segment("downstream", 0.12 * f, 0.0055, 0.005, 3, 5 + variant % 4))
        .segment(segment("side", 0.10 * g, 0.003, 0.003, 2, 5))
        .junction("in", &[("upstream", End::Outlet), ("short", End::Inlet)])
        .junction("out", &[("short", End::Outlet), ("branch", End::Inlet), ("downstream", End::Inlet)])
        .junction("branch_end", &[("branch", End::Outlet), ("side", End::Inlet)])
        .boundary("upstream", End::Inlet, inflow_pulse())
        .boundary("downstream", End::Outlet, windkessel(6.0e7 * f, 2.5e9, 4.0e-10 * g, 0.0))
        .boundary("side", End::Outlet, BoundaryKind::ReflectionFree)
        .build()
        .expect("valid network")
}

/// The substeps every lane shares: the short segments 4, the others 1.
const SUBSTEPS: [u32; 5] = [1, 4, 4, 1, 2];

fn simulation(variant: usize, time_step_s: f64, kernels: Kernels) -> Simulation {
    simulation_with(variant, time_step_s, kernels, TimeScheme::AdamsBashforth2)
}

fn simulation_with(variant: usize, time_step_s: f64, kernels: Kernels, scheme: TimeScheme) -> Simulation {
    let settings = SimulationSettings { kernels, ..SimulationSettings::new(time_step_s, None) };
    let mut simulation = Simulation::new(&network(variant), settings).expect("valid settings");
    simulation.change_time_step_with_substeps(time_step_s, scheme, &SUBSTEPS).unwrap();
    simulation
}

/// Everything a simulation shows, as bits: its clock, the state at five points of every
/// segment, the volumes and every lumped value.
fn fingerprint(simulation: &Simulation) -> Vec<u64> {
    let mut bits = vec![simulation.time_s().to_bits(), simulation.steps()];
    for (i, _) in simulation.network().segments.iter().enumerate() {
        for position in [0.0, 0.25, 0.5, 0.8, 1.0] {
            let probe = simulation.probe_point(circulation::SegmentId(i), position);
            let sample = simulation.sample(&probe);
            bits.extend([sample.area_m2.to_bits(), sample.velocity_m_s.to_bits(), sample.pressure_pa.to_bits()]);
        }
    }
    bits.push(simulation.segment_volume_m3().to_bits());
    bits.push(simulation.lumped_volume_m3().to_bits());
    bits.push(simulation.boundary_inflow_m3().to_bits());
    bits.extend(simulation.lumped_values().iter().map(|(_, _, v)| v.to_bits()));
    bits
}

fn alone(variant: usize, time_step_s: f64, kernels: Kernels, steps: usize) -> Vec<u64> {
    let mut simulation = simulation(variant, time_step_s, kernels);
    for _ in 0..steps {
        simulation.step().unwrap_or_else(|e| panic!("variant {variant}: {e}"));
    }
    fingerprint(&simulation)
}

fn time_step(variant: usize) -> f64 {
    [1.0e-4, 8.0e-5, 9.0e-5, 1.1e-4, 7.0e-5, 1.0e-4, 9.5e-5, 8.5e-5, 1.05e-4][variant]
}

#[test]
fn every_lane_is_its_subject_alone_bit_for_bit_at_any_width_and_with_either_kernels() {
    let steps = 1500;
    for kernels in [Kernels::Fastest, Kernels::Scalar] {
        // Widths below, at and above one vector, and not a multiple of four.
        for width in [1, 3, 4, 5, 8] {
            let variants: Vec<usize> = (0..width).map(|k| (k * 5 + 2) % 9).collect();
            let mut batch =
                BatchSimulation::new(variants.iter().map(|&v| simulation(v, time_step(v), kernels)).collect()).unwrap();
            for _ in 0..steps {
                batch.step();
            }
            for (k, &v) in variants.iter().enumerate() {
                assert_eq!(*batch.status(k), LaneStatus::Running, "width {width}, lane {k}");
                let expected = alone(v, time_step(v), kernels, steps);
                assert!(fingerprint(batch.lane(k)) == expected, "{kernels:?}, width {width}: lane {k} differs");
            }
        }
    }
}

#[test]
fn lanes_all_on_the_three_step_scheme_are_their_subjects_alone() {
    let scheme = TimeScheme::AdamsBashforth3;
    let steps = 1000;
    for width in [4, 6] {
        let variants: Vec<usize> = (0..width).collect();
        let lanes =
            variants.iter().map(|&v| simulation_with(v, 0.5 * time_step(v), Kernels::Fastest, scheme)).collect();
        let mut batch = BatchSimulation::new(lanes).unwrap();
        for _ in 0..steps {
            batch.step();
        }
        for &v in &variants {
            let mut alone = simulation_with(v, 0.5 * time_step(v), Kernels::Fastest, scheme);
            for _ in 0..steps {
                alone.step().unwrap_or_else(|e| panic!("{e}"));
            }
            assert_eq!(*batch.status(v), LaneStatus::Running);
            assert!(fingerprint(batch.lane(v)) == fingerprint(&alone), "AB3, width {width}: lane {v} differs");
        }
    }
}

#[test]
fn a_lane_that_fails_fails_alone_with_its_own_error_and_the_others_finish() {
    // Lane 2 at a step far beyond its stability: it fails, as it does alone.
    let steps = 1200;
    let unstable = 2.0e-3;
    let (alone_error, alone_at_failure) = {
        let mut simulation = simulation(2, unstable, Kernels::Fastest);
        let error = (0..steps).find_map(|_| simulation.step().err()).expect("the unstable subject fails alone");
        (error, fingerprint(&simulation))
    };
    let lanes = (0..4).map(|k| simulation(k, if k == 2 { unstable } else { time_step(k) }, Kernels::Fastest)).collect();
    let mut batch = BatchSimulation::new(lanes).unwrap();
    for _ in 0..steps {
        batch.step();
    }
    assert_eq!(*batch.status(2), LaneStatus::Failed(alone_error));
    assert!(fingerprint(batch.lane(2)) == alone_at_failure, "the failed lane keeps the state it failed in");
    for k in [0, 1, 3] {
        assert_eq!(*batch.status(k), LaneStatus::Running);
        assert!(fingerprint(batch.lane(k)) == alone(k, time_step(k), Kernels::Fastest, steps), "lane {k}");
    }
}

#[test]
fn lanes_change_their_own_step_park_and_take_in_a_new_subject_bit_for_bit() {
    let mut batch =
        BatchSimulation::new((0..4).map(|k| simulation(k, time_step(k), Kernels::Fastest)).collect()).unwrap();
    for _ in 0..400 {
        batch.step();
    }
    // Lane 1 goes on at another step and scheme; lane 3 is done; lane 0 takes a new subject.
    batch.change_time_step(1, 6.0e-5, TimeScheme::AdamsBashforth3).unwrap();
    batch.park(3);
    let parked = fingerprint(batch.lane(3));
    let replaced = batch.replace(0, simulation(5, time_step(5), Kernels::Fastest)).map_err(|(e, _)| e).unwrap();
    for _ in 0..400 {
        batch.step();
    }
    assert!(fingerprint(&replaced) == alone(0, time_step(0), Kernels::Fastest, 400), "the lane handed back");
    assert!(fingerprint(batch.lane(0)) == alone(5, time_step(5), Kernels::Fastest, 400), "the new subject");
    assert!(fingerprint(batch.lane(3)) == parked, "a parked lane does not move");
    let mut lane1 = simulation(1, time_step(1), Kernels::Fastest);
    for _ in 0..400 {
        lane1.step().unwrap();
    }
    lane1.change_time_step_with_substeps(6.0e-5, TimeScheme::AdamsBashforth3, &SUBSTEPS).unwrap();
    for _ in 0..400 {
        lane1.step().unwrap();
    }
    assert!(fingerprint(batch.lane(1)) == fingerprint(&lane1), "a lane's own change of step");
    // A lane taken out goes on alone exactly as if it had never been in the batch.
    let (mut lane2, status) = batch.into_lanes().swap_remove(2);
    assert_eq!(status, LaneStatus::Running);
    for _ in 0..200 {
        lane2.step().unwrap();
    }
    assert!(fingerprint(&lane2) == alone(2, time_step(2), Kernels::Fastest, 1000));
}

#[test]
fn simulations_of_another_structure_or_plan_are_refused_with_the_difference_named() {
    let other_plan = {
        let mut s = simulation(1, 1e-4, Kernels::Fastest);
        s.change_time_step_with_substeps(1e-4, TimeScheme::AdamsBashforth2, &[1, 8, 4, 1, 2]).unwrap();
        s
    };
    let error = BatchSimulation::new(vec![simulation(0, 1e-4, Kernels::Fastest), other_plan]).err().unwrap();
    assert!(error.to_string().contains("lane 1") && error.to_string().contains("segment short"), "{error}");
    let other_order = {
        let mut n = network(0);
        n.segments[3].order = 2;
        let mut s = Simulation::new(&n, SimulationSettings::new(1e-4, None)).unwrap();
        s.change_time_step_with_substeps(1e-4, TimeScheme::AdamsBashforth2, &SUBSTEPS).unwrap();
        s
    };
    let error = BatchSimulation::new(vec![simulation(0, 1e-4, Kernels::Fastest), other_order]).err().unwrap();
    assert!(error.to_string().contains("segment downstream has order 2"), "{error}");
    let mut batch = BatchSimulation::new(vec![simulation(0, 1e-4, Kernels::Fastest)]).unwrap();
    assert!(batch.replace(0, simulation(1, 1e-4, Kernels::Scalar)).is_err(), "other kernels");
    assert!(BatchSimulation::new(Vec::new()).is_err());
    let mut lonely = simulation(0, 1e-4, Kernels::Fastest);
    let error = lonely.change_time_step_with_substeps(1e-4, TimeScheme::AdamsBashforth2, &[1, 3, 4, 1, 2]).unwrap_err();
    assert!(error.to_string().contains("segment short: 3"), "{error}");
}

#[test]
fn a_lane_with_a_viscoelastic_wall_is_refused_naming_its_segment() {
    let elastic_lane = Simulation::new(&network(0), SimulationSettings::new(1e-5, None)).unwrap();
    let mut viscous = network(0);
    let id = viscous.segment_id("downstream").unwrap();
    viscous.segments[id.0].wall_viscosity = Some(circulation::WallViscosity::MYNARD_SMOLICH_2015);
    let viscous_lane = Simulation::new(&viscous, SimulationSettings::new(1e-5, None)).unwrap();
    let message = match BatchSimulation::new(vec![elastic_lane, viscous_lane]) {
        Ok(_) => panic!("a viscoelastic lane was batched"),
        Err(error) => error.to_string(),
    };
    assert!(
        message.contains("lane 1") && message.contains("downstream") && message.contains("viscoelastic"),
        "{message}"
    );
}
