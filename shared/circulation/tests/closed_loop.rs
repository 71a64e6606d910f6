//! The closed loop: heart, valves, vascular beds and veins conserve blood, a closed valve passes
//! nothing, and a heart that does not beat lets the circulation come to rest.

use circulation::lumped_models::{
    ActivationShape, BeatSpec, BedInletSpec, Chamber, ChamberSpec, CoronaryBedSpec, CoronaryLayerSpec, GenericBedSpec,
    HeartSpec, HepaticBedSpec, PericardiumSpec, ValveSpec,
};
use circulation::{
    BoundaryKind, ComponentKind, End, Fluid, Network, NetworkBuilder, PressureSignal, SegmentSpec, Simulation,
    SimulationSettings, WallLaw,
};

const MMHG: f64 = 133.322_387_415;
const ML: f64 = 1e-6;

fn elastance(mmhg_per_ml: f64) -> f64 {
    mmhg_per_ml * MMHG / ML
}

fn chamber(max: f64, min: f64, v0_ml: f64, initial_ml: f64, shape: ActivationShape) -> ChamberSpec {
    ChamberSpec {
        max_elastance_pa_m3: elastance(max),
        min_elastance_pa_m3: elastance(min),
        unstressed_volume_m3: v0_ml * ML,
        source_resistance_s_m3: 0.0,
        initial_volume_m3: initial_ml * ML,
        shape,
    }
}

fn valve(area_cm2: f64, opening: f64, closing: f64) -> ValveSpec {
    ValveSpec {
        max_area_m2: area_cm2 * 1e-4,
        min_area_m2: 0.0,
        effective_length_m: 0.01,
        opening_rate_per_pa_s: opening,
        closing_rate_per_pa_s: closing,
    }
}

fn heart(beats: usize, beating: bool) -> HeartSpec {
    let (lv_max, rv_max, a_max) = if beating { (2.5, 0.6, 0.3) } else { (0.08, 0.04, 0.15) };
    HeartSpec {
        chambers: [
            chamber(a_max, 0.15, 5.0, 60.0, ActivationShape::ATRIUM),
            chamber(lv_max, 0.08, 10.0, 120.0, ActivationShape::VENTRICLE),
            chamber(a_max, 0.15, 5.0, 60.0, ActivationShape::ATRIUM),
            chamber(rv_max, 0.04, 10.0, 120.0, ActivationShape::VENTRICLE),
        ],
        ventricular_septum_elastance_pa_m3: elastance(50.0),
        atrial_septum_elastance_pa_m3: elastance(50.0),
        av_piston_pa_s_m6: 0.0,
        pericardium: PericardiumSpec {
            stiffness_pa: 0.5 * MMHG,
            reference_volume_m3: 641.0 * ML,
            volume_scale_m3: 40.0 * ML,
            fluid_volume_m3: 30.0 * ML,
            myocardial_volume_m3: 192.0 * ML,
        },
        mitral: valve(6.0, 0.2, 0.4),
        tricuspid: valve(8.0, 0.3, 0.4),
        first_onset_s: 0.1,
        beats: vec![BeatSpec::regular(0.8); beats],
    }
}

fn vessel(name: &str, length: f64, radius: f64, wave_speed: f64, p0_mmhg: f64) -> SegmentSpec {
    let mut s = SegmentSpec::new(
        name,
        length,
        radius,
        radius,
        WallLaw::WaveSpeed { inlet_m_s: wave_speed, outlet_m_s: wave_speed },
    );
    s.reference_pressure_pa = p0_mmhg * MMHG;
    s
}

fn bed(
    r0_mmhg_s_ml: f64,
    c_art_ml_mmhg: f64,
    c_ven_ml_mmhg: f64,
    z_art: f64,
    p_art: f64,
    p_ven: f64,
    p_ref: f64,
) -> GenericBedSpec {
    GenericBedSpec {
        inlets: vec![BedInletSpec {
            impedance_pa_s_m3: z_art,
            compliance_m3_pa: c_art_ml_mmhg * ML / MMHG,
            resistance_pa_s_m3: r0_mmhg_s_ml * MMHG / ML,
            initial_pressure_pa: p_art * MMHG,
        }],
        venous_compliance_m3_pa: c_ven_ml_mmhg * ML / MMHG,
        venous_impedance_pa_s_m3: 1.0e6,
        venous_initial_pressure_pa: p_ven * MMHG,
        zero_flow_pressure_pa: 0.0,
        reference_transmural_pressure_pa: p_ref * MMHG,
        external_pressure_pa: 0.0,
    }
}

