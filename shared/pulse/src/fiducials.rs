//! Fiducial points of one beat and the pulse transit and arrival times built on them.
//!
//! Huttunen et al. (2019, §3 and Fig. 6) time a pulse by four points: the foot (valley before
//! the systolic upstroke; PTT_ff), the peak (PTT_p), the steepest rise (max dPPG/dt; PTT_D)
//! and the dicrotic notch (the peak of d²PPG/dt² in diastole; DAT). Definitions here, on a
//! beat whose samples start at the R-wave (t = 0):
//! - peak: the maximum of the beat;
//! - steepest rise: the maximum of the first derivative before the peak;
//! - foot: the valley the upstroke starts from — walking back from the steepest rise, the lowest
//!   point before the signal rises again by more than the noise (the paper's valley); not the
//!   beat's lowest point before the rise, which at high heart rates can be an earlier diastolic
//!   trough with a small wave between it and the upstroke (femoral PPGs of a pilot database:
//!   PTT 9 ms instead of ≈ 110 ms). The intersecting-tangent foot (the tangent at the steepest
//!   rise meets the level of the valley) is offered as well;
//! - dicrotic notch: the highest lobe of the second derivative between the peak and
//!   `max_ejection_s` after the foot (the notch follows the foot by the ejection time, which
//!   stays under 0.45 s at any heart rate), counted only where the decline resumes after it
//!   (the second derivative turns significantly negative again). A convex diastolic tail with
//!   no interruption of the decline is thus no notch. A lobe between two systolic peaks cannot
//!   be told from a notch without the ejection time: the peak starts the window for that reason.
//!
//! Numerics. Derivatives come from local least-squares quartics over 2m + 1 samples
//! (Savitzky–Golay); m = 2 is the exact five-point interpolant, i.e. fourth-order central
//! differences, the default for the solver's smooth 0.1 ms output. Each extremum of a series
//! (the signal, its first or second derivative) is refined by the same local quartic fitted to
//! the series' 2m + 1 values around the best sample, re-centred until the root of its
//! derivative lies within half a sample of the centre, so the timing error of a clean signal
//! falls as Δt⁴ (analytic pulses: 3e-9 ms at Δt = 0.1 ms, 5e-5 ms at 1 ms). White noise of
//! standard deviation σ is estimated from the median absolute fourth difference; it
//! propagates linearly to every estimate, and a located point carries its standard error
//! σ_t = σ(g′)/|g″|, counted only where |g″| > k σ(g″).
//!
//! Reliability is data: a point is [`Missing`] with its reason, never a guess.

use crate::local_fit::*;
use crate::ppg::{site_ppg, site_pressure, PpgError, Waveform};
use simulate::BeatRecord;

/// The timing points of a beat.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fiducial {
    Foot,
    TangentFoot,
    Peak,
    SteepestRise,
    DicroticNotch,
}

impl Fiducial {
    pub const ALL: [Fiducial; 5] =
        [Fiducial::Foot, Fiducial::Peak, Fiducial::SteepestRise, Fiducial::DicroticNotch, Fiducial::TangentFoot];

    /// Short name after the paper's subscripts: ff, p, d, dat, and tangent.
    pub fn name(self) -> &'static str {
        match self {
            Fiducial::Foot => "ff",
            Fiducial::Peak => "p",
            Fiducial::SteepestRise => "d",
            Fiducial::DicroticNotch => "dat",
            Fiducial::TangentFoot => "tangent",
        }
    }
}

/// A located point: its time after the R-wave and the standard error noise gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located {
    pub time_s: f64,
    pub standard_error_s: f64,
}

/// Why a point was not located. `detection_sigmas` (k) and the noise σ of each series set
/// every significance threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Missing {
    /// The first derivative never exceeds k σ before the peak: no systolic upstroke.
    NoUpstroke,
    /// The extremum lies on the boundary of its search window (or too close to the beat's ends
    /// to refine): it is the window's edge, not a turning point.
    AtWindowEdge,
    /// No lobe of the second derivative above k σ in the notch window is followed by a
    /// resumed decline (second derivative below −k σ): no notch, or noise hides it.
    NoNotch,
    /// Another candidate, separated by a significant excursion, is comparable: within k σ √2
    /// for extrema, at least `notch_ambiguity_ratio` of the notch lobe for the notch.
    Ambiguous { other_s: f64 },
    /// The standard error exceeds `max_standard_error_s`; infinite where the local quartic has
    /// no turning point near the best sample or its curvature there is not k σ clear of noise.
    TooNoisy { standard_error_s: f64 },
    /// A transit time whose reference, the aortic-valve opening, was not located.
    NoValveOpening,
}

