//! The Pareto front of time against error: the configurations no other beats on both.

/// Indices of the points (time, error) on the front, both minimized, sorted by time. A point
/// is on it when no other point is at least as good in both and better in one; of identical
/// points only the first is.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
            .then(a.cmp(&b))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_only_undominated_points() {
        let pts = [
            (1.0, 0.5), // fastest
            (2.0, 0.6), // dominated by 0
            (3.0, 0.2),
            (3.0, 0.1), // same time, better: dominates 2
            (5.0, 0.1), // same error, slower: dominated by 3
            (9.0, 0.05),
            (f64::NAN, 0.0),
        ];
        assert_eq!(pareto_front(&pts), [0, 3, 5]);
    }

    #[test]
    fn identical_points_count_once_and_empty_is_empty() {
        assert_eq!(pareto_front(&[(1.0, 1.0), (1.0, 1.0)]), [0]);
        assert!(pareto_front(&[]).is_empty());
        assert_eq!(pareto_front(&[(2.0, 1.0), (1.0, 2.0)]), [1, 0]);
    }
}
