//! Farthest point sampling and ball query on point clouds (metres), deterministic: ties go to
//! the lowest index, so the same points give the same choice on every machine and thread count.

/// The squared distance between two points.
fn squared(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|c| (a[c] - b[c]) * (a[c] - b[c])).sum()
}

/// Indices of `count` points of `points` spread out by farthest point sampling: the first
/// point, then each time the point farthest from those chosen (the lowest index among equally
/// far ones). Fewer if `points` has fewer; the order is the order of choice.
pub fn farthest_point_sampling(points: &[[f32; 3]], count: usize) -> Vec<usize> {
    let count = count.min(points.len());
    let mut chosen = Vec::with_capacity(count);
    let mut nearest = vec![f32::INFINITY; points.len()];
    let mut next = 0;
    while chosen.len() < count {
        chosen.push(next);
        let newest = points[next];
        let mut farthest = (f32::NEG_INFINITY, 0);
        for (i, (p, d)) in points.iter().zip(nearest.iter_mut()).enumerate() {
            *d = d.min(squared(*p, newest));
            if *d > farthest.0 {
                farthest = (*d, i);
            }
        }
        next = farthest.1;
    }
    chosen
}

/// For each center, `k` indices of the points within `radius` of it (inclusive), in index
/// order; a neighbourhood of fewer than `k` repeats its first index to fill its `k` slots
/// (PointNet++'s grouping), and one with no point in reach holds the nearest point `k` times.
pub fn ball_query(
    points: &[[f32; 3]],
    centers: &[[f32; 3]],
    radius: f32,
    k: usize,
) -> Vec<Vec<usize>> {
    let reach = radius * radius;
    centers
        .iter()
        .map(|&center| {
            let mut group: Vec<usize> = (0..points.len())
                .filter(|&i| squared(points[i], center) <= reach)
                .take(k)
                .collect();
            if group.is_empty() {
                let nearest = (0..points.len()).min_by(|&a, &b| {
                    squared(points[a], center).total_cmp(&squared(points[b], center))
                });
                group.extend(nearest);
            }
            if let Some(&first) = group.first() {
                group.resize(k, first);
            }
            group
        })
        .collect()
}