impl Missing {
    /// A stable code for files.
    pub fn code(self) -> &'static str {
        match self {
            Missing::NoUpstroke => "no_upstroke",
            Missing::AtWindowEdge => "at_window_edge",
            Missing::NoNotch => "no_notch",
            Missing::Ambiguous { .. } => "ambiguous",
            Missing::TooNoisy { .. } => "too_noisy",
            Missing::NoValveOpening => "no_valve_opening",
        }
    }
}

pub type Found = Result<Located, Missing>;

/// The fiducial points of one beat, and the white-noise σ estimated from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Fiducials {
    pub foot: Found,
    pub tangent_foot: Found,
    pub peak: Found,
    pub steepest_rise: Found,
    pub dicrotic_notch: Found,
    pub noise_std: f64,
}

impl Fiducials {
    pub fn get(&self, fiducial: Fiducial) -> Found {
        match fiducial {
            Fiducial::Foot => self.foot,
            Fiducial::TangentFoot => self.tangent_foot,
            Fiducial::Peak => self.peak,
            Fiducial::SteepestRise => self.steepest_rise,
            Fiducial::DicroticNotch => self.dicrotic_notch,
        }
    }
}

/// Settings of the finder. The defaults suit the solver's noise-free 0.1 ms output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiducialOptions {
    /// Half-width of the smoothing quartics (0: the five-point interpolant, no smoothing).
    pub smoothing_half_width_s: f64,
    /// k: how many noise standard deviations make a feature significant.
    pub detection_sigmas: f64,
    /// Points with a larger standard error are [`Missing::TooNoisy`].
    pub max_standard_error_s: f64,
    /// The notch window ends this long after the foot: the longest ejection expected.
    pub max_ejection_s: f64,
    /// A second lobe of d²/dt² at least this fraction of the notch's makes it ambiguous.
    pub notch_ambiguity_ratio: f64,
}

impl Default for FiducialOptions {
    fn default() -> Self {
        FiducialOptions {
            smoothing_half_width_s: 0.0,
            detection_sigmas: 5.0,
            max_standard_error_s: 1.0e-4,
            max_ejection_s: 0.45,
            notch_ambiguity_ratio: 0.5,
        }
    }
}

/// Why the finder cannot run at all.
#[derive(Clone, Debug, PartialEq)]
pub enum FiducialError {
    BadOption {
        name: &'static str,
        value: f64,
    },
    /// The smoothing window leaves too few samples to search.
    TooShortForSmoothing {
        samples: usize,
        needed: usize,
    },
}

impl std::fmt::Display for FiducialError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FiducialError::BadOption { name, value } => write!(f, "fiducial option {name} cannot be {value}"),
            FiducialError::TooShortForSmoothing { samples, needed } => {
                write!(f, "{samples} samples are too few for the smoothing window ({needed} needed)")
            }
        }
    }
}

impl std::error::Error for FiducialError {}

fn check_options(options: &FiducialOptions) -> Result<(), FiducialError> {
    let checks = [
        ("smoothing_half_width_s", options.smoothing_half_width_s, options.smoothing_half_width_s >= 0.0),
        ("detection_sigmas", options.detection_sigmas, options.detection_sigmas >= 0.0),
        ("max_standard_error_s", options.max_standard_error_s, options.max_standard_error_s > 0.0),
        ("max_ejection_s", options.max_ejection_s, options.max_ejection_s > 0.0),
        ("notch_ambiguity_ratio", options.notch_ambiguity_ratio, (0.0..=1.0).contains(&options.notch_ambiguity_ratio)),
    ];
    match checks.iter().find(|(_, value, ok)| !(value.is_finite() && *ok)) {
        Some(&(name, value, _)) => Err(FiducialError::BadOption { name, value }),
        None => Ok(()),
    }
}

