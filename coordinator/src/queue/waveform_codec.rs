//! The stored form of a result's waveforms: every series as f32 little-endian (7 significant
//! digits, far below the model's own error), the bytes shuffled into four planes (the high bytes
//! of neighbouring samples are nearly equal, so they compress), then deflated.
//!
//! Layout before shuffling: for each site in order, pressure, flow, area, `samples` values each.

use std::io::{Read, Write};

use flate2::read::DeflateDecoder;
use flate2::write::DeflateEncoder;
use flate2::Compression;
use protocol::farm::{SiteWaveform, Waveforms};

/// The `encoding` column's value for this codec.
pub const ENCODING: &str = "f32le-shuffle4-deflate/1";

/// The compressed bytes of the waveforms (validated beforehand: equal lengths).
pub fn encode(waveforms: &Waveforms) -> Vec<u8> {
    let mut raw = Vec::with_capacity(waveforms.sites.len() * 3 * waveforms.samples * 4);
    for site in &waveforms.sites {
        for series in [&site.pressure_pa, &site.flow_m3_s, &site.area_m2] {
            raw.extend(series.iter().flat_map(|v| (*v as f32).to_le_bytes()));
        }
    }
    let values = raw.len() / 4;
    let mut shuffled = vec![0u8; raw.len()];
    for (i, bytes) in raw.chunks_exact(4).enumerate() {
        for (plane, byte) in bytes.iter().enumerate() {
            shuffled[plane * values + i] = *byte;
        }
    }
    let mut encoder = DeflateEncoder::new(Vec::new(), Compression::default());
    encoder.write_all(&shuffled).expect("deflating into memory cannot fail");
    encoder.finish().expect("deflating into memory cannot fail")
}

/// The waveforms back from their stored bytes.
pub fn decode(data: &[u8], sample_interval_s: f64, samples: usize, site_names: &[String]) -> Result<Waveforms, String> {
    let mut shuffled = Vec::new();
    DeflateDecoder::new(data).read_to_end(&mut shuffled).map_err(|e| format!("inflating the waveforms: {e}"))?;
    let values = site_names.len() * 3 * samples;
    if shuffled.len() != values * 4 {
        return Err(format!(
            "{} bytes of waveforms; {} sites × 3 × {samples} samples need {}",
            shuffled.len(),
            site_names.len(),
            values * 4
        ));
    }
    let value = |i: usize| {
        let bytes = [shuffled[i], shuffled[values + i], shuffled[2 * values + i], shuffled[3 * values + i]];
        f32::from_le_bytes(bytes) as f64
    };
    let series = |start: usize| (start..start + samples).map(value).collect::<Vec<f64>>();
    let sites = site_names
        .iter()
        .enumerate()
        .map(|(s, name)| SiteWaveform {
            name: name.clone(),
            pressure_pa: series((3 * s) * samples),
            flow_m3_s: series((3 * s + 1) * samples),
            area_m2: series((3 * s + 2) * samples),
        })
        .collect();
    Ok(Waveforms { sample_interval_s, samples, sites })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waveforms_round_trip_to_f32_precision_and_damaged_bytes_are_refused() {
        let series = |scale: f64| (0..300).map(|i| scale * (1.0 + (i as f64 * 0.05).sin() / 3.0)).collect::<Vec<_>>();
        let sites = ["left_carotid", "right_femoral"].map(|name| SiteWaveform {
            name: name.into(),
            pressure_pa: series(1.1e4),
            flow_m3_s: series(2e-6),
            area_m2: series(4e-5),
        });
        let waveforms = Waveforms { sample_interval_s: 1e-3, samples: 300, sites: sites.to_vec() };
        let data = encode(&waveforms);
        assert!(data.len() < 2 * 3 * 300 * 4, "{} bytes", data.len());
        let names = ["left_carotid".to_string(), "right_femoral".to_string()];
        let back = decode(&data, 1e-3, 300, &names).unwrap();
        for (a, b) in back.sites.iter().zip(&waveforms.sites) {
            assert_eq!(a.name, b.name);
            for (x, y) in a.pressure_pa.iter().zip(&b.pressure_pa).chain(a.area_m2.iter().zip(&b.area_m2)) {
                assert!(((x - y) / y).abs() < 1e-7, "{x} vs {y}");
            }
        }
        assert!(decode(&data, 1e-3, 301, &names).unwrap_err().contains("need"));
        assert!(decode(&data[..data.len() / 2], 1e-3, 300, &names).is_err());
    }
}
