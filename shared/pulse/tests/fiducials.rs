//! Fiducial points and the synthetic PPG on analytic pulses with known answers.
//!
//! The pulses are sums of Gaussians on a decaying exponential (the previous beat's diastolic
//! tail), so every derivative is closed-form. The exact fiducials are found here
//! independently of the library: on a 1 µs grid, then by Newton's method on the analytic
//! derivatives, with the library's definitions (module comment of `pulse::fiducials`).

use pulse::fiducials::{
    arrival_time, locate, transit_time, valve_opening, Fiducial, FiducialError, FiducialOptions, Fiducials, Found,
    Located, Missing,
};
use pulse::ppg::{normalised, Waveform, WaveformError, MIN_SAMPLES};

const BEAT_S: f64 = 0.8;
const MS: f64 = 1e-3;

/// a · exp(−(t − μ)² / 2σ²).
#[derive(Clone, Copy)]
struct Gaussian {
    a: f64,
    mu: f64,
    sigma: f64,
}

/// B exp(−t/τ) + Σ Gaussians, shifted later by `shift_s`.
#[derive(Clone)]
struct Pulse {
    tail: f64,
    tau: f64,
    gaussians: Vec<Gaussian>,
    shift_s: f64,
}

impl Pulse {
    /// The n-th derivative at t (n ≤ 5), through the probabilists' Hermite polynomials.
    fn derivative(&self, n: usize, t: f64) -> f64 {
        let t = t - self.shift_s;
        let exponential = self.tail * (-1.0 / self.tau).powi(n as i32) * (-t / self.tau).exp();
        let hermite = |x: f64| match n {
            0 => 1.0,
            1 => x,
            2 => x * x - 1.0,
            3 => x * x * x - 3.0 * x,
            4 => x.powi(4) - 6.0 * x * x + 3.0,
            _ => x.powi(5) - 10.0 * x.powi(3) + 15.0 * x,
        };
        let gaussians: f64 = self
            .gaussians
            .iter()
            .map(|g| {
                let x = (t - g.mu) / g.sigma;
                g.a * (-1.0f64).powi(n as i32) * hermite(x) * (-0.5 * x * x).exp() / g.sigma.powi(n as i32)
            })
            .sum();
        exponential + gaussians
    }

    fn sampled(&self, interval_s: f64) -> Vec<f64> {
        let n = (BEAT_S / interval_s).round() as usize;
        (0..n).map(|k| self.derivative(0, k as f64 * interval_s)).collect()
    }

    fn ppg(&self, interval_s: f64) -> Waveform {
        normalised(&Waveform::new(interval_s, self.sampled(interval_s)).unwrap()).unwrap()
    }

    /// The extremum of derivative n (max for sign +1) on [low, high]: grid, then Newton.
    fn extremum(&self, n: usize, low: f64, high: f64, sign: f64) -> f64 {
        let step = 1e-6;
        let count = ((high - low) / step) as usize;
        let best = (0..=count)
            .map(|k| low + k as f64 * step)
            .max_by(|&a, &b| (sign * self.derivative(n, a)).total_cmp(&(sign * self.derivative(n, b))))
            .unwrap();
        let mut t = best;
        for _ in 0..50 {
            t -= self.derivative(n + 1, t) / self.derivative(n + 2, t);
        }
        assert!((t - best).abs() < 2.0 * step, "Newton wandered from {best} to {t}");
        t
    }

    /// The exact fiducials, as the library defines them.
    fn exact(&self) -> Exact {
        let end = BEAT_S - 0.01;
        let peak = self.extremum(0, 0.0, end, 1.0);
        let steepest_rise = self.extremum(1, 0.0, peak, 1.0);
        let foot = self.extremum(0, 0.0, steepest_rise, -1.0);
        let notch = self.extremum(2, peak, (foot + 0.45).min(end), 1.0);
        let tangent_foot = steepest_rise
            - (self.derivative(0, steepest_rise) - self.derivative(0, foot)) / self.derivative(1, steepest_rise);
        Exact { foot, tangent_foot, peak, steepest_rise, notch }
    }
}