/// Locates the fiducial points of a beat (any units: a PPG, a pressure).
pub fn locate(waveform: &Waveform, options: &FiducialOptions) -> Result<Fiducials, FiducialError> {
    check_options(options)?;
    let finder = Finder::new(waveform, options)?;
    // Search windows hang on the discrete extrema; reliability is judged point by point.
    let peak_index = finder.argmax(&finder.signal, 0, finder.last());
    let peak = finder.extremum(&finder.signal, peak_index, (0, finder.last()), 1.0);
    let rise_index = finder.argmax(&finder.slope, 0, peak_index);
    if !(finder.slope.values[rise_index] > finder.detection_sigmas * finder.slope.point_std) {
        let missing = Err(Missing::NoUpstroke);
        return Ok(Fiducials {
            foot: missing,
            tangent_foot: missing,
            peak: peak.map(|p| p.located),
            steepest_rise: missing,
            dicrotic_notch: missing,
            noise_std: finder.noise_std,
        });
    }
    let steepest_rise = finder.extremum(&finder.slope, rise_index, (0, peak_index), 1.0);
    let (foot_index, valley_start) = finder.valley_before(rise_index);
    let foot = finder.extremum(&finder.signal, foot_index, (valley_start, rise_index), -1.0);
    let tangent_foot = finder.tangent_foot(&steepest_rise, &foot);
    let dicrotic_notch = finder.dicrotic_notch(peak_index, foot_index);
    Ok(Fiducials {
        foot: foot.map(|p| p.located),
        tangent_foot,
        peak: peak.map(|p| p.located),
        steepest_rise: steepest_rise.map(|p| p.located),
        dicrotic_notch,
        noise_std: finder.noise_std,
    })
}

/// Aortic-valve opening: the valley of the aortic-root inlet pressure before its upstroke,
/// found as the foot of that pressure waveform (the paper's reference for transit times).
pub fn valve_opening(root_pressure: &Waveform, options: &FiducialOptions) -> Result<Found, FiducialError> {
    Ok(locate(root_pressure, options)?.foot)
}

/// PTT = t_fiducial − t_AVO; standard errors add in quadrature.
pub fn transit_time(fiducial: Found, valve_opening: Found) -> Found {
    let point = fiducial?;
    let reference = valve_opening.map_err(|_| Missing::NoValveOpening)?;
    Ok(Located {
        time_s: point.time_s - reference.time_s,
        standard_error_s: point.standard_error_s.hypot(reference.standard_error_s),
    })
}

/// PAT = t_fiducial − t_R-wave, which is t_fiducial itself: a beat's samples start at its R-wave.
pub fn arrival_time(fiducial: Found) -> Found {
    fiducial
}

/// At most this many re-centrings of a refinement fit.
const RECENTRING_STEPS: usize = 8;

/// A series derived from the samples (the signal, its first or second derivative), over the
/// interior samples m..n−m, with the weights that made each value (for noise propagation).
struct Series {
    values: Vec<f64>,
    /// Weights on the raw samples k−m..k+m, scaled to the series' units.
    weights: Vec<f64>,
    /// Standard deviation of white noise carried into one value.
    point_std: f64,
}

/// A refined extremum: the located point and the series' value there.
#[derive(Clone, Copy, Debug)]
struct Extremum {
    located: Located,
    value: f64,
}

struct Finder {
    interval_s: f64,
    /// Smoothing half-width m: series index i is sample i + m.
    smoothing: usize,
    refinement: LocalQuartic,
    noise_std: f64,
    detection_sigmas: f64,
    max_standard_error_s: f64,
    max_ejection_s: f64,
    notch_ambiguity_ratio: f64,
    signal: Series,
    slope: Series,
    curvature: Series,
}

