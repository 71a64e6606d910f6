//! The non-implausible region, seen through many points of the unit cube, and its 2-D projections.

use crate::implausibility::NON_IMPLAUSIBLE;
use crate::{generator, uniform};

/// `points` uniform draws in the unit cube, keyed by `seed` (the same cloud on every machine).
pub fn sample_cube(points: usize, dimensions: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut generator = generator(seed, 2);
    (0..points).map(|_| (0..dimensions).map(|_| uniform(&mut generator)).collect()).collect()
}

/// The 2-D projection of the largest implausibility onto the plane of two knobs, on a grid of
/// cells over their unit square (Vernon et al. 2010's minimum-implausibility and optical-depth
/// plots). Cells run along `first` fastest: cell (i, j) is `j * grid + i`.
#[derive(Clone, Debug, PartialEq)]
pub struct PairMap {
    pub first: usize,
    pub second: usize,
    pub grid: usize,
    /// The least largest-implausibility of the points in each cell (None: no point fell in it).
    pub least: Vec<Option<f64>>,
    /// The share of each cell's points that are non-implausible (None: no point fell in it).
    pub non_implausible_share: Vec<Option<f64>>,
}

fn cell(u: f64, grid: usize) -> usize {
    ((u * grid as f64) as usize).min(grid - 1)
}

/// Every pair's map from points of the cube and each point's largest implausibility.
pub fn pair_maps(points: &[Vec<f64>], largest: &[f64], grid: usize) -> Vec<PairMap> {
    let dimensions = points.first().map_or(0, Vec::len);
    let grid = grid.max(1);
    let mut maps = Vec::new();
    for first in 0..dimensions {
        for second in first + 1..dimensions {
            let mut least = vec![None::<f64>; grid * grid];
            let mut counts = vec![(0usize, 0usize); grid * grid];
            for (point, &value) in points.iter().zip(largest) {
                let index = cell(point[second], grid) * grid + cell(point[first], grid);
                least[index] = Some(least[index].map_or(value, |l| l.min(value)));
                counts[index].0 += 1;
                counts[index].1 += usize::from(value <= NON_IMPLAUSIBLE);
            }
            let non_implausible_share =
                counts.iter().map(|&(all, good)| (all > 0).then(|| good as f64 / all as f64)).collect();
            maps.push(PairMap { first, second, grid, least, non_implausible_share });
        }
    }
    maps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_region_seen_in_its_projections() {
        // Non-implausible where the first coordinate is below 0.5, whatever the others.
        let points = sample_cube(4000, 3, 11);
        assert_eq!(points, sample_cube(4000, 3, 11));
        let largest: Vec<f64> = points.iter().map(|p| if p[0] < 0.5 { 1.0 } else { 2.0 + 10.0 * p[0] }).collect();
        let maps = pair_maps(&points, &largest, 10);
        assert_eq!(maps.len(), 3);
        let map = &maps[0];
        assert_eq!((map.first, map.second), (0, 1));
        for j in 0..10 {
            for i in 0..10 {
                let share = map.non_implausible_share[j * 10 + i].unwrap();
                let least = map.least[j * 10 + i].unwrap();
                if i < 5 {
                    assert_eq!((share, least), (1.0, 1.0));
                } else {
                    assert_eq!(share, 0.0);
                    assert!(least > 7.0);
                }
            }
        }
        // In the plane of the other two knobs every cell is half non-implausible, give or take.
        let other = &maps[2];
        assert!(other.non_implausible_share.iter().all(|s| (s.unwrap() - 0.5).abs() < 0.3));
    }
}
