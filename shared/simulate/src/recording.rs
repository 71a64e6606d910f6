//! Recording a run's last two beats at exact sample times: a snapshot of every site and chamber
//! at each network step, the last four kept, and every sample interpolated by the cubic through
//! them.

use circulation::{ProbePoint, Simulation};

use crate::record::BeatRecord;
use crate::sites::SITES;

/// What is recorded at one instant: every site's p, q, A, c, then the chambers' p, V, then the
/// aortic valve's flow.
pub(crate) struct Snapshot {
    probes: Vec<ProbePoint>,
    /// (coupling, position in its lumped values) of the chambers' pressure and volume and the
    /// aortic valve's flow.
    lumped: Vec<(usize, usize)>,
    scratch: Vec<(&'static str, f64)>,
}

pub(crate) const CHAMBERS: [&str; 4] = ["left_atrium", "left_ventricle", "right_atrium", "right_ventricle"];

impl Snapshot {
    fn new(simulation: &Simulation) -> Snapshot {
        let network = simulation.network();
        let probes = SITES
            .iter()
            .map(|site| {
                let segment = network.segment_id(site.segment).expect("every site's segment is in the tables");
                simulation.probe_point(segment, site.position)
            })
            .collect();
        let mut scratch = Vec::new();
        let mut locate = |label: &str, name: &str| {
            let coupling = simulation.coupling_index(label).expect("the closed loop has a heart and an aortic valve");
            simulation.coupling_lumped_values(coupling, &mut scratch);
            let position = scratch.iter().position(|(n, _)| *n == name).expect("the heart and valve record these");
            (coupling, position)
        };
        let mut lumped = Vec::new();
        for chamber in CHAMBERS {
            lumped.push(locate("component heart", &format!("{chamber}_pressure_pa")));
            lumped.push(locate("component heart", &format!("{chamber}_volume_m3")));
        }
        lumped.push(locate("component aortic_valve", "flow_m3_s"));
        Snapshot { probes, lumped, scratch }
    }

    /// The values now into `out` (cleared first).
    fn take(&mut self, simulation: &Simulation, out: &mut Vec<f64>) {
        out.clear();
        for probe in &self.probes {
            let sample = simulation.sample(probe);
            out.extend([sample.pressure_pa, sample.flow_m3_s, sample.area_m2, sample.wave_speed_m_s]);
        }
        let mut loaded = None;
        for &(coupling, position) in &self.lumped {
            if loaded != Some(coupling) {
                simulation.coupling_lumped_values(coupling, &mut self.scratch);
                loaded = Some(coupling);
            }
            out.push(self.scratch[position].1);
        }
    }
}

/// The last four snapshots (time, values), oldest first: samples between them are interpolated
/// by the cubic through all four. Linear interpolation would not do: a network step that does
/// not divide the recording interval puts each sample at another phase between two steps, and
/// the error Δt²f''/8 then changes from sample to sample, which the second derivative of the
/// PPG (the dicrotic notch) magnifies by 1/interval² (measured: notch timings moved by up to
/// 0.5 ms at Δt = 8.9·10⁻⁵ s); the cubic's error is of order Δt⁴f⁗.
#[derive(Default)]
pub(crate) struct SnapshotRing {
    times: Vec<f64>,
    values: Vec<Vec<f64>>,
}

impl SnapshotRing {
    /// Adds a snapshot, dropping the oldest of five; `fill` writes its values.
    fn push(&mut self, time: f64, fill: impl FnOnce(&mut Vec<f64>)) {
        let mut values = if self.values.len() == 4 {
            self.times.remove(0);
            self.values.remove(0)
        } else {
            Vec::new()
        };
        fill(&mut values);
        self.times.push(time);
        self.values.push(values);
    }

    fn is_full(&self) -> bool {
        self.times.len() == 4
    }

    /// Value `k` at time `t` by the Lagrange polynomial through the snapshots held (cubic when
    /// full).
    fn at(&self, k: usize, t: f64) -> f64 {
        let n = self.times.len();
        let mut sum = 0.0;
        for i in 0..n {
            let mut basis = 1.0;
            for j in 0..n {
                if i != j {
                    basis *= (t - self.times[j]) / (self.times[i] - self.times[j]);
                }
            }
            sum += basis * self.values[i][k];
        }
        sum
    }
}

/// The two recorded beats' sample times: the beat before the last (its aortic pressure alone,
/// for the summary's beat-to-beat check) and the last, each from its R-wave.
pub(crate) struct SampleTimes {
    previous_start: f64,
    last_start: f64,
    interval: f64,
    samples_previous: usize,
    total: usize,
}

impl SampleTimes {
    pub fn new(previous_start: f64, last_start: f64, last_duration: f64, interval: f64) -> SampleTimes {
        let samples_previous = ((last_start - previous_start) / interval).floor() as usize;
        let samples_last = (last_duration / interval).floor() as usize;
        SampleTimes { previous_start, last_start, interval, samples_previous, total: samples_previous + samples_last }
    }

