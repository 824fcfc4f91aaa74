//! How far the reported cycle is from the periodic state, for a run that stopped at `max_cycles`.
//!
//! A run's cycle figures (each ring's friction work and smallest film, the blow-by) approach their periodic
//! values cycle by cycle. Over the last three clean cycles (none after a liner-film jump) each figure is
//! taken as x_k = x* + r^k e, and Aitken's Δ² process gives its limit x* = x_3 + r/(1 − r) (x_3 − x_2)
//! with r = (x_3 − x_2)/(x_2 − x_1) (Aitken 1926). An alternating figure (r ≈ −1, a ring that flutters
//! between two states) gets the midpoint of its last two cycles. A figure that does not contract
//! (r > [`MAX_RATIO`], or a change after none) gives no estimate: the run's distance is then unknown.

/// Largest cycle-to-cycle ratio trusted as a contraction: closer to 1 the Δ² limit amplifies the noise of
/// the last change by r/(1 − r) > 19.
pub const MAX_RATIO: f64 = 0.95;

/// The periodic limits of a run's cycle figures.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicEstimate {
    /// The estimated periodic value of each figure, in the order of the history's rows.
    pub limits: Vec<f64>,
    /// Largest relative distance of the last cycle's figures from their limits.
    pub distance: f64,
}

/// The periodic limits from the figures of the last three clean cycles (`history[k]`: the figures of cycle
/// k, all of one length), or None with fewer than three cycles or a figure that does not contract. A
/// figure whose last change is at most its entry of `floors` (absent: 0) is settled: its own limit.
pub fn estimate(history: &[Vec<f64>], floors: &[f64]) -> Option<PeriodicEstimate> {
    let [.., x1, x2, x3] = history else {
        return None;
    };
    let mut limits = Vec::with_capacity(x3.len());
    let mut distance = 0.0f64;
    for (k, ((&a, &b), &c)) in x1.iter().zip(x2).zip(x3).enumerate() {
        let (d1, d2) = (b - a, c - b);
        let limit = if d2.abs() <= floors.get(k).copied().unwrap_or(0.0) {
            c
        } else {
            let r = d2 / d1;
            if !(r.is_finite() && (-1.0..=MAX_RATIO).contains(&r)) {
                return None;
            }
            c + d2 * r / (1.0 - r)
        };
        distance = distance.max((c - limit).abs() / limit.abs().max(1e-300));
        limits.push(limit);
    }
    Some(PeriodicEstimate { limits, distance })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometric_approach_gives_its_limit_and_distance() {
        // x_k = 5 + 0.6^k (-2) and y_k = 1e-6 (1 + (-0.5)^k 0.1): exact limits, exact distances
        let fig = |k: i32| vec![5.0 - 2.0 * 0.6f64.powi(k), 1e-6 * (1.0 + 0.1 * (-0.5f64).powi(k))];
        let h: Vec<Vec<f64>> = (1..=4).map(fig).collect();
        let e = estimate(&h, &[]).unwrap();
        assert!((e.limits[0] - 5.0).abs() < 1e-12 && (e.limits[1] - 1e-6).abs() < 1e-18);
        let d0 = 2.0 * 0.6f64.powi(4) / 5.0;
        let d1 = 0.1 * 0.5f64.powi(4);
        assert!((e.distance - d0.max(d1)).abs() < 1e-12, "{}", e.distance);
    }

    #[test]
    fn flutter_gives_the_midpoint_and_no_contraction_gives_none() {
        let e = estimate(&[vec![1.0], vec![1.01], vec![1.0]], &[]).unwrap();
        assert!((e.limits[0] - 1.005).abs() < 1e-15);
        // a steady drift (r = 1) and a growing one have no limit; a figure that starts to move after
        // standing still neither
        assert!(estimate(&[vec![1.0], vec![1.1], vec![1.2]], &[]).is_none());
        assert!(estimate(&[vec![1.0], vec![1.1], vec![1.3]], &[]).is_none());
        assert!(estimate(&[vec![1.0], vec![1.0], vec![1.3]], &[]).is_none());
        assert!(estimate(&[vec![1.0], vec![1.0]], &[]).is_none());
        // a figure that moved within its floor is settled
        assert_eq!(
            estimate(&[vec![1.0], vec![1.1], vec![1.105]], &[0.01]).unwrap().limits[0],
            1.105
        );
        // a figure at rest is its own limit
        assert_eq!(estimate(&[vec![2.0], vec![2.0], vec![2.0]], &[]).unwrap().distance, 0.0);
    }
}
