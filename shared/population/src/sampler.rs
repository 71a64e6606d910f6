//! One virtual subject from the [`PopulationSpec`]: the baseline [`Subject`] (its heart and
//! pressures are the population's means) perturbed as the paper's section 3 says, from streams
//! keyed by (study seed, subject index).
//!
//! Streams and order. Every parameter family has its own [`Stream`], keyed by (seed, index,
//! family tag, item), item being a segment's, valve's or bed's [`name_key`] (0 for a
//! subject-level variable). Adding a parameter later means a new family tag; no existing
//! draw moves. Within a stream the draws come in the order written below, and a redraw of a
//! non-physical value consumes further draws of that stream only. The families, in the order
//! [`Sampler::sample`] draws them:
//!
//! 1. subject level: a (lengths), the aortic and the other radius multipliers, α, β, γ, k2;
//! 2. per segment, tables order then the constructed ones (`anatomy::network_segments`: outflow
//!    tracts, coronary veins): b_ℓ, the radius b, the c0 factor;
//! 3. heart: HR (redrawn while < 50/min), σ then the pink-noise durations, P then each beat's
//!    E_max factor, each beat's τ factor c;
//! 4. valves (mitral, aortic, tricuspid, pulmonary): A_max, A_min, l_eff, K_vo, K_vc;
//! 5. beds, per terminal: the arterial then the venous compliance, the resistance; then, for a
//!    coronary bed, each layer's R1, R2, V0,1, V0,2 (subendocardial, midwall, subepicardial).
//!
//! Non-physical draws. A normal multiplier (or HR, σ) must be positive: a draw ≤ 0 is drawn
//! again from the same stream, up to [`MAX_ATTEMPTS`] times, then
//! [`SamplingError::NoPhysicalDraw`]. That truncates the normal at 0; with the paper's spreads
//! the nearest cut is α's, 4 SD below the mean, which shifts its mean by 3·10⁻⁵ and its SD by
//! 3·10⁻⁴ (relative; `tests/population/truncation.rs`). Also redrawn: a beat whose E_max factor
//! would put a chamber's E_max at or below its E_min (the atria's E_min/E_max = 0.6, 2.7 SD
//! below the mean at P = 15 %: mean 1.0017, SD 0.1477 instead of 1, 0.15), a beat sequence with
//! a non-positive duration, and a valve's closed area at or above its open area.

use anatomy::{BedScaling, CoronaryLayerScaling, SegmentScaling, Subject, Tables, VesselKind};
use circulation::lumped_models::{BeatSpec, ValveSpec};

use crate::pink_noise::{pink_noise, rescaled};
use crate::random::{name_key, Stream};
use crate::spec::{PopulationSpec, RelativeNormal};

/// The paper's mean factor on the reference resistances R̄0 (its 𝒩(1.2 R̄0, 20 %)), which the
/// calibrated baseline already holds: a bed's factor on the baseline is its draw ÷ this.
pub const PAPER_RESISTANCE_FACTOR: f64 = 1.2;

/// Draws a non-physical value may take before the sampler reports it.
pub const MAX_ATTEMPTS: u32 = 1000;

/// Samples of the pink-noise filter run before a subject's first beat (see
/// [`crate::pink_noise`]).
pub const PINK_NOISE_HISTORY: usize = 1024;

/// The family tags of the streams. Fixed forever: a new family takes a new number.
mod family {
    pub const LENGTH_COMMON: u64 = 1;
    pub const AORTIC_DIAMETER_COMMON: u64 = 2;
    pub const DIAMETER_COMMON: u64 = 3;
    pub const ARTERIAL_STIFFNESS: u64 = 4;
    pub const AORTIC_STIFFENING: u64 = 5;
    pub const OTHER_STIFFNESS: u64 = 6;
    pub const K2: u64 = 7;
    pub const LENGTH_SEGMENT: u64 = 8;
    pub const DIAMETER_SEGMENT: u64 = 9;
    pub const WAVE_SPEED_SEGMENT: u64 = 10;
    pub const HEART_RATE: u64 = 11;
    pub const BEAT_DURATIONS: u64 = 12;
    pub const CONTRACTILITY: u64 = 13;
    pub const ACTIVATION_TIME: u64 = 14;
    pub const VALVE: u64 = 15;
    pub const BED_COMPLIANCE: u64 = 16;
    pub const BED_RESISTANCE: u64 = 17;
    pub const CORONARY_LAYERS: u64 = 18;
}

