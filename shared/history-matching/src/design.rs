//! Space-filling designs on the unit cube [0, 1]^d, and the map from a unit coordinate to a knob.

use crate::{generator, uniform};

/// One dimension of a design: a knob's range, on a linear or a logarithmic scale.
#[derive(Clone, Debug, PartialEq)]
pub struct Dimension {
    pub low: f64,
    pub high: f64,
    /// Equal steps of log(value) rather than of value (both ends then must be positive).
    pub logarithmic: bool,
}

impl Dimension {
    /// The value at unit coordinate `u` ∈ [0, 1].
    pub fn value(&self, u: f64) -> f64 {
        if self.logarithmic {
            (self.low.ln() + u * (self.high.ln() - self.low.ln())).exp()
        } else {
            self.low + u * (self.high - self.low)
        }
    }

    /// The unit coordinate of `value` (the inverse of [`Dimension::value`]).
    pub fn unit(&self, value: f64) -> f64 {
        if self.logarithmic {
            (value.ln() - self.low.ln()) / (self.high.ln() - self.low.ln())
        } else {
            (value - self.low) / (self.high - self.low)
        }
    }

    /// What is wrong with the range, if anything.
    pub fn problem(&self) -> Option<String> {
        if !(self.low.is_finite() && self.high.is_finite() && self.low < self.high) {
            return Some(format!("the range {} … {} is empty or not finite", self.low, self.high));
        }
        if self.logarithmic && self.low <= 0.0 {
            return Some(format!("a logarithmic range must be positive, got {} … {}", self.low, self.high));
        }
        None
    }
}

/// The smallest distance between two of the points.
pub fn minimum_distance(points: &[Vec<f64>]) -> f64 {
    let mut least = f64::INFINITY;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            least = least.min(distance(a, b));
        }
    }
    least
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// A Latin hypercube of `points` in `dimensions`: each dimension's n strata hold one point each,
/// at a random place within its stratum.
fn latin_hypercube(
    points: usize,
    dimensions: usize,
    generator: &mut random_streams::Xoshiro256StarStar,
) -> Vec<Vec<f64>> {
    let mut design = vec![vec![0.0; dimensions]; points];
    for d in 0..dimensions {
        let mut strata: Vec<usize> = (0..points).collect();
        for i in (1..points).rev() {
            let j = (uniform(generator) * (i + 1) as f64) as usize;
            strata.swap(i, j.min(i));
        }
        for (row, stratum) in design.iter_mut().zip(strata) {
            row[d] = (stratum as f64 + uniform(generator)) / points as f64;
        }
    }
    design
}

/// The Latin hypercube of `tries` random ones whose closest two points lie farthest apart
/// (maximin; Morris & Mitchell 1995 choose among such designs the same way). Deterministic for a
/// seed on every machine.
pub fn maximin_latin_hypercube(points: usize, dimensions: usize, seed: u64, tries: usize) -> Vec<Vec<f64>> {
    let mut generator = generator(seed, 1);
    let mut best = Vec::new();
    let mut best_distance = f64::NEG_INFINITY;
    for _ in 0..tries.max(1) {
        let design = latin_hypercube(points, dimensions, &mut generator);
        let least = minimum_distance(&design);
        if least > best_distance {
            best_distance = least;
            best = design;
        }
    }
    best
}

/// `count` of the candidates, chosen greedily so that each new one lies farthest from those
/// already chosen and from `existing` (the earlier waves' points): a second wave that fills the
/// non-implausible region rather than clustering. Returns indices into `candidates`.
pub fn maximin_subset(candidates: &[Vec<f64>], existing: &[Vec<f64>], count: usize) -> Vec<usize> {
    let mut nearest: Vec<f64> =
        candidates.iter().map(|c| existing.iter().map(|e| distance(c, e)).fold(f64::INFINITY, f64::min)).collect();
    let mut chosen = Vec::new();
    while chosen.len() < count.min(candidates.len()) {
        // With nothing chosen or existing yet, every distance is infinite: take the candidate
        // nearest the cube's centre, then spread from it.
        let next = if nearest.iter().all(|d| d.is_infinite()) {
            let centre = |c: &Vec<f64>| c.iter().map(|x| (x - 0.5).powi(2)).sum::<f64>();
            (0..candidates.len()).min_by(|&a, &b| centre(&candidates[a]).total_cmp(&centre(&candidates[b])))
        } else {
            (0..candidates.len()).filter(|i| !chosen.contains(i)).max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]))
        };
        let Some(next) = next else { break };
        chosen.push(next);
        for (i, c) in candidates.iter().enumerate() {
            nearest[i] = nearest[i].min(distance(c, &candidates[next]));
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_latin_hypercube_fills_every_stratum_once_and_maximin_spreads_it() {
        let design = maximin_latin_hypercube(40, 8, 29, 200);
        assert_eq!(design.len(), 40);
        for d in 0..8 {
            let mut strata: Vec<usize> = design.iter().map(|row| (row[d] * 40.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..40).collect::<Vec<_>>(), "dimension {d}");
        }
        assert_eq!(design, maximin_latin_hypercube(40, 8, 29, 200), "the same seed, the same design");
        let one = maximin_latin_hypercube(40, 8, 29, 1);
        assert!(minimum_distance(&design) > minimum_distance(&one));
    }

    #[test]
    fn dimensions_map_both_ways_and_bad_ranges_are_named() {
        let linear = Dimension { low: 2.0, high: 4.0, logarithmic: false };
        let log = Dimension { low: 1e-4, high: 1e-2, logarithmic: true };
        assert_eq!(linear.value(0.25), 2.5);
        assert!((log.value(0.5) - 1e-3).abs() < 1e-15);
        assert!((log.unit(log.value(0.3)) - 0.3).abs() < 1e-12 && (linear.unit(3.0) - 0.5).abs() < 1e-15);
        assert!(Dimension { low: 0.0, high: 1.0, logarithmic: true }.problem().unwrap().contains("positive"));
        assert!(Dimension { low: 1.0, high: 1.0, logarithmic: false }.problem().unwrap().contains("empty"));
        assert!(linear.problem().is_none());
    }

    #[test]
    fn a_maximin_subset_spreads_away_from_the_existing_points() {
        let candidates: Vec<Vec<f64>> = (0..11).map(|i| vec![i as f64 / 10.0]).collect();
        let chosen = maximin_subset(&candidates, &[vec![0.0]], 2);
        assert_eq!(chosen, vec![10, 5]);
        let mut spread = maximin_subset(&candidates, &[], 3);
        assert_eq!(spread[0], 5, "the centre first");
        spread.sort();
        assert_eq!(spread, vec![0, 5, 10]);
        assert!(maximin_subset(&candidates, &[], 20).len() == 11);
    }
}