impl Finder {
    fn new(waveform: &Waveform, options: &FiducialOptions) -> Result<Finder, FiducialError> {
        let dt = waveform.interval_s();
        let smoothing = ((options.smoothing_half_width_s / dt).round() as usize).max(2);
        // Smoothing and refinement windows overlap by at most 2m, with 3 samples to search.
        let needed = smoothing.saturating_mul(4).saturating_add(3);
        if waveform.len() < needed {
            return Err(FiducialError::TooShortForSmoothing { samples: waveform.len(), needed });
        }
        let fit = LocalQuartic::new(smoothing);
        let noise_std = white_noise_std(waveform.samples());
        let series = |order: usize, scale: f64| {
            let weights: Vec<f64> = fit.rows[order].iter().map(|w| w * scale).collect();
            let values = waveform.samples().windows(weights.len()).map(|x| dot(x, &weights)).collect();
            let point_std = noise_std * norm(&weights);
            Series { values, weights, point_std }
        };
        Ok(Finder {
            interval_s: dt,
            smoothing,
            noise_std,
            detection_sigmas: options.detection_sigmas,
            max_standard_error_s: options.max_standard_error_s,
            max_ejection_s: options.max_ejection_s,
            notch_ambiguity_ratio: options.notch_ambiguity_ratio,
            signal: series(0, 1.0),
            slope: series(1, 1.0 / dt),
            curvature: series(2, 2.0 / (dt * dt)),
            refinement: fit,
        })
    }

    fn last(&self) -> usize {
        self.signal.values.len() - 1
    }

    fn time_s(&self, index: f64) -> f64 {
        (index + self.smoothing as f64) * self.interval_s
    }

    fn argmax(&self, series: &Series, low: usize, high: usize) -> usize {
        (low..=high).max_by(|&a, &b| series.values[a].total_cmp(&series.values[b])).unwrap_or(low)
    }

    /// The valley an upstroke starts from: walking back from `rise_index`, the lowest sample
    /// reached before the signal stands more than k σ above it (a wave before the valley, or
    /// the start of the beat); returns (valley, where the walk stopped).
    fn valley_before(&self, rise_index: usize) -> (usize, usize) {
        let values = &self.signal.values;
        let tolerance = self.detection_sigmas * self.signal.point_std;
        let (mut valley, mut j) = (rise_index, rise_index);
        while j > 0 {
            j -= 1;
            if values[j] < values[valley] {
                valley = j;
            } else if values[j] > values[valley] + tolerance {
                break;
            }
        }
        (valley, j)
    }

    /// The extremum of `series` (a maximum for sign +1, a minimum for −1) at the best sample
    /// `index` of the window, checked for edge, rival and noise, and refined.
    fn extremum(&self, series: &Series, index: usize, window: (usize, usize), sign: f64) -> Result<Extremum, Missing> {
        let r = self.refinement.half_width;
        if index == window.0 || index == window.1 || index < r || index + r > self.last() {
            return Err(Missing::AtWindowEdge);
        }
        let margin = self.detection_sigmas * series.point_std * std::f64::consts::SQRT_2;
        let height = |j: usize| sign * series.values[j];
        let right = rival(window.1.saturating_sub(index), height(index) - margin, margin, |step| height(index + step));
        let left = rival(index - window.0, height(index) - margin, margin, |step| height(index - step));
        if let Some(j) = right.map(|s| index + s).or(left.map(|s| index - s)) {
            return Err(Missing::Ambiguous { other_s: self.time_s(j as f64) });
        }
        let extremum = self.refine(series, index, sign);
        match extremum {
            Some(e) if e.located.standard_error_s <= self.max_standard_error_s => Ok(e),
            Some(e) => Err(Missing::TooNoisy { standard_error_s: e.located.standard_error_s }),
            None => Err(Missing::TooNoisy { standard_error_s: f64::INFINITY }),
        }
    }

