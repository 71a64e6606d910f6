//! Every distribution of the paper's section 3 as sampled: 20 000 subjects of one study, each
//! sample's mean and SD within 4 standard errors of its target (uniforms: mean and bounds).
//! Run with `--nocapture` to see the measured moments.

use std::sync::OnceLock;

use crate::common::{assert_normal, assert_uniform, truncated_normal_moments};
use anatomy::{Subject, VesselKind};
use population::{PopulationSpec, Sampler};

const SUBJECTS: u64 = 20_000;
const SEED: u64 = 20190501;

/// The draws, gathered from one pass over the study.
#[derive(Default)]
struct Draws {
    a: Vec<f64>,
    aortic_diameter: Vec<f64>,
    diameter: Vec<f64>,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    gamma: Vec<f64>,
    k2: Vec<f64>,
    heart_rate: Vec<f64>,
    sigma: Vec<f64>,
    contractility: Vec<f64>,
    /// One segment per subject, in turn: b_ℓ, the radius b, the c0 factor.
    length_segment: Vec<f64>,
    diameter_segment: Vec<f64>,
    wave_speed_segment: Vec<f64>,
    /// Every beat: (E_max factor − 1)/P (standardised), τ factor.
    elastance_z: Vec<f64>,
    tau: Vec<f64>,
    /// Per valve (mitral, aortic, tricuspid, pulmonary) and constant (A_max, l_eff, K_vo, K_vc).
    valves: [[Vec<f64>; 4]; 4],
    /// One bed per subject, in turn.
    bed_compliance: Vec<f64>,
    bed_resistance: Vec<f64>,
    coronary: Vec<f64>,
}

fn draws() -> &'static Draws {
    static DRAWS: OnceLock<Draws> = OnceLock::new();
    DRAWS.get_or_init(|| {
        let sampler = Sampler::new(PopulationSpec::default()).unwrap();
        let baseline = Subject::baseline();
        let segments = sampler.segments().to_vec();
        let beds: Vec<String> = baseline_beds();
        let mut d = Draws::default();
        for index in 0..SUBJECTS {
            let sampled = sampler.sample(SEED, index).unwrap();
            let (s, v) = (&sampled.subject, &sampled.variables);
            d.a.push(v.length_common);
            d.aortic_diameter.push(v.aortic_diameter_common);
            d.diameter.push(v.diameter_common);
            d.alpha.push(v.arterial_stiffness);
            d.beta.push(v.aortic_stiffening);
            d.gamma.push(v.other_stiffness);
            d.k2.push(v.k2);
            d.heart_rate.push(v.heart_rate_per_min);
            d.sigma.push(v.beat_duration_sd_s);
            d.contractility.push(v.contractility_percent);

            let (name, kind) = &segments[index as usize % segments.len()];
            let scaling = s.segment_scaling(name);
            let (radius_common, root) = match kind {
                VesselKind::Aorta => (v.aortic_diameter_common, v.arterial_stiffness * v.aortic_stiffening),
                VesselKind::SystemicArtery | VesselKind::CoronaryArtery => (v.diameter_common, v.arterial_stiffness),
                _ => (v.diameter_common, v.other_stiffness),
            };
            d.length_segment.push(scaling.length / v.length_common);
            d.diameter_segment.push(scaling.radius / radius_common);
            d.wave_speed_segment.push(scaling.stiffness.sqrt() / root);

            for beat in &s.beats {
                if v.contractility_percent > 1.0 {
                    d.elastance_z.push((beat.elastance_scale[0] - 1.0) / (v.contractility_percent / 100.0));
                }
                d.tau.push(beat.tau_scale[0]);
            }

            let base = &baseline.heart.valves;
            let valves = &s.heart.valves;
            for (k, (valve, base)) in [
                (&valves.mitral, &base.mitral),
                (&valves.aortic, &base.aortic),
                (&valves.tricuspid, &base.tricuspid),
                (&valves.pulmonary, &base.pulmonary),
            ]
            .into_iter()
            .enumerate()
            {
                d.valves[k][0].push(valve.max_area_m2 / base.max_area_m2);
                d.valves[k][1].push(valve.effective_length_m / base.effective_length_m);
                d.valves[k][2].push(valve.opening_rate_per_pa_s / base.opening_rate_per_pa_s);
                d.valves[k][3].push(valve.closing_rate_per_pa_s / base.closing_rate_per_pa_s);
            }

            // Each bed's factors on the baseline's own (the calibrated baseline has C_art × 2.76
            // in every bed and its forearm beds' resistances split).
            let terminal = &beds[index as usize % beds.len()];
            let (bed, mean) = (s.bed_scaling(terminal), baseline.bed_scaling(terminal));
            d.bed_compliance.push(bed.arterial_compliance / mean.arterial_compliance);
            d.bed_compliance.push(bed.venous_compliance / mean.venous_compliance);
            d.bed_resistance.push(bed.resistance / mean.resistance);
            if index < 1000 {
                for terminal in ["left_anterior_descending", "left_circumflex", "right_coronary"] {
                    for layer in &s.bed_scaling(terminal).coronary_layers {
                        d.coronary.extend([layer.r1, layer.r2, layer.v01, layer.v02]);
                    }
                }
            }
        }
        d
    })
}

fn baseline_beds() -> Vec<String> {
    anatomy::Tables::load().unwrap().beds.into_iter().map(|b| b.terminal).collect()
}

#[test]
fn the_length_multipliers_are_the_paper_s() {
    let d = draws();
    assert_normal("a (length, common)", &d.a, 1.0, 0.10);
    assert_normal("b (length, per segment)", &d.length_segment, 1.0, 0.02);
}

