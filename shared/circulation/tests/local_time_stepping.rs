//! Local time stepping: a network whose short segments take substeps conserves mass to round-off,
//! converges at second order in the network step to the single-rate solution, and falls back to
//! the single-rate scheme, bit for bit, when every segment takes one substep.

mod common;

use circulation::{
    plan_time_steps, segment_stable_time_steps, BoundaryKind, End, Fluid, LocalTimeStepping, Network, NetworkBuilder,
    Simulation, SimulationError, SimulationSettings, StabilityBounds, TimeScheme,
};
use common::*;

const BOUNDS: StabilityBounds = StabilityBounds { peak_pressure_pa: 2.0e4, peak_velocity_m_s: 1.0, safety_factor: 0.9 };

fn local(max_substeps: u32) -> LocalTimeStepping {
    LocalTimeStepping { bounds: BOUNDS, max_substeps }
}

/// Two 12 cm vessels joined through a 5 mm one (one element) and a short side branch, like the
/// circle of Willis between longer arteries: the short segments hold the single-rate step.
fn network_with_short_segments() -> Network {
    NetworkBuilder::new("short", Fluid::blood())
        .segment(segment("upstream", 0.12, 0.006, 0.0055, 3, 6))
        .segment(segment("short", 0.005, 0.0055, 0.0055, 3, 1))
        .segment(segment("branch", 0.004, 0.003, 0.003, 3, 1))
        .segment(segment("downstream", 0.12, 0.0055, 0.005, 3, 6))
        .segment(segment("side", 0.10, 0.003, 0.003, 2, 5))
        .junction("in", &[("upstream", End::Outlet), ("short", End::Inlet)])
        .junction("out", &[("short", End::Outlet), ("branch", End::Inlet), ("downstream", End::Inlet)])
        .junction("branch_end", &[("branch", End::Outlet), ("side", End::Inlet)])
        .boundary("upstream", End::Inlet, inflow_pulse())
        .boundary("downstream", End::Outlet, windkessel(6.0e7, 2.5e9, 4.0e-10, 0.0))
        .boundary("side", End::Outlet, BoundaryKind::ReflectionFree)
        .build()
        .expect("valid network")
}

fn run(network: &Network, settings: SimulationSettings, until_s: f64) -> Simulation {
    let mut simulation = Simulation::new(network, settings).expect("valid settings");
    let steps = (until_s / settings.time_step_s).round() as u64;
    for _ in 0..steps {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
    }
    simulation
}

/// Pressure at the middle of the downstream vessel, sampled at the network steps of `step_s`
/// from 0.05 s to 0.35 s (the pulse and its reflections).
fn downstream_pressure(network: &Network, settings: SimulationSettings) -> Vec<(f64, f64)> {
    let mut simulation = Simulation::new(network, settings).expect("valid settings");
    let probe = simulation.probe_point(network.segment_id("downstream").unwrap(), 0.5);
    let mut samples = Vec::new();
    let every = (2.0e-4 / settings.time_step_s).round() as u64;
    let steps = (0.35 / settings.time_step_s).round() as u64;
    for step in 1..=steps {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
        if step % every == 0 && simulation.time_s() >= 0.05 {
            samples.push((simulation.time_s(), simulation.sample(&probe).pressure_pa));
        }
    }
    samples
}

#[test]
fn short_segments_take_substeps_and_the_plan_is_cheaper_than_one_step_for_all() {
    let network = network_with_short_segments();
    let stable = segment_stable_time_steps(&network, &BOUNDS, TimeScheme::AdamsBashforth2);
    let single = plan_time_steps(&network, &BOUNDS, TimeScheme::AdamsBashforth2, 1.0, 1).unwrap();
    let local = plan_time_steps(&network, &BOUNDS, TimeScheme::AdamsBashforth2, 1.0, 16).unwrap();
    let smallest = stable.iter().copied().fold(f64::INFINITY, f64::min);
    assert!((single.time_step_s - smallest).abs() <= 1e-15 * smallest, "{single:?} vs {smallest}");
    assert!(local.time_step_s > 4.0 * single.time_step_s, "{local:?}");
    assert!(local.element_steps_per_s < 0.5 * single.element_steps_per_s, "{local:?} vs {single:?}");
    let short = network.segment_id("short").unwrap().0;
    let long = network.segment_id("upstream").unwrap().0;
    assert!(local.substeps[short] >= 4 * local.substeps[long], "{:?}", local.substeps);
}

