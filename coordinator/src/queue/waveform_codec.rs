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