    fn at(&self, k: usize) -> f64 {
        if k < self.samples_previous {
            self.previous_start + k as f64 * self.interval
        } else {
            self.last_start + (k - self.samples_previous) as f64 * self.interval
        }
    }
}

/// The recording in progress: the last four steps' snapshots and every sample interpolated from
/// them so far.
pub(crate) struct Recording {
    times: SampleTimes,
    record: BeatRecord,
    previous_beat: Vec<f64>,
    /// Made when recording starts, after any change of mesh (its probes are the mesh's).
    snapshot: Option<Snapshot>,
    ring: SnapshotRing,
    next: usize,
}

impl Recording {
    pub fn new(times: SampleTimes, record: BeatRecord) -> Recording {
        Recording { times, record, previous_beat: Vec::new(), snapshot: None, ring: SnapshotRing::default(), next: 0 }
    }

    /// After a change of mesh: the snapshots held stay samples of the same solution (the
    /// interpolation takes any spacing), but the next snapshot must use the new mesh's probes.
    pub fn forget_probes(&mut self) {
        self.snapshot = None;
    }

    /// The last beat and the beat before the last's aortic pressure, every sample emitted.
    pub fn finish(mut self) -> (BeatRecord, Vec<f64>) {
        self.emit(f64::INFINITY);
        (self.record, self.previous_beat)
    }

    /// Takes the simulation's state at `now` into the ring; with four snapshots t0 < t1 < t2 <
    /// t3, the samples before t2 are interpolated by their cubic (the first four also take those
    /// before t1).
    pub fn take(&mut self, simulation: &Simulation, now: f64) {
        let snapshot = self.snapshot.get_or_insert_with(|| Snapshot::new(simulation));
        self.ring.push(now, |values| snapshot.take(simulation, values));
        if self.ring.is_full() {
            self.emit(self.ring.times[2]);
        }
    }

    /// Every sample due at or before `until`, interpolated from the ring.
    fn emit(&mut self, until: f64) {
        let (ring, record) = (&self.ring, &mut self.record);
        while self.next < self.times.total && self.times.at(self.next) <= until {
            let t = self.times.at(self.next);
            let value = |k: usize| ring.at(k, t);
            if self.next < self.times.samples_previous {
                self.previous_beat.push(value(0));
            } else {
                for (s, site) in record.sites.iter_mut().enumerate() {
                    site.pressure_pa.push(value(4 * s));
                    site.flow_m3_s.push(value(4 * s + 1));
                    site.area_m2.push(value(4 * s + 2));
                    site.wave_speed_m_s.push(value(4 * s + 3));
                }
                let offset = 4 * record.sites.len();
                for (c, chamber) in record.chambers.iter_mut().enumerate() {
                    chamber.pressure_pa.push(value(offset + 2 * c));
                    chamber.volume_m3.push(value(offset + 2 * c + 1));
                }
                record.aortic_valve_flow_m3_s.push(value(offset + 2 * record.chambers.len()));
            }
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ring_interpolates_a_cubic_exactly_between_unevenly_spaced_steps() {
        let f = |t: f64| 2.0 - 3.0 * t + 0.5 * t * t - 4.0 * t * t * t;
        let mut ring = SnapshotRing::default();
        for t in [0.0, 0.13, 0.2, 0.41] {
            ring.push(t, |values| {
                values.clear();
                values.push(f(t));
            });
        }
        assert!(ring.is_full());
        for t in [0.05, 0.15, 0.3, 0.4] {
            assert!((ring.at(0, t) - f(t)).abs() < 1e-13, "at {t}");
        }
        // A fifth snapshot drops the first.
        ring.push(0.5, |values| {
            values.clear();
            values.push(f(0.5));
        });
        assert_eq!(ring.times, vec![0.13, 0.2, 0.41, 0.5]);
    }
}
