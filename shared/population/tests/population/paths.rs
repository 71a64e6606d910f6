//! The sampled distances from the aortic valve to the paper's LCA and femoral sensors, against
//! the paper's 17.0 ± 1.8 cm and 88.9 ± 9.1 cm (section 3, "Vascular networks"). With a common
//! a ~ 𝒩(1, 10 %) the SD is ≈ 10 % of the mean (1.70, 8.90 cm), and the per-segment b ~
//! 𝒩(1, 2 %) adds only 0.2 and 0.65 cm in quadrature.

use anatomy::{Subject, Tables};
use population::{PopulationSpec, Sampler};
use ppg_sensors::{Sensor, LEFT_CAROTID, RIGHT_FEMORAL};

/// The distance (m) from the aortic valve (the inlet of `aortic_root`) to `sensor` in `subject`,
/// along `anatomy`'s arterial path, at the sensor's position in `ppg_sensors`' layout.
fn distance_m(tables: &Tables, subject: &Subject, sensor: Sensor) -> f64 {
    subject
        .path_length_m(tables, sensor.segment, sensor.position)
        .unwrap_or_else(|| panic!("no arterial path from the aortic root to {}", sensor.segment))
}

#[test]
fn the_baseline_distances_are_the_paper_s_means() {
    let tables = Tables::load().unwrap();
    let baseline = Subject::baseline();
    // tables' summary.csv: 17.04 cm and 89.0 cm (the paper: 17.0 and 88.9).
    let carotid = distance_m(&tables, &baseline, LEFT_CAROTID);
    let femoral = distance_m(&tables, &baseline, RIGHT_FEMORAL);
    assert!((carotid - 0.17035).abs() < 1e-9, "{carotid}");
    assert!((femoral - 0.89).abs() < 1e-9, "{femoral}");
    let path: Vec<&str> = tables.arterial_path("aortic_arch_1").unwrap().iter().map(|s| s.name.as_str()).collect();
    assert_eq!(path, ["aortic_root", "ascending_aorta_2", "ascending_aorta_3", "aortic_arch_1"]);
    assert!(baseline.path_length_m(&tables, "no_such_artery", 0.5).is_none());
}

#[test]
fn the_sensor_distances_match_the_paper_s() {
    let tables = Tables::load().unwrap();
    let sampler = Sampler::new(PopulationSpec::default()).unwrap();
    let subjects = 10_000;
    let (mut carotid, mut femoral) = (Vec::new(), Vec::new());
    for index in 0..subjects {
        let subject = sampler.sample(1905, index).unwrap().subject;
        carotid.push(100.0 * distance_m(&tables, &subject, LEFT_CAROTID));
        femoral.push(100.0 * distance_m(&tables, &subject, RIGHT_FEMORAL));
    }
    for (name, values, paper_mean, paper_sd) in
        [("LCA (0.65 L)", &carotid, 17.0, 1.8), ("RFem (0.5 L)", &femoral, 88.9, 9.1)]
    {
        let (mean, sd) = crate::common::moments(values);
        println!(
            "aortic valve → {name}: {mean:.2} ± {sd:.2} cm over {subjects} subjects (paper {paper_mean} ± {paper_sd})"
        );
        assert!((mean - paper_mean).abs() < 0.10 * paper_mean, "{name}: mean {mean}");
        assert!((sd - paper_sd).abs() < 0.30 * paper_sd, "{name}: SD {sd}");
    }
}