struct Exact {
    foot: f64,
    tangent_foot: f64,
    peak: f64,
    steepest_rise: f64,
    notch: f64,
}

impl Exact {
    /// (name, found, exact) for each fiducial.
    fn pairs(&self, found: &Fiducials) -> [(&'static str, Found, f64); 5] {
        [
            ("foot", found.foot, self.foot),
            ("tangent foot", found.tangent_foot, self.tangent_foot),
            ("peak", found.peak, self.peak),
            ("steepest rise", found.steepest_rise, self.steepest_rise),
            ("dicrotic notch", found.dicrotic_notch, self.notch),
        ]
    }
}

/// Systolic wave, late-systolic reflection, incisura and dicrotic wave on the last beat's tail.
fn notched_pulse(shift_s: f64) -> Pulse {
    Pulse {
        tail: 0.3,
        tau: 0.25,
        gaussians: vec![
            Gaussian { a: 1.0, mu: 0.20, sigma: 0.035 },
            Gaussian { a: 0.45, mu: 0.29, sigma: 0.05 },
            Gaussian { a: -0.10, mu: 0.39, sigma: 0.008 },
            Gaussian { a: 0.15, mu: 0.43, sigma: 0.03 },
        ],
        shift_s,
    }
}

/// One wave on the tail: the decline after the peak is never interrupted.
fn notchless_pulse(shift_s: f64) -> Pulse {
    Pulse { tail: 0.3, tau: 0.25, gaussians: vec![Gaussian { a: 1.0, mu: 0.22, sigma: 0.05 }], shift_s }
}

/// SplitMix64 and Box–Muller: reproducible white noise without a dependency.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn gaussian(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn noisy(ppg: &Waveform, std: f64, seed: u64) -> Waveform {
    let mut noise = Noise(seed);
    Waveform::new(ppg.interval_s(), ppg.samples().iter().map(|y| y + std * noise.gaussian()).collect()).unwrap()
}

fn time_of(found: Found) -> f64 {
    found.unwrap_or_else(|m| panic!("missing: {m:?}")).time_s
}

#[test]
fn clean_pulses_at_0_1_and_1_ms_within_0_05_ms_at_any_sub_sample_offset() {
    for interval_s in [1e-4, 1e-3] {
        let mut worst = 0.0f64;
        for offset in [0.0, 0.37, 0.5, 0.81] {
            let pulse = notched_pulse(offset * interval_s);
            let exact = pulse.exact();
            let found = locate(&pulse.ppg(interval_s), &FiducialOptions::default()).unwrap();
            for (name, point, truth) in exact.pairs(&found) {
                let error = (time_of(point) - truth).abs();
                assert!(error <= 0.05 * MS, "{name} at Δt {interval_s}, offset {offset}: error {error:e} s");
                worst = worst.max(error);
            }
        }
        eprintln!("Δt = {interval_s} s: worst error {:.2e} ms", worst / MS);
    }
}

#[test]
fn the_designed_notch_is_where_the_pulse_says() {
    // Guards the test pulse itself: the notch sits at the incisura, after the late peak.
    let exact = notched_pulse(0.0).exact();
    assert!((exact.notch - 0.39).abs() < 0.005, "{}", exact.notch);
    assert!(exact.foot < exact.tangent_foot && exact.tangent_foot < exact.steepest_rise);
    assert!(exact.steepest_rise < exact.peak && exact.peak < exact.notch);
}

