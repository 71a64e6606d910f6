//! The viscoelastic wall against the linear theory of a Kelvin–Voigt tube: a small sinusoidal
//! wave travelling down a long uniform vessel is damped per metre by Im k, with
//! k = ω / √(c0² + iων) and ν = Γ/(ρ √A0), the wave equation's
//! ∂²u/∂t² = c0² ∂²u/∂x² + ν ∂³u/∂x²∂t. Blood's own friction is set to zero so that the wall
//! alone damps the wave.

use circulation::{
    BoundaryKind, End, Fluid, Interpolation, NetworkBuilder, Simulation, SimulationSettings, TimeTable, WallLaw,
    WallViscosity,
};

const RADIUS: f64 = 2.0e-3;
const WAVE_SPEED: f64 = 6.0;
const FREQUENCY: f64 = 10.0;
const GAMMA: f64 = 0.6;
const PROBES: [f64; 2] = [0.2, 0.5];

/// An untapered vessel of the test's radius and wave speed.
fn uniform_tube(name: &str, length: f64) -> circulation::SegmentSpec {
    let wall = WallLaw::WaveSpeed { inlet_m_s: WAVE_SPEED, outlet_m_s: WAVE_SPEED };
    circulation::SegmentSpec::new(name, length, RADIUS, RADIUS, wall)
}

/// A 10 Hz sine of flow, 1 mL/s in amplitude, into a 1.2 m vessel with a reflection-free outlet.
fn vessel(viscosity: Option<WallViscosity>, elements: usize) -> circulation::Network {
    let period = 1.0 / FREQUENCY;
    let n = 201;
    let time_s: Vec<f64> = (0..n).map(|i| period * i as f64 / (n - 1) as f64).collect();
    let values = time_s.iter().map(|&t| 1.0e-6 * (2.0 * std::f64::consts::PI * t / period).sin()).collect();
    let inflow =
        BoundaryKind::Flow(TimeTable { time_s, values, periodic: true, interpolation: Interpolation::CubicSpline });
    let mut tube = uniform_tube("tube", 1.2);
    tube.order = 3;
    tube.elements = elements;
    tube.wall_viscosity = viscosity;
    let fluid = Fluid { viscosity_pa_s: 0.0, ..Fluid::blood() };
    NetworkBuilder::new("viscous tube", fluid)
        .segment(tube)
        .boundary("tube", End::Inlet, inflow)
        .boundary("tube", End::Outlet, BoundaryKind::ReflectionFree)
        .build()
        .expect("valid network")
}

/// The pressure amplitude (half the peak-to-peak) at each probe over the last two periods of
/// 0.5 s, at time step `dt`.
fn amplitudes(viscosity: Option<WallViscosity>, elements: usize, dt: f64) -> [f64; 2] {
    let network = vessel(viscosity, elements);
    let mut simulation = Simulation::new(&network, SimulationSettings::new(dt, None)).unwrap();
    let id = network.segment_id("tube").unwrap();
    let probes = PROBES.map(|x| simulation.probe_point(id, x / 1.2));
    let mut range = [(f64::INFINITY, f64::NEG_INFINITY); 2];
    let steps = (0.5 / dt).round() as usize;
    let recorded = steps - (2.0 / FREQUENCY / dt).round() as usize;
    for step in 0..steps {
        simulation.step().unwrap();
        if step >= recorded {
            for (k, probe) in probes.iter().enumerate() {
                let p = simulation.sample(probe).pressure_pa;
                range[k] = (range[k].0.min(p), range[k].1.max(p));
            }
        }
    }
    range.map(|(low, high)| 0.5 * (high - low))
}

/// exp(−Im k · Δx) between the probes, by the Kelvin–Voigt dispersion relation.
fn theory() -> f64 {
    let omega = 2.0 * std::f64::consts::PI * FREQUENCY;
    let area0 = std::f64::consts::PI * RADIUS * RADIUS;
    let nu = GAMMA / (1060.0 * area0.sqrt());
    // k = ω / √(c² + iων): with z = c² + iων = |z| e^{iθ}, √z = √|z| e^{iθ/2}.
    let (re, im) = (WAVE_SPEED * WAVE_SPEED, omega * nu);
    let modulus = (re * re + im * im).sqrt().sqrt();
    let theta = im.atan2(re) / 2.0;
    let imaginary_k = omega / modulus * theta.sin();
    (-imaginary_k * (PROBES[1] - PROBES[0])).exp()
}

#[test]
fn a_wave_in_a_viscoelastic_tube_decays_as_the_kelvin_voigt_theory_says() {
    let dt = 1.0e-5;
    let expected = theory();
    assert!(expected < 0.8, "the test must see real damping: {expected}");
    // Elastic and frictionless: the amplitude holds.
    let [near, far] = amplitudes(None, 120, dt);
    assert!((far / near - 1.0).abs() < 0.01, "elastic: {near} → {far} Pa");
    // Viscoelastic: the ratio is the theory's, and the mesh and the step no longer change it.
    let wall = Some(WallViscosity { b0_kg_s: GAMMA, b1_kg_m_s: 0.0 });
    let error = |elements: usize, step: f64| {
        let [near, far] = amplitudes(wall, elements, step);
        far / near - expected
    };
    let (coarse, fine, finer_step) = (error(60, dt), error(120, dt), error(120, dt / 2.0));
    eprintln!(
        "Kelvin–Voigt: amplitude ratio {expected:.4}; ours off by {coarse:+.5} (60 elements), {fine:+.5} (120), \
         {finer_step:+.5} (120, Δt/2)"
    );
    // Within 1 % of the theory (measured: −0.0044, 0.7 %). What remains is neither the mesh nor
    // the step, each of which moves the ratio by less than 0.05 %, but the elastic outlet's small
    // reflection of a viscoelastic wave and the start's transient: over 1 s instead of 0.5 the
    // difference is −0.0027.
    assert!(fine.abs() < 0.01, "ratio off the theory's {expected:.4} by {fine}");
    assert!((fine - coarse).abs() < 5e-4, "the mesh matters: {coarse} → {fine}");
    assert!((finer_step - fine).abs() < 5e-4, "the step matters: {fine} → {finer_step}");
}

#[test]
fn a_negative_or_non_finite_wall_viscosity_is_refused_naming_the_segment() {
    for bad in [WallViscosity { b0_kg_s: -0.1, b1_kg_m_s: 0.0 }, WallViscosity { b0_kg_s: 0.4, b1_kg_m_s: f64::NAN }] {
        let mut tube = uniform_tube("stiff_tube", 0.1);
        tube.wall_viscosity = Some(bad);
        let error = NetworkBuilder::new("bad", Fluid::blood())
            .segment(tube)
            .boundary("stiff_tube", End::Inlet, BoundaryKind::ReflectionFree)
            .boundary("stiff_tube", End::Outlet, BoundaryKind::ReflectionFree)
            .build()
            .unwrap_err();
        let text = error.to_string();
        assert!(text.contains("stiff_tube") && text.contains("wall viscosity"), "{text}");
    }
}