/// Why no subject came out.
#[derive(Clone, Debug, PartialEq)]
pub enum SamplingError {
    /// The spec's problems, all of them.
    InvalidSpec(Vec<String>),
    /// The network tables did not load.
    Tables(String),
    /// A parameter drew only non-physical values `attempts` times in a row (a spec whose
    /// distribution puts almost no mass where the parameter is physical).
    NoPhysicalDraw { parameter: String, attempts: u32 },
}

impl std::fmt::Display for SamplingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SamplingError::InvalidSpec(problems) => write!(f, "invalid population spec: {}", problems.join("; ")),
            SamplingError::Tables(e) => write!(f, "the network tables: {e}"),
            SamplingError::NoPhysicalDraw { parameter, attempts } => {
                write!(f, "{parameter}: no physical value in {attempts} draws")
            }
        }
    }
}

impl std::error::Error for SamplingError {}

/// The subject-level variables the database stores beside the subject.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledVariables {
    /// a: the length multiplier common to every segment.
    pub length_common: f64,
    pub aortic_diameter_common: f64,
    pub diameter_common: f64,
    /// α, β, γ of the stiffness.
    pub arterial_stiffness: f64,
    pub aortic_stiffening: f64,
    pub other_stiffness: f64,
    /// The factor on every segment's k2.
    pub k2: f64,
    pub heart_rate_per_min: f64,
    /// σ of the beat durations (s).
    pub beat_duration_sd_s: f64,
    /// P: the beat-to-beat relative SD of E_max, in percent.
    pub contractility_percent: f64,
}

/// A sampled subject and the variables it was drawn from.
#[derive(Clone, Debug, PartialEq)]
pub struct VirtualSubject {
    pub subject: Subject,
    pub variables: SampledVariables,
}

/// A validated spec with the network's segment and bed lists, ready to sample many subjects.
#[derive(Clone, Debug)]
pub struct Sampler {
    spec: PopulationSpec,
    /// Tables order, then the outflow tracts (constructed by `anatomy`, not in the tables).
    segments: Vec<(String, VesselKind)>,
    beds: Vec<String>,
    coronary_beds: Vec<String>,
    baseline: Subject,
}

/// The subject `index` of the study `seed` (loads the tables: use a [`Sampler`] for many).
pub fn sample_subject(spec: &PopulationSpec, seed: u64, index: u64) -> Result<Subject, SamplingError> {
    Ok(Sampler::new(spec.clone())?.sample(seed, index)?.subject)
}

/// Redraws until `accept`, at most [`MAX_ATTEMPTS`] draws.
fn draw_until(
    stream: &mut Stream,
    parameter: impl FnOnce() -> String,
    mut draw: impl FnMut(&mut Stream) -> f64,
    accept: impl Fn(f64) -> bool,
) -> Result<f64, SamplingError> {
    for _ in 0..MAX_ATTEMPTS {
        let value = draw(stream);
        if accept(value) {
            return Ok(value);
        }
    }
    Err(SamplingError::NoPhysicalDraw { parameter: parameter(), attempts: MAX_ATTEMPTS })
}

/// A draw of a normal, redrawn while ≤ 0.
fn positive(stream: &mut Stream, d: &RelativeNormal, parameter: impl FnOnce() -> String) -> Result<f64, SamplingError> {
    draw_until(stream, parameter, |s| s.normal(d.mean, d.sd()), |v| v > 0.0)
}

impl Sampler {
    /// Checks the spec and loads the compiled-in tables.
    pub fn new(spec: PopulationSpec) -> Result<Sampler, SamplingError> {
        let tables = Tables::shared().map_err(SamplingError::Tables)?;
        Sampler::with_tables(spec, tables)
    }

    pub fn with_tables(spec: PopulationSpec, tables: &Tables) -> Result<Sampler, SamplingError> {
        Sampler::with_baseline(spec, tables, Subject::baseline())
    }