#[test]
fn a_pulse_without_a_notch_reports_it_missing() {
    for interval_s in [1e-4, 1e-3] {
        let pulse = notchless_pulse(0.3 * interval_s);
        let found = locate(&pulse.ppg(interval_s), &FiducialOptions::default()).unwrap();
        assert_eq!(found.dicrotic_notch, Err(Missing::NoNotch));
        let exact = pulse.exact();
        for (name, point, truth) in exact.pairs(&found).into_iter().filter(|p| p.0 != "dicrotic notch") {
            assert!((time_of(point) - truth).abs() <= 0.05 * MS, "{name}");
        }
    }
}

/// Noisy options: quartics over ±10 ms, points accepted up to 1 ms standard error.
fn noisy_options() -> FiducialOptions {
    FiducialOptions { smoothing_half_width_s: 10e-3, max_standard_error_s: 1e-3, ..FiducialOptions::default() }
}

#[test]
fn noisy_pulses_report_missing_or_right_never_wrong() {
    let clean = notched_pulse(0.37e-4);
    let exact = clean.exact();
    let ppg = clean.ppg(1e-4);
    let unsmoothed = FiducialOptions { max_standard_error_s: 1e-3, ..FiducialOptions::default() };
    for (std, seeds, options) in [
        (0.01, 0..20u64, noisy_options()),
        (0.05, 20..40u64, noisy_options()),
        (0.01, 40..60u64, unsmoothed),
        (0.05, 60..80u64, unsmoothed),
    ] {
        let mut located = 0;
        for seed in seeds {
            let found = locate(&noisy(&ppg, std, seed), &options).unwrap();
            assert!((found.noise_std / std - 1.0).abs() < 0.1, "noise estimate {}", found.noise_std);
            for (name, point, truth) in exact.pairs(&found) {
                match point {
                    Ok(Located { time_s, standard_error_s }) => {
                        located += 1;
                        let tolerance = 4.0 * standard_error_s + 0.1 * MS;
                        assert!(
                            (time_s - truth).abs() <= tolerance,
                            "{name}, noise {std}, seed {seed}: {time_s} vs {truth} (tolerance {tolerance})"
                        );
                    }
                    Err(
                        Missing::TooNoisy { .. } | Missing::Ambiguous { .. } | Missing::NoNotch | Missing::NoUpstroke,
                    ) => {}
                    Err(other) => panic!("{name}, noise {std}: unexpected {other:?}"),
                }
            }
        }
        eprintln!("noise {std}, smoothing {} ms: {located} of 100 points located", options.smoothing_half_width_s / MS);
        if std == 0.01 && options == noisy_options() {
            assert!(located >= 10, "the smoothed 1 % case should locate some points (the peak)");
        }
    }
}

#[test]
fn the_standard_error_matches_the_scatter_over_noise_realisations() {
    let ppg = notched_pulse(0.0).ppg(1e-4);
    let options = FiducialOptions { max_standard_error_s: 1.0, ..noisy_options() };
    let runs: Vec<Fiducials> = (100..140).map(|seed| locate(&noisy(&ppg, 0.001, seed), &options).unwrap()).collect();
    for (name, pick) in [
        ("steepest rise", (|f: &Fiducials| f.steepest_rise) as fn(&Fiducials) -> Found),
        ("foot", |f| f.foot),
        ("tangent foot", |f| f.tangent_foot),
    ] {
        let points: Vec<Located> = runs.iter().filter_map(|f| pick(f).ok()).collect();
        assert!(points.len() >= 25, "{name}: only {} located", points.len());
        let mean = points.iter().map(|p| p.time_s).sum::<f64>() / points.len() as f64;
        let scatter =
            (points.iter().map(|p| (p.time_s - mean).powi(2)).sum::<f64>() / (points.len() - 1) as f64).sqrt();
        let mut errors: Vec<f64> = points.iter().map(|p| p.standard_error_s).collect();
        errors.sort_by(f64::total_cmp);
        let reported = errors[errors.len() / 2];
        eprintln!("{name}: scatter {:.3} ms, reported {:.3} ms", scatter / MS, reported / MS);
        assert!((0.7..1.4).contains(&(reported / scatter)), "{name}: scatter {scatter:e}, reported {reported:e}");
    }
}