#[test]
fn the_diameter_multipliers_are_the_paper_s() {
    let d = draws();
    assert_normal("aortic diameter (common)", &d.aortic_diameter, 1.0, 0.20);
    assert_normal("other diameter (common)", &d.diameter, 1.0, 0.10);
    assert_normal("diameter (per segment)", &d.diameter_segment, 1.0, 0.02);
}

#[test]
fn the_stiffness_variables_are_the_paper_s() {
    let d = draws();
    assert_normal("alpha", &d.alpha, 1.0, 0.25);
    assert_uniform("beta", &d.beta, 1.0, 2.5);
    assert_normal("gamma", &d.gamma, 1.0, 0.10);
    assert_normal("k2 factor", &d.k2, 1.0, 0.05);
    assert_normal("c0 factor (per segment)", &d.wave_speed_segment, 1.0, 0.01);
}

#[test]
fn the_heart_rate_is_the_paper_s_normal_cut_at_50() {
    let d = draws();
    let (mean, sd) = truncated_normal_moments(75.0, 26.25, 50.0);
    println!("HR target: 𝒩(75, 35 %) on [50, ∞): mean {mean:.4}, SD {sd:.4}");
    // The truncated normal is skewed; its SD's standard error is close to the normal's (the
    // 4-SE margin absorbs the difference).
    assert_normal("HR (per min)", &d.heart_rate, mean, sd);
    assert!(d.heart_rate.iter().all(|&h| h >= 50.0));
}

#[test]
fn the_heart_s_variables_are_the_paper_s() {
    let d = draws();
    assert_normal("sigma (s)", &d.sigma, 0.07, 0.0014);
    assert_uniform("P (%)", &d.contractility, 0.0, 15.0);
    assert_normal("E_max factor, standardised by P", &d.elastance_z, 0.0, 1.0);
    assert_normal("tau factor c", &d.tau, 1.0, 0.01);
}

#[test]
fn every_valve_constant_varies_by_ten_percent() {
    let d = draws();
    let valves = ["mitral", "aortic", "tricuspid", "pulmonary"];
    let constants = ["A_eff,max", "l_eff", "K_vo", "K_vc"];
    for (k, valve) in valves.iter().enumerate() {
        for (j, constant) in constants.iter().enumerate() {
            assert_normal(&format!("{valve} {constant}"), &d.valves[k][j], 1.0, 0.10);
        }
    }
}

#[test]
fn the_bed_multipliers_are_the_paper_s() {
    let d = draws();
    assert_normal("bed compliance", &d.bed_compliance, 1.0, 0.05);
    // The paper's 𝒩(1.2 R̄0, 20 %) with R̄0 the baseline ÷ 1.2: a factor 𝒩(1, 20 %) on the baseline.
    assert_normal("bed resistance", &d.bed_resistance, 1.0, 0.20);
    assert_normal("coronary R1, R2, V0,1, V0,2", &d.coronary, 1.0, 0.10);
}

#[test]
fn the_subject_level_variables_are_uncorrelated() {
    let d = draws();
    let variables = [
        ("a", &d.a),
        ("aortic diameter", &d.aortic_diameter),
        ("other diameter", &d.diameter),
        ("alpha", &d.alpha),
        ("beta", &d.beta),
        ("gamma", &d.gamma),
        ("k2", &d.k2),
        ("HR", &d.heart_rate),
        ("sigma", &d.sigma),
        ("P", &d.contractility),
        ("b", &d.length_segment),
        ("bed resistance", &d.bed_resistance),
    ];
    let n = SUBJECTS as f64;
    for (i, (x_name, x)) in variables.iter().enumerate() {
        for (y_name, y) in &variables[i + 1..] {
            let (mx, sx) = crate::common::moments(x);
            let (my, sy) = crate::common::moments(y);
            let r = x.iter().zip(y.iter()).map(|(a, b)| (a - mx) * (b - my)).sum::<f64>() / ((n - 1.0) * sx * sy);
            // Under independence r has SD 1/√n; 4.5 SD over 66 pairs.
            assert!(r.abs() < 4.5 / n.sqrt(), "{x_name} and {y_name}: r = {r}");
        }
    }
}

#[test]
fn independent_bed_factors_average_out_in_the_systemic_resistance() {
    // The figure the spec's documentation quotes: the 42 systemic beds in parallel.
    let tables = anatomy::Tables::load().unwrap();
    let systemic: Vec<_> =
        tables.beds.iter().filter(|b| b.bed_type != "pulmonary" && !b.bed_type.starts_with("coronary")).collect();
    let baseline = 1.0 / systemic.iter().map(|b| 1.0 / b.r0_pa_s_m3).sum::<f64>();
    let sampler = Sampler::new(PopulationSpec::default()).unwrap();
    let ratios: Vec<f64> = (0..2000)
        .map(|index| {
            let s = sampler.sample(SEED, index).unwrap().subject;
            let conductance: f64 =
                systemic.iter().map(|b| 1.0 / (b.r0_pa_s_m3 * s.bed_scaling(&b.terminal).resistance)).sum();
            1.0 / conductance / baseline
        })
        .collect();
    let (mean, sd) = crate::common::moments(&ratios);
    println!("systemic beds in parallel: {} beds, resistance × {mean:.3} ± {:.1} %", systemic.len(), 100.0 * sd / mean);
    // The population's mean is the calibrated baseline's, less E[1/f] − 1 ≈ 0.2² of parallel beds.
    assert!((0.93..1.0).contains(&mean) && (0.02..0.1).contains(&(sd / mean)), "{mean} {sd}");
}