    /// A sampler that perturbs `baseline` (a study's [`Subject::baseline_with`] its calibration
    /// knobs) instead of [`Subject::baseline`]: its heart, pressures and bed scalings are the
    /// population's means.
    pub fn with_baseline(spec: PopulationSpec, tables: &Tables, baseline: Subject) -> Result<Sampler, SamplingError> {
        let problems = spec.problems();
        if !problems.is_empty() {
            return Err(SamplingError::InvalidSpec(problems));
        }
        let segments: Vec<(String, VesselKind)> = anatomy::network_segments(tables)
            .map_err(SamplingError::Tables)?
            .into_iter()
            .map(|s| (s.name, s.kind))
            .collect();
        Ok(Sampler {
            spec,
            segments,
            beds: tables.beds.iter().map(|b| b.terminal.clone()).collect(),
            coronary_beds: tables
                .beds
                .iter()
                .filter(|b| b.bed_type.starts_with("coronary"))
                .map(|b| b.terminal.clone())
                .collect(),
            baseline,
        })
    }

    pub fn spec(&self) -> &PopulationSpec {
        &self.spec
    }

    /// The segments the sampler scales, with their kinds, in draw order.
    pub fn segments(&self) -> &[(String, VesselKind)] {
        &self.segments
    }

    /// Subject `index` of the study `seed`: bit-identical for the same (spec, seed, index) on
    /// every machine (see [`crate::random`]). Each parameter family draws from its own stream,
    /// keyed by (seed, index, family, item), so the order of the steps below changes no draw.
    pub fn sample(&self, seed: u64, index: u64) -> Result<VirtualSubject, SamplingError> {
        let stream = |family: u64, item: u64| Stream::new(seed, index, family, item);
        // 1. Subject-level multipliers.
        let mut variables = self.subject_variables(&stream)?;
        let mut subject = self.baseline.clone();
        // 2. Segments.
        for (name, kind) in &self.segments {
            let scaling = self.segment_scaling(&variables, name, *kind, &stream)?;
            subject.segments.insert(name.clone(), scaling);
        }
        // 3. Heart.
        self.sample_beats(&mut subject, &mut variables, &stream)?;
        // 4. Valves.
        let valves = &mut subject.heart.valves;
        for (name, valve) in [
            ("mitral", &mut valves.mitral),
            ("aortic", &mut valves.aortic),
            ("tricuspid", &mut valves.tricuspid),
            ("pulmonary", &mut valves.pulmonary),
        ] {
            *valve = self.valve(valve, &mut stream(family::VALVE, name_key(name)), name)?;
        }
        // 5. Beds.
        for terminal in &self.beds {
            let scaling = self.bed_scaling(terminal, &stream)?;
            subject.beds.insert(terminal.clone(), scaling);
        }
        Ok(VirtualSubject { subject, variables })
    }

