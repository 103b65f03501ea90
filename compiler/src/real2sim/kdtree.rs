//! A static 3-D k-d tree for nearest-neighbour queries within a radius: ICP rebuilds one over
//! the visible mesh samples every iteration, so building must be cheap and the code must stay
//! fast without optimisation (the test profile does not optimise this crate).

/// Subtrees this small are scanned linearly: cheaper than descending further.
const LEAF_SIZE: usize = 8;

/// Points reordered into an implicit balanced tree: the node of a range is its middle element,
/// split along `axes[middle]`.
#[derive(Debug, Clone, Default)]
pub(crate) struct KdTree {
    points: Vec<[f64; 3]>,
    /// Index into the slice the tree was built from, for each reordered point.
    indices: Vec<u32>,
    axes: Vec<u8>,
}

impl KdTree {
    pub(crate) fn build(points: &[[f64; 3]]) -> Self {
        let mut entries: Vec<([f64; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (*p, i as u32))
            .collect();
        let mut axes = vec![0u8; entries.len()];
        build_range(&mut entries, &mut axes);
        Self {
            points: entries.iter().map(|e| e.0).collect(),
            indices: entries.iter().map(|e| e.1).collect(),
            axes,
        }
    }

    /// Up to `K` nearest points strictly closer than `max_distance`, nearest first, as
    /// (index in the build slice, squared distance); unused slots hold `u32::MAX`.
    pub(crate) fn nearest_k_within<const K: usize>(
        &self,
        query: [f64; 3],
        max_distance: f64,
    ) -> [(u32, f64); K] {
        let mut best = [(u32::MAX, max_distance * max_distance); K];
        self.search_k(0, self.points.len(), query, &mut best);
        best
    }

    fn search_k<const K: usize>(
        &self,
        lo: usize,
        hi: usize,
        query: [f64; 3],
        best: &mut [(u32, f64); K],
    ) {
        let offer = |i: usize, best: &mut [(u32, f64); K]| {
            let d2 = squared_distance(self.points[i], query);
            if d2 < best[K - 1].1 {
                // Insertion into a short sorted array.
                let mut slot = K - 1;
                while slot > 0 && best[slot - 1].1 > d2 {
                    best[slot] = best[slot - 1];
                    slot -= 1;
                }
                best[slot] = (self.indices[i], d2);
            }
        };
        if hi - lo <= LEAF_SIZE {
            for i in lo..hi {
                offer(i, best);
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let axis = self.axes[mid] as usize;
        offer(mid, best);
        let offset = query[axis] - self.points[mid][axis];
        let (near, far) = if offset < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search_k(near.0, near.1, query, best);
        if offset * offset < best[K - 1].1 {
            self.search_k(far.0, far.1, query, best);
        }
    }
}

fn build_range(entries: &mut [([f64; 3], u32)], axes: &mut [u8]) {
    if entries.len() <= LEAF_SIZE {
        return;
    }
    let axis = widest_axis(entries);
    let mid = entries.len() / 2;
    entries.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    axes[mid] = axis as u8;
    let (left, right) = entries.split_at_mut(mid);
    let (left_axes, right_axes) = axes.split_at_mut(mid);
    build_range(left, left_axes);
    build_range(&mut right[1..], &mut right_axes[1..]);
}

fn widest_axis(entries: &[([f64; 3], u32)]) -> usize {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (p, _) in entries {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let spread = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    if spread[0] >= spread[1] && spread[0] >= spread[2] {
        0
    } else if spread[1] >= spread[2] {
        1
    } else {
        2
    }
}

pub(crate) fn squared_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real2sim::rng::SplitMix64;

    #[test]
    fn matches_brute_force() {
        let mut rng = SplitMix64::new(3);
        let mut point = || [rng.next_f64(), rng.next_f64(), rng.next_f64() * 0.1];
        let points: Vec<[f64; 3]> = (0..1000).map(|_| point()).collect();
        let queries: Vec<[f64; 3]> = (0..200).map(|_| point()).collect();
        let tree = KdTree::build(&points);
        for q in queries {
            let brute = points
                .iter()
                .enumerate()
                .map(|(i, p)| (i as u32, squared_distance(*p, q)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .filter(|&(_, d2)| d2 < 0.05 * 0.05);
            let [found] = tree.nearest_k_within::<1>(q, 0.05);
            assert_eq!((found.0 != u32::MAX).then_some(found), brute);
        }
        assert_eq!(
            KdTree::build(&[]).nearest_k_within::<2>([0.0; 3], 1.0),
            [(u32::MAX, 1.0); 2]
        );
        let q = [0.5, 0.5, 0.05];
        let mut sorted: Vec<(u32, f64)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (i as u32, squared_distance(*p, q)))
            .collect();
        sorted.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert_eq!(
            tree.nearest_k_within::<4>(q, 1.0).to_vec(),
            sorted[..4].to_vec()
        );
    }
}