#[test]
fn twin_peaks_within_the_noise_are_ambiguous() {
    let twins = Pulse {
        tail: 0.0,
        tau: 1.0,
        gaussians: vec![Gaussian { a: 1.0, mu: 0.25, sigma: 0.03 }, Gaussian { a: 1.0, mu: 0.40, sigma: 0.03 }],
        shift_s: 0.0,
    };
    let found = locate(&noisy(&twins.ppg(1e-4), 0.01, 7), &noisy_options()).unwrap();
    assert!(matches!(found.peak, Err(Missing::Ambiguous { .. })), "{:?}", found.peak);
}

#[test]
fn two_comparable_notches_are_ambiguous() {
    let mut pulse = notched_pulse(0.0);
    pulse.gaussians.push(Gaussian { a: -0.10, mu: 0.33, sigma: 0.008 });
    let found = locate(&pulse.ppg(1e-4), &FiducialOptions::default()).unwrap();
    assert!(matches!(found.dicrotic_notch, Err(Missing::Ambiguous { .. })), "{:?}", found.dicrotic_notch);
    assert!(found.peak.is_ok() && found.foot.is_ok());
}

#[test]
fn unsmoothed_noise_is_too_noisy_or_hides_the_upstroke() {
    // Without smoothing, derivatives of white noise at 0.1 ms swamp the pulse's.
    let ppg = notched_pulse(0.0).ppg(1e-4);
    for (std, seed) in [(1e-4, 1), (1e-3, 2), (0.01, 3), (0.05, 4)] {
        let found = locate(&noisy(&ppg, std, seed), &FiducialOptions::default()).unwrap();
        assert!(matches!(found.peak, Err(Missing::TooNoisy { .. })), "{std}: {:?}", found.peak);
        assert!(matches!(found.steepest_rise, Err(Missing::TooNoisy { .. } | Missing::NoUpstroke)), "{std}");
        assert!(Fiducial::ALL.iter().all(|&f| found.get(f).is_err()), "{std}: {found:?}");
    }
}

#[test]
fn monotone_beats_have_no_upstroke_or_only_edges() {
    let falling: Vec<f64> = (0..800).map(|k| (-(k as f64) * 1e-3 / 0.3).exp()).collect();
    let found = locate(&Waveform::new(1e-3, falling).unwrap(), &FiducialOptions::default()).unwrap();
    assert_eq!(found.peak, Err(Missing::AtWindowEdge));
    for point in [found.foot, found.steepest_rise, found.dicrotic_notch, found.tangent_foot] {
        assert_eq!(point, Err(Missing::NoUpstroke));
    }
    let rising: Vec<f64> = (0..800).map(|k| (k as f64 * 1e-3).powi(2)).collect();
    let found = locate(&Waveform::new(1e-3, rising).unwrap(), &FiducialOptions::default()).unwrap();
    assert_eq!(found.peak, Err(Missing::AtWindowEdge));
    assert_eq!(found.foot, Err(Missing::AtWindowEdge));
    assert_eq!(found.dicrotic_notch, Err(Missing::AtWindowEdge));
}