    /// The subject-level multipliers (the heart's are drawn with the beats).
    fn subject_variables(&self, stream: &impl Fn(u64, u64) -> Stream) -> Result<SampledVariables, SamplingError> {
        let spec = &self.spec;
        let subject_level = |family: u64, d: &RelativeNormal, name: &'static str| {
            positive(&mut stream(family, 0), d, || name.to_string())
        };
        Ok(SampledVariables {
            length_common: subject_level(family::LENGTH_COMMON, &spec.length_common, "length_common")?,
            aortic_diameter_common: subject_level(
                family::AORTIC_DIAMETER_COMMON,
                &spec.aortic_diameter_common,
                "aortic_diameter_common",
            )?,
            diameter_common: subject_level(family::DIAMETER_COMMON, &spec.diameter_common, "diameter_common")?,
            arterial_stiffness: subject_level(
                family::ARTERIAL_STIFFNESS,
                &spec.arterial_stiffness,
                "arterial_stiffness",
            )?,
            aortic_stiffening: stream(family::AORTIC_STIFFENING, 0)
                .uniform_between(spec.aortic_stiffening.low, spec.aortic_stiffening.high),
            other_stiffness: subject_level(family::OTHER_STIFFNESS, &spec.other_stiffness, "other_stiffness")?,
            k2: subject_level(family::K2, &spec.k2, "k2")?,
            heart_rate_per_min: 0.0,
            beat_duration_sd_s: 0.0,
            contractility_percent: 0.0,
        })
    }

    /// One bed's scaling. The paper draws R0 ~ 𝒩(1.2 R̄0, 20 %) to raise MS2015's low pressures;
    /// our baseline's resistances are already calibrated to the targets, so they are 1.2 R̄0 and
    /// each bed's factor on them is the draw ÷ 1.2 (mean 1 with the paper's spec).
    fn bed_scaling(&self, terminal: &str, stream: &impl Fn(u64, u64) -> Stream) -> Result<BedScaling, SamplingError> {
        let spec = &self.spec;
        let key = name_key(terminal);
        let mut compliance = stream(family::BED_COMPLIANCE, key);
        let arterial_compliance =
            positive(&mut compliance, &spec.bed_compliance, || format!("bed_compliance (arterial) of {terminal}"))?;
        let venous_compliance =
            positive(&mut compliance, &spec.bed_compliance, || format!("bed_compliance (venous) of {terminal}"))?;
        let resistance = positive(&mut stream(family::BED_RESISTANCE, key), &spec.bed_resistance, || {
            format!("bed_resistance of {terminal}")
        })? / PAPER_RESISTANCE_FACTOR;
        let mean = self.baseline.bed_scaling(terminal);
        let mut scaling = BedScaling {
            resistance: mean.resistance * resistance,
            arterial_compliance: mean.arterial_compliance * arterial_compliance,
            venous_compliance: mean.venous_compliance * venous_compliance,
            ..BedScaling::default()
        };
        if self.coronary_beds.iter().any(|c| c == terminal) {
            let mut s = stream(family::CORONARY_LAYERS, key);
            for layer in &mut scaling.coronary_layers {
                let mut next = || positive(&mut s, &spec.coronary_layer, || format!("coronary_layer of {terminal}"));
                *layer = CoronaryLayerScaling { r1: next()?, r2: next()?, v01: next()?, v02: next()? };
            }
        }
        Ok(scaling)
    }

    /// L = L̄ a b_ℓ; r0 = r̄0 × (aortic or other common factor) × b; k1, k3 × (αβ)² (aorta),
    /// α² (systemic and coronary arteries) or γ² (veins, pulmonary vessels, outflow tracts),
    /// times the segment's c0 factor squared (c0² ∝ k1 e^(k2 r0) + k3, so (1 + ε)² on k1 and
    /// k3 is exactly (1 + ε) on c0); k2 × the subject's factor.
    fn segment_scaling(
        &self,
        v: &SampledVariables,
        name: &str,
        kind: VesselKind,
        stream: &impl Fn(u64, u64) -> Stream,
    ) -> Result<SegmentScaling, SamplingError> {
        let spec = &self.spec;
        let key = name_key(name);
        let b = positive(&mut stream(family::LENGTH_SEGMENT, key), &spec.length_segment, || {
            format!("length_segment of {name}")
        })?;
        let radius_b = positive(&mut stream(family::DIAMETER_SEGMENT, key), &spec.diameter_segment, || {
            format!("diameter_segment of {name}")
        })?;
        let c0 = positive(&mut stream(family::WAVE_SPEED_SEGMENT, key), &spec.wave_speed_segment, || {
            format!("wave_speed_segment of {name}")
        })?;
        let (radius_common, stiffness_root) = match kind {
            VesselKind::Aorta => (v.aortic_diameter_common, v.arterial_stiffness * v.aortic_stiffening),
            VesselKind::SystemicArtery | VesselKind::CoronaryArtery => (v.diameter_common, v.arterial_stiffness),
            VesselKind::SystemicVein
            | VesselKind::PulmonaryArtery
            | VesselKind::PulmonaryVein
            | VesselKind::OutflowTract => (v.diameter_common, v.other_stiffness),
        };
        let wave_speed_factor = stiffness_root * c0;
        Ok(SegmentScaling {
            length: v.length_common * b,
            radius: radius_common * radius_b,
            stiffness: wave_speed_factor * wave_speed_factor,
            k2: v.k2,
        })
    }

    /// HR, σ and the beats: durations, E_max factors, τ factors. One E_max factor and one τ
    /// factor per beat, shared by the four chambers (the paper writes one E_fw^max and one c
    /// per pulse): what varies contraction from beat to beat — autonomic tone, the
    /// force–interval relation — acts on the whole heart, and independent left and right
    /// factors would add a beat-to-beat mismatch of the two outputs that the paper does not
    /// describe.
    fn sample_beats(
        &self,
        subject: &mut Subject,
        v: &mut SampledVariables,
        stream: &impl Fn(u64, u64) -> Stream,
    ) -> Result<(), SamplingError> {
        let spec = &self.spec;
        let minimum = spec.minimum_heart_rate_per_min;
        let hr = &spec.heart_rate_per_min;
        v.heart_rate_per_min = draw_until(
            &mut stream(family::HEART_RATE, 0),
            || "heart_rate_per_min".to_string(),
            |s| s.normal(hr.mean, hr.sd()),
            |h| h > 0.0 && h >= minimum,
        )?;
        let mut s = stream(family::BEAT_DURATIONS, 0);
        v.beat_duration_sd_s = positive(&mut s, &spec.beat_duration_sd_s, || "beat_duration_sd_s".to_string())?;
        let mean_duration = 60.0 / v.heart_rate_per_min;
        let mut durations = None;
        for _ in 0..MAX_ATTEMPTS {
            let noise = pink_noise(&mut s, PINK_NOISE_HISTORY, spec.beats);
            match rescaled(&noise, mean_duration, v.beat_duration_sd_s) {
                Some(d) if d.iter().all(|&t| t > 0.0 && t.is_finite()) => {
                    durations = Some(d);
                    break;
                }
                _ => {}
            }
        }
        let durations = durations
            .ok_or(SamplingError::NoPhysicalDraw { parameter: "beat durations".to_string(), attempts: MAX_ATTEMPTS })?;

        let mut s = stream(family::CONTRACTILITY, 0);
        let p = &spec.contractility_percent;
        v.contractility_percent = s.uniform_between(p.low, p.high);
        let sd = v.contractility_percent / 100.0;
        // The smallest factor that keeps every chamber's E_max above its E_min.
        let floor =
            subject.heart.chambers.iter().map(|c| c.min_elastance_pa_m3 / c.max_elastance_pa_m3).fold(0.0, f64::max);
        let mut elastance = Vec::with_capacity(spec.beats);
        for beat in 0..spec.beats {
            elastance.push(draw_until(
                &mut s,
                || format!("E_max factor of beat {}", beat + 1),
                |s| s.normal(1.0, sd),
                |e| e > floor,
            )?);
        }
        let mut s = stream(family::ACTIVATION_TIME, 0);
        let mut tau = Vec::with_capacity(spec.beats);
        for beat in 0..spec.beats {
            tau.push(positive(&mut s, &spec.activation_time, || format!("activation_time of beat {}", beat + 1))?);
        }

        // The first ventricular onset keeps the baseline's fraction of the first beat (0.2 s of
        // 0.8 s), so the atria, which contract 0.15 T earlier, still start after t = 0.
        let baseline = &self.baseline;
        let fraction = baseline.beats.first().map_or(0.25, |b| baseline.first_onset_s / b.duration_s);
        subject.first_onset_s = fraction * durations[0];
        subject.beats = (0..spec.beats)
            .map(|i| BeatSpec { duration_s: durations[i], elastance_scale: [elastance[i]; 4], tau_scale: [tau[i]; 4] })
            .collect();
        Ok(())
    }

    /// Each constant × its own 𝒩(1, 10 %) factor; the closed area (0 at baseline, so 0 always)
    /// is redrawn should it reach the open area.
    fn valve(&self, baseline: &ValveSpec, s: &mut Stream, name: &str) -> Result<ValveSpec, SamplingError> {
        let d = &self.spec.valve;
        let mut factor = |what: &str| positive(s, d, || format!("{what} of the {name} valve"));
        let max_area_m2 = baseline.max_area_m2 * factor("A_eff,max")?;
        let min_factor = draw_until(
            s,
            || format!("A_eff,min of the {name} valve"),
            |s| s.normal(d.mean, d.sd()),
            |f| f > 0.0 && baseline.min_area_m2 * f < max_area_m2,
        )?;
        let mut factor = |what: &str| positive(s, d, || format!("{what} of the {name} valve"));
        Ok(ValveSpec {
            max_area_m2,
            min_area_m2: baseline.min_area_m2 * min_factor,
            effective_length_m: baseline.effective_length_m * factor("l_eff")?,
            opening_rate_per_pa_s: baseline.opening_rate_per_pa_s * factor("K_vo")?,
            closing_rate_per_pa_s: baseline.closing_rate_per_pa_s * factor("K_vc")?,
        })
    }
}