    /// The turning point of the local quartic through the series around `index` (re-centred,
    /// each step within max(1, r/2) samples), and its standard error; None when there is none.
    fn refine(&self, series: &Series, index: usize, sign: f64) -> Option<Extremum> {
        let r = self.refinement.half_width;
        let reach = (r as f64 / 2.0).max(1.0);
        // Re-centre the fit on its turning point until that lies within half a sample of the
        // centre (a noisy series' best sample may sit off the smooth turning point).
        let mut centre = index;
        let mut fit = None;
        for _ in 0..RECENTRING_STEPS {
            let c = self.local_quartic(series, centre)?;
            let offset = turning_point(&|s| c.slope(s), sign, reach)?;
            let next = (centre as f64 + offset).round() as usize;
            fit = Some((c, offset));
            if offset.abs() <= 0.5 || next.abs_diff(index) > r {
                break;
            }
            centre = next;
        }
        let (c, offset) = fit?;
        let bend = c.bend(offset);
        if !(sign * bend < 0.0) {
            return None;
        }
        // Noise reaches p′ and p″ from the raw samples through the series' weights, then the
        // fit's. A turning point is a feature only where its curvature stands k σ clear of
        // noise; without that test noise that happens to sharpen a shallow extremum (or a lone
        // spike) would both shift it and make it look reliable.
        let slope_std = self.noise_std * norm(&convolve(&self.refinement.rows[1], &series.weights));
        let bend_std = 2.0 * self.noise_std * norm(&convolve(&self.refinement.rows[2], &series.weights));
        let standard_error_s = if bend.abs() > self.detection_sigmas * bend_std {
            slope_std / bend.abs() * self.interval_s
        } else {
            f64::INFINITY
        };
        let time_s = self.time_s(centre as f64 + offset);
        Some(Extremum { located: Located { time_s, standard_error_s }, value: c.value(offset) })
    }

    /// The local quartic through the series around `centre`, if the window fits.
    fn local_quartic(&self, series: &Series, centre: usize) -> Option<Quartic> {
        let r = self.refinement.half_width;
        let window = series.values.get(centre.checked_sub(r)?..=centre + r)?;
        Some(Quartic(std::array::from_fn(|a| dot(&self.refinement.rows[a], window))))
    }

    /// Where the tangent at the steepest rise meets the level of the foot. The steepest rise's
    /// own timing error does not move it to first order (the slope is stationary there).
    fn tangent_foot(&self, rise: &Result<Extremum, Missing>, foot: &Result<Extremum, Missing>) -> Found {
        let (rise, foot) = (rise.as_ref().map_err(|m| *m)?, foot.as_ref().map_err(|m| *m)?);
        let at = (rise.located.time_s / self.interval_s - self.smoothing as f64).round() as usize;
        let level_at_rise = self.value_at(&self.signal, at, rise.located.time_s).ok_or(Missing::AtWindowEdge)?;
        let slope = rise.value;
        let rise_height = level_at_rise - foot.value;
        let time_s = rise.located.time_s - rise_height / slope;
        let variance = 2.0 * self.signal.point_std.powi(2) + (rise_height / slope * self.slope.point_std).powi(2);
        let standard_error_s = variance.sqrt() / slope;
        if standard_error_s > self.max_standard_error_s {
            return Err(Missing::TooNoisy { standard_error_s });
        }
        Ok(Located { time_s, standard_error_s })
    }

    /// The series' local quartic around `index` evaluated at `time_s`.
    fn value_at(&self, series: &Series, index: usize, time_s: f64) -> Option<f64> {
        let s = time_s / self.interval_s - self.smoothing as f64 - index as f64;
        self.local_quartic(series, index).map(|c| c.value(s))
    }

    /// The dicrotic notch: see the module's definition.
    fn dicrotic_notch(&self, peak_index: usize, foot_index: usize) -> Found {
        let values = &self.curvature.values;
        let low = peak_index + 1;
        let ejection = (self.max_ejection_s / self.interval_s).round() as usize;
        let high = foot_index.saturating_add(ejection).min(self.last());
        if low >= high {
            return Err(Missing::AtWindowEdge);
        }
        let threshold = self.detection_sigmas * self.curvature.point_std;
        let lobes = lobes_above(&values[low..=high], threshold);
        let best = lobes
            .iter()
            .max_by(|a, b| values[low + a.1].total_cmp(&values[low + b.1]))
            .map(|lobe| (lobe.0, low + lobe.1))
            .ok_or(Missing::NoNotch)?;
        let (lobe_end, index) = (low + best.0, best.1);
        if !(lobe_end + 1..=self.last()).any(|j| values[j] < -threshold) {
            return Err(Missing::NoNotch);
        }
        let rival_level = (self.notch_ambiguity_ratio * values[index])
            .min(values[index] - self.detection_sigmas * self.curvature.point_std * std::f64::consts::SQRT_2);
        let rival = lobes.iter().map(|lobe| low + lobe.1).find(|&j| j != index && values[j] >= rival_level);
        if let Some(j) = rival {
            return Err(Missing::Ambiguous { other_s: self.time_s(j as f64) });
        }
        self.extremum(&self.curvature, index, (low, high), 1.0).map(|e| e.located)
    }
}