#[test]
fn degenerate_inputs_are_errors_not_panics() {
    assert_eq!(Waveform::new(1e-4, vec![1.0; 5]), Err(WaveformError::TooShort { samples: 5, minimum: MIN_SAMPLES }));
    for interval_s in [0.0, -1e-4, f64::NAN, f64::INFINITY] {
        assert!(matches!(Waveform::new(interval_s, vec![1.0; 100]), Err(WaveformError::BadInterval { .. })));
    }
    let mut with_nan = vec![1.0; 100];
    with_nan[42] = f64::NAN;
    assert!(matches!(Waveform::new(1e-4, with_nan), Err(WaveformError::NonFinite { index: 42, .. })));
    let constant = Waveform::new(1e-4, vec![3.0; 100]).unwrap();
    assert_eq!(normalised(&constant), Err(WaveformError::Flat { value: 3.0 }));
    let found = locate(&constant, &FiducialOptions::default()).unwrap();
    assert_eq!(found.steepest_rise, Err(Missing::NoUpstroke));
    assert!(found.peak.is_err());
    let times: Vec<f64> = (0..100).map(|k| k as f64 * 1e-4 + if k == 60 { 1e-5 } else { 0.0 }).collect();
    assert_eq!(Waveform::from_times(&times, vec![0.0; 100]), Err(WaveformError::NonUniform { index: 60 }));
    let short = Waveform::new(1e-3, vec![0.0; 30]).unwrap();
    assert!(matches!(locate(&short, &noisy_options()), Err(FiducialError::TooShortForSmoothing { .. })));
    let bad = FiducialOptions { detection_sigmas: f64::NAN, ..FiducialOptions::default() };
    assert!(matches!(locate(&constant, &bad), Err(FiducialError::BadOption { name: "detection_sigmas", .. })));
}

#[test]
fn transit_and_arrival_times_are_measured_from_valve_opening_and_r_wave() {
    // A root pressure whose valley (the valve opening) is exactly the foot of the same pulse.
    let root = notchless_pulse(0.0);
    let opening =
        valve_opening(&Waveform::new(1e-4, root.sampled(1e-4)).unwrap(), &FiducialOptions::default()).unwrap();
    assert!((time_of(opening) - root.exact().foot).abs() < 0.05 * MS);
    let site = notched_pulse(0.0);
    let found = locate(&site.ppg(1e-4), &FiducialOptions::default()).unwrap();
    let ptt = time_of(transit_time(found.foot, opening));
    assert!((ptt - (site.exact().foot - root.exact().foot)).abs() < 0.1 * MS);
    assert_eq!(arrival_time(found.peak), found.peak);
    assert_eq!(transit_time(found.peak, Err(Missing::AtWindowEdge)), Err(Missing::NoValveOpening));
    assert_eq!(transit_time(Err(Missing::NoNotch), opening), Err(Missing::NoNotch));
}

/// The shape of a femoral PPG at a high heart rate in the pilot database (docs/results.md): the
/// previous beat's tail falls to a trough early in the beat, a small wave follows, and the
/// upstroke starts from the shallower valley after it. The foot is that valley — the one the
/// upstroke starts from — not the deeper trough before the small wave (which gave a femoral
/// PTT of 9 ms instead of ≈ 110 ms).
#[test]
fn the_foot_is_the_valley_the_upstroke_starts_from_not_an_earlier_trough() {
    let pulse = Pulse {
        tail: 0.3,
        tau: 0.02,
        gaussians: vec![
            Gaussian { a: 0.05, mu: 0.13, sigma: 0.02 },
            Gaussian { a: 1.0, mu: 0.30, sigma: 0.045 },
            Gaussian { a: 0.3, mu: 0.40, sigma: 0.05 },
        ],
        shift_s: 0.0,
    };
    let rise = pulse.extremum(1, 0.2, pulse.extremum(0, 0.2, 0.5, 1.0), 1.0);
    let trough = pulse.extremum(0, 0.02, 0.12, -1.0);
    let valley = pulse.extremum(0, 0.14, rise, -1.0);
    assert!(pulse.derivative(0, trough) < pulse.derivative(0, valley), "the test pulse needs the deeper trough first");
    for interval_s in [1e-4, 1e-3] {
        let found = locate(&pulse.ppg(interval_s), &FiducialOptions::default()).unwrap();
        let foot = time_of(found.foot);
        assert!((foot - valley).abs() <= 0.05 * MS, "Δt {interval_s}: foot at {foot} s, the valley at {valley} s");
        assert!(time_of(found.tangent_foot) > valley);
    }
}