/// A minimal closed loop: LV → lvot → aortic valve → aorta → systemic bed → vena cava → RA →
/// RV → rvot → pulmonary valve → pulmonary artery → pulmonary bed → pulmonary vein → LA.
fn closed_loop(heart_spec: HeartSpec, aortic_valve: ValveSpec) -> Network {
    NetworkBuilder::new("loop", Fluid::blood())
        .segment(vessel("lvot", 0.02, 0.012, 5.0, 10.0))
        .segment(vessel("aorta", 0.40, 0.012, 5.0, 80.0))
        .segment(vessel("vena_cava", 0.30, 0.015, 2.0, 5.0))
        .segment(vessel("rvot", 0.02, 0.013, 2.5, 5.0))
        .segment(vessel("pulmonary_artery", 0.05, 0.014, 2.5, 15.0))
        .segment(vessel("pulmonary_vein", 0.03, 0.008, 2.0, 8.0))
        .heart("heart", heart_spec, &["pulmonary_vein"], "lvot", &["vena_cava"], "rvot")
        .valve("aortic_valve", aortic_valve, "lvot", "aorta")
        .valve("pulmonary_valve", valve(7.0, 0.2, 0.2), "rvot", "pulmonary_artery")
        .generic_bed("systemic", bed(1.0, 1.5, 50.0, 1.2e7, 80.0, 5.0, 90.0), &["aorta"], "vena_cava")
        .generic_bed("pulmonary", bed(0.1, 3.0, 10.0, 3.0e6, 15.0, 8.0, 15.0), &["pulmonary_artery"], "pulmonary_vein")
        .build()
        .expect("a valid closed loop")
}

fn inlet(z: f64, r0_mmhg_s_ml: f64, c_ml_mmhg: f64, p_mmhg: f64) -> BedInletSpec {
    BedInletSpec {
        impedance_pa_s_m3: z,
        compliance_m3_pa: c_ml_mmhg * ML / MMHG,
        resistance_pa_s_m3: r0_mmhg_s_ml * MMHG / ML,
        initial_pressure_pa: p_mmhg * MMHG,
    }
}