/// The first step (1..=steps) reaching a rival: a height of at least `level` that rises more
/// than `margin` above the lowest height passed since the candidate (a separate hump, not the
/// candidate's own shoulder wobbling about the level).
fn rival(steps: usize, level: f64, margin: f64, height: impl Fn(usize) -> f64) -> Option<usize> {
    let mut lowest = f64::INFINITY;
    for step in 1..=steps {
        let h = height(step);
        if h >= level && h - lowest > margin {
            return Some(step);
        }
        lowest = lowest.min(h);
    }
    None
}

/// Runs where the values exceed `threshold`: (last index, index of the run's maximum).
fn lobes_above(values: &[f64], threshold: f64) -> Vec<(usize, usize)> {
    let mut lobes = Vec::new();
    let mut current: Option<(usize, usize)> = None;
    for (j, &v) in values.iter().enumerate() {
        current = match (v > threshold, current) {
            (true, None) => Some((j, j)),
            (true, Some((_, best))) => Some((j, if v > values[best] { j } else { best })),
            (false, Some(lobe)) => {
                lobes.push(lobe);
                None
            }
            (false, None) => None,
        };
    }
    lobes.extend(current);
    lobes
}

/// The aortic-valve opening and the fiducials of each site's PPG in one beat.
#[derive(Clone, Debug, PartialEq)]
pub struct BeatTimings {
    pub valve_opening: Found,
    pub sites: Vec<(String, Fiducials)>,
}

/// Why a beat's timings cannot be computed at all.
#[derive(Clone, Debug, PartialEq)]
pub enum TimingError {
    Site(PpgError),
    Finder(FiducialError),
}

impl std::fmt::Display for TimingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TimingError::Site(e) => e.fmt(f),
            TimingError::Finder(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for TimingError {}

/// The valve opening from the `aortic_root` site's pressure and the fiducials of the PPG at
/// each named site.
pub fn beat_timings(beat: &BeatRecord, sites: &[&str], options: &FiducialOptions) -> Result<BeatTimings, TimingError> {
    let pressure = site_pressure(beat, "aortic_root").map_err(TimingError::Site)?;
    let valve_opening = valve_opening(&pressure, options).map_err(TimingError::Finder)?;
    let sites = sites
        .iter()
        .map(|&name| {
            let ppg = site_ppg(beat, name).map_err(TimingError::Site)?;
            Ok((name.to_string(), locate(&ppg, options).map_err(TimingError::Finder)?))
        })
        .collect::<Result<_, TimingError>>()?;
    Ok(BeatTimings { valve_opening, sites })
}

impl BeatTimings {
    /// (key, ms or the reason it is missing): `valve_opening_ms`, then per site and fiducial
    /// `{site}_pat_{name}_ms` and `{site}_ptt_{name}_ms` with the names of [`Fiducial::name`].
    pub fn entries(&self) -> Vec<(String, Result<f64, Missing>)> {
        let ms = |found: Found| found.map(|p| p.time_s * 1e3);
        let mut entries = vec![("valve_opening_ms".to_string(), ms(self.valve_opening))];
        for (site, fiducials) in &self.sites {
            for fiducial in Fiducial::ALL {
                let point = fiducials.get(fiducial);
                entries.push((format!("{site}_pat_{}_ms", fiducial.name()), ms(arrival_time(point))));
                entries
                    .push((format!("{site}_ptt_{}_ms", fiducial.name()), ms(transit_time(point, self.valve_opening))));
            }
        }
        entries
    }
}