#[test]
fn mass_is_conserved_to_round_off_across_rates() {
    let network = network_with_short_segments();
    let plan = plan_time_steps(&network, &BOUNDS, TimeScheme::AdamsBashforth2, 1.0, 16).unwrap();
    let settings = SimulationSettings::new(plan.time_step_s, None).with_local_time_stepping(local(16));
    let mut simulation = Simulation::new(&network, settings).unwrap();
    assert!(network.segments.iter().enumerate().any(|(i, _)| simulation.substeps(circulation::SegmentId(i)) > 1));
    // The windkessel is a boundary: what it stores has left the network.
    let initial = simulation.segment_volume_m3();
    let steps = (0.6 / plan.time_step_s) as u64;
    for _ in 0..steps {
        simulation.step().unwrap();
    }
    let change = simulation.segment_volume_m3() - initial;
    let inflow = simulation.boundary_inflow_m3();
    assert!(inflow.abs() > 1e-6, "the test must move blood: {inflow}");
    assert!((change - inflow).abs() <= 1e-12 * initial, "volume balance {:e}", (change - inflow) / initial);
    for (label, diagnostics) in simulation.coupling_diagnostics() {
        if label.starts_with("junction") {
            let imbalance = diagnostics.relative_mass_imbalance();
            assert!(imbalance <= 1e-10, "{label}: relative mass imbalance {imbalance:e}");
        }
    }
}

#[test]
fn the_local_scheme_converges_at_second_order_in_the_network_step() {
    let network = network_with_short_segments();
    // Network steps at which the long vessels take one substep and the short ones several,
    // halved twice (each divides the 2·10⁻⁴ s sampling), against the single-rate solution at a
    // step 64 times smaller than the coarsest.
    let stable = segment_stable_time_steps(&network, &BOUNDS, TimeScheme::AdamsBashforth2);
    let long_stable =
        stable[network.segment_id("upstream").unwrap().0].min(stable[network.segment_id("downstream").unwrap().0]);
    let coarse = 2.0e-4 / (2.0e-4 / long_stable).ceil();
    let short = network.segment_id("short").unwrap();
    for step in [coarse, coarse / 2.0] {
        let settings = SimulationSettings::new(step, None).with_local_time_stepping(local(16));
        assert!(Simulation::new(&network, settings).unwrap().substeps(short) > 1, "at {step} s");
    }
    let reference = downstream_pressure(&network, SimulationSettings::new(coarse / 64.0, None));
    let error = |step: f64| {
        let settings = SimulationSettings::new(step, None).with_local_time_stepping(local(16));
        let samples = downstream_pressure(&network, settings);
        assert_eq!(samples.len(), reference.len());
        samples.iter().zip(&reference).map(|(a, b)| (a.1 - b.1).abs()).fold(0.0f64, f64::max)
    };
    let errors = [error(coarse), error(coarse / 2.0), error(coarse / 4.0)];
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    assert!(errors[0] < 20.0, "the coarse error is {} Pa", errors[0]);
    assert!(orders.iter().all(|&p| p > 1.7), "errors {errors:?} Pa, observed orders {orders:?}");
}