/// The loop with every kind of bed: the aortic valve feeds the aorta and a coronary artery, the
/// aorta splits into a systemic, the hepatic and a splanchnic artery; three veins return to the
/// right atrium.
fn loop_with_every_bed() -> Network {
    let hepatic = HepaticBedSpec {
        inlets: vec![inlet(3.0e7, 8.0, 0.2, 80.0), inlet(3.0e7, 4.0, 0.4, 80.0)],
        portal_compliance_m3_pa: 5.0 * ML / MMHG,
        portal_initial_pressure_pa: 10.0 * MMHG,
        liver_resistance_pa_s_m3: 0.2 * MMHG / ML,
        venous_compliance_m3_pa: 10.0 * ML / MMHG,
        venous_impedance_pa_s_m3: 1.0e6,
        venous_initial_pressure_pa: 5.0 * MMHG,
        zero_flow_pressure_pa: 0.0,
        reference_transmural_pressure_pa: 90.0 * MMHG,
        portal_reference_transmural_pressure_pa: 10.0 * MMHG,
        external_pressure_pa: 0.0,
    };
    let layer = |cavity: f64| CoronaryLayerSpec {
        r1_pa_s_m3: 20.0 * MMHG / ML,
        rm_pa_s_m3: 10.0 * MMHG / ML,
        r2_pa_s_m3: 10.0 * MMHG / ML,
        c1_m3_pa: 0.01 * ML / MMHG,
        c2_m3_pa: 0.05 * ML / MMHG,
        v01_m3: 1.0 * ML,
        v02_m3: 2.0 * ML,
        cavity_fraction: cavity,
        contraction_volume_m3: 0.0,
    };
    let coronary = CoronaryBedSpec {
        arterial_impedance_pa_s_m3: 1.0e8,
        arterial_compliance_m3_pa: 0.005 * ML / MMHG,
        arterial_initial_pressure_pa: 80.0 * MMHG,
        layers: [layer(5.0 / 6.0), layer(0.5), layer(1.0 / 6.0)],
        venous_compliance_m3_pa: 0.5 * ML / MMHG,
        venous_impedance_pa_s_m3: 1.0e7,
        venous_initial_pressure_pa: 5.0 * MMHG,
        ventricle: Chamber::LeftVentricle,
    };
    NetworkBuilder::new("every bed", Fluid::blood())
        .segment(vessel("lvot", 0.02, 0.012, 5.0, 10.0))
        .segment(vessel("aorta", 0.30, 0.012, 5.0, 80.0))
        .segment(vessel("systemic_artery", 0.10, 0.009, 6.0, 80.0))
        .segment(vessel("hepatic_artery", 0.06, 0.0025, 7.0, 80.0))
        .segment(vessel("splanchnic_artery", 0.06, 0.003, 7.0, 80.0))
        .segment(vessel("coronary_artery", 0.04, 0.002, 7.0, 80.0))
        .segment(vessel("vena_cava", 0.30, 0.015, 2.0, 5.0))
        .segment(vessel("hepatic_vein", 0.05, 0.008, 2.0, 5.0))
        .segment(vessel("coronary_vein", 0.03, 0.003, 2.0, 5.0))
        .segment(vessel("rvot", 0.02, 0.013, 2.5, 5.0))
        .segment(vessel("pulmonary_artery", 0.05, 0.014, 2.5, 15.0))
        .segment(vessel("pulmonary_vein", 0.03, 0.008, 2.0, 8.0))
        .heart(
            "heart",
            heart(3, true),
            &["pulmonary_vein"],
            "lvot",
            &["vena_cava", "hepatic_vein", "coronary_vein"],
            "rvot",
        )
        // The coronary ostia sit just behind the aortic valve, as in the paper's network.
        .valve_into_node("aortic_valve", valve(5.0, 0.12, 0.12), "lvot", &["aorta", "coronary_artery"])
        .valve("pulmonary_valve", valve(7.0, 0.2, 0.2), "rvot", "pulmonary_artery")
        .junction(
            "aortic_branches",
            &[
                ("aorta", End::Outlet),
                ("systemic_artery", End::Inlet),
                ("hepatic_artery", End::Inlet),
                ("splanchnic_artery", End::Inlet),
            ],
        )
        .generic_bed("systemic", bed(1.2, 1.5, 50.0, 2.0e7, 80.0, 5.0, 90.0), &["systemic_artery"], "vena_cava")
        .hepatic_bed("liver", hepatic, &["hepatic_artery", "splanchnic_artery"], "hepatic_vein")
        .coronary_bed("coronary", coronary, "coronary_artery", "coronary_vein")
        .generic_bed("pulmonary", bed(0.1, 3.0, 10.0, 3.0e6, 15.0, 8.0, 15.0), &["pulmonary_artery"], "pulmonary_vein")
        .build()
        .expect("a valid closed loop")
}

#[test]
fn every_kind_of_bed_conserves_blood_volume() {
    let network = loop_with_every_bed();
    let mut simulation = Simulation::new(&network, SimulationSettings::new(1.0e-5, None)).unwrap();
    let coronary = simulation.probe_point(network.segment_id("coronary_artery").unwrap(), 0.5);
    let hepatic = simulation.probe_point(network.segment_id("hepatic_vein").unwrap(), 0.5);
    let initial = total_volume(&simulation);
    let (mut coronary_volume, mut hepatic_volume) = (0.0, 0.0);
    for _ in 0..(2.4 / 1.0e-5) as usize {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
        coronary_volume += simulation.sample(&coronary).flow_m3_s * 1.0e-5;
        hepatic_volume -= simulation.sample(&hepatic).flow_m3_s * 1.0e-5;
    }
    let drift = (total_volume(&simulation) - initial).abs() / initial;
    assert!(drift < 1e-12, "blood volume drift {drift:e}");
    assert!(coronary_volume > 0.1 * ML, "coronary flow {} mL", coronary_volume / ML);
    assert!(hepatic_volume.abs() > 0.1 * ML, "hepatic venous flow {} mL", hepatic_volume / ML);
}

#[test]
fn a_coronary_bed_before_the_heart_is_refused() {
    let network = loop_with_every_bed();
    let coronary = network.components.iter().find(|c| c.name == "coronary").unwrap().clone();
    let result = NetworkBuilder::new("bad order", Fluid::blood())
        .segment(vessel("a", 0.04, 0.002, 7.0, 80.0))
        .segment(vessel("v", 0.03, 0.003, 2.0, 5.0))
        .coronary_bed(
            "coronary",
            match coronary.kind {
                ComponentKind::CoronaryBed(s) => s,
                _ => unreachable!(),
            },
            "a",
            "v",
        )
        .boundary("a", End::Inlet, BoundaryKind::Pressure(PressureSignal::Constant(1.0e4)))
        .boundary("v", End::Outlet, BoundaryKind::Pressure(PressureSignal::Constant(0.0)))
        .build();
    let problems = result.unwrap_err().problems;
    assert!(problems.iter().any(|p| p.location == "component coronary" && p.message.contains("heart")), "{problems:?}");
}

fn total_volume(simulation: &Simulation) -> f64 {
    simulation.segment_volume_m3() + simulation.lumped_volume_m3()
}

#[test]
fn the_closed_loop_conserves_blood_volume_to_round_off() {
    let network = closed_loop(heart(4, true), valve(5.0, 0.12, 0.12));
    let mut simulation = Simulation::new(&network, SimulationSettings::new(1.0e-5, None)).unwrap();
    let aorta = simulation.probe_point(network.segment_id("aorta").unwrap(), 0.0);
    let initial = total_volume(&simulation);
    let mut ejected = 0.0;
    let steps = (3.2 / 1.0e-5) as usize;
    for _ in 0..steps {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
        ejected += simulation.sample(&aorta).flow_m3_s * 1.0e-5;
    }
    let drift = (total_volume(&simulation) - initial).abs() / initial;
    assert!(drift < 1e-12, "blood volume drift {drift:e}");
    // The heart pumps: several tens of mL per beat over four beats.
    assert!(ejected > 4.0 * 20.0 * ML, "ejected only {} mL", ejected / ML);
}

#[test]
fn a_valve_that_cannot_open_passes_no_net_flow() {
    let stuck = ValveSpec { opening_rate_per_pa_s: 1e-30, ..valve(5.0, 0.12, 0.12) };
    let network = closed_loop(heart(2, true), stuck);
    let mut simulation = Simulation::new(&network, SimulationSettings::new(1.0e-5, None)).unwrap();
    let aorta = simulation.probe_point(network.segment_id("aorta").unwrap(), 0.0);
    let lvot = simulation.probe_point(network.segment_id("lvot").unwrap(), 1.0);
    let (mut through_valve, mut through_aorta, mut lvot_peak) = (0.0f64, 0.0f64, 0.0f64);
    let valve_flow = |s: &Simulation| {
        s.lumped_values().iter().find(|(l, n, _)| l == "component aortic_valve" && *n == "flow_m3_s").unwrap().2
    };
    for _ in 0..(1.6 / 1.0e-5) as usize {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
        through_valve += valve_flow(&simulation) * 1.0e-5;
        through_aorta += simulation.sample(&aorta).flow_m3_s * 1.0e-5;
        lvot_peak = lvot_peak.max(simulation.sample(&lvot).pressure_pa);
    }
    assert!(through_valve.abs() < 1e-12 * ML, "flow through a closed valve: {} mL", through_valve / ML);
    // The aorta's inlet only sloshes: its net flow is round-off of the DG trace.
    assert!(through_aorta.abs() < 1e-6 * ML, "net flow into the aorta: {} mL", through_aorta / ML);
    assert!(lvot_peak > 100.0 * MMHG, "the ventricle contracts against the closed valve: {} mmHg", lvot_peak / MMHG);
}

#[test]
fn a_heart_that_does_not_beat_lets_the_circulation_come_to_rest() {
    let network = closed_loop(heart(1, false), valve(5.0, 0.12, 0.12));
    let mut simulation = Simulation::new(&network, SimulationSettings::new(2.0e-5, None)).unwrap();
    let aorta = simulation.probe_point(network.segment_id("aorta").unwrap(), 0.5);
    let vein = simulation.probe_point(network.segment_id("vena_cava").unwrap(), 0.5);
    // The largest flow in each 2 s window must keep falling, to below 1 % of the first.
    let window = (2.0 / 2.0e-5) as usize;
    let mut peaks = vec![0.0f64; 10];
    for step in 0..10 * window {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
        let flow = simulation.sample(&aorta).flow_m3_s.abs().max(simulation.sample(&vein).flow_m3_s.abs());
        peaks[step / window] = peaks[step / window].max(flow);
    }
    assert!(peaks[0] > 1e-6, "the loop starts out of equilibrium: {peaks:?}");
    assert!(peaks.windows(2).skip(1).all(|w| w[1] < w[0]), "flows do not keep falling: {peaks:?}");
    assert!(peaks[9] < 1e-2 * peaks[0], "still flowing after 20 s: {peaks:?}");
}