#[test]
fn one_substep_everywhere_is_the_single_rate_scheme_bit_for_bit() {
    let network = merging_tree();
    let dt = 1.0e-5;
    let a = run(&network, SimulationSettings::new(dt, None), 0.2);
    let b = run(&network, SimulationSettings::new(dt, None).with_local_time_stepping(local(16)), 0.2);
    for i in 0..network.segments.len() {
        assert_eq!(b.substeps(circulation::SegmentId(i)), 1);
        for k in 0..=8 {
            let (pa, pb) = (
                a.probe_point(circulation::SegmentId(i), k as f64 / 8.0),
                b.probe_point(circulation::SegmentId(i), k as f64 / 8.0),
            );
            assert_eq!(a.sample(&pa), b.sample(&pb));
        }
    }
}

#[test]
fn a_step_beyond_the_substep_allowance_is_refused_naming_the_segment() {
    let network = network_with_short_segments();
    let plan = plan_time_steps(&network, &BOUNDS, TimeScheme::AdamsBashforth2, 1.0, 16).unwrap();
    let settings = SimulationSettings::new(8.0 * plan.time_step_s, None).with_local_time_stepping(local(2));
    match Simulation::new(&network, settings) {
        Err(SimulationError::InvalidSettings { message }) => {
            assert!(message.contains("segment") && message.contains("substeps"), "{message}")
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a step needing more substeps than allowed was accepted"),
    }
}

#[test]
fn a_remeshed_simulation_carries_its_solution_and_lumped_states_over_exactly() {
    let coarse = {
        let mut network = network_with_short_segments();
        for segment in &mut network.segments {
            segment.order = 1;
        }
        network
    };
    let fine = network_with_short_segments();
    let plan = plan_time_steps(&coarse, &BOUNDS, TimeScheme::AdamsBashforth2, 1.0, 16).unwrap();
    let settings = SimulationSettings::new(plan.time_step_s, None).with_local_time_stepping(local(16));
    let simulation = run(&coarse, settings, 0.2);
    let probes: Vec<_> = (0..coarse.segments.len())
        .flat_map(|i| (0..=4).map(move |k| (circulation::SegmentId(i), k as f64 / 4.0)))
        .collect();
    let before: Vec<_> = probes.iter().map(|&(s, x)| simulation.sample(&simulation.probe_point(s, x))).collect();
    let (volume, lumped, time) = (simulation.segment_volume_m3(), simulation.lumped_volume_m3(), simulation.time_s());
    let fine_plan = plan_time_steps(&fine, &BOUNDS, TimeScheme::AdamsBashforth3, 1.0, 16).unwrap();
    let fine_settings = SimulationSettings::new(fine_plan.time_step_s, None)
        .with_time_scheme(TimeScheme::AdamsBashforth3)
        .with_local_time_stepping(local(16));
    let mut remeshed = simulation.remeshed(&fine, fine_settings).unwrap();
    assert_eq!(remeshed.time_s(), time);
    assert!((remeshed.segment_volume_m3() - volume).abs() <= 1e-15 * volume);
    assert_eq!(remeshed.lumped_volume_m3(), lumped);
    for (&(s, x), b) in probes.iter().zip(&before) {
        let a = remeshed.sample(&remeshed.probe_point(s, x));
        assert!(
            (a.pressure_pa - b.pressure_pa).abs() <= 1e-9 * b.pressure_pa.abs().max(1.0),
            "{s:?} at {x}: {a:?} vs {b:?}"
        );
        assert!((a.velocity_m_s - b.velocity_m_s).abs() <= 1e-12, "{s:?} at {x}");
    }
    let initial = remeshed.segment_volume_m3() - remeshed.boundary_inflow_m3();
    for _ in 0..(0.1 / fine_plan.time_step_s) as u64 {
        remeshed.step().unwrap();
    }
    let balance = remeshed.segment_volume_m3() - remeshed.boundary_inflow_m3() - initial;
    assert!(balance.abs() <= 1e-12 * volume, "volume balance after the change {:e}", balance / volume);
    // A network that is not this one remeshed is refused.
    let other = merging_tree();
    let simulation = run(&coarse, settings, 0.01);
    assert!(matches!(
        simulation.remeshed(&other, SimulationSettings::new(1e-5, None)),
        Err(SimulationError::InvalidSettings { .. })
    ));
}
