//! Statistics for evaluation summaries.

/// Wilson score interval at 95 % for `successes` out of `n` trials: `[low, high]`.
pub fn wilson95(successes: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let n = n as f64;
    let p = successes as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * ((p * (1.0 - p) + z * z / (4.0 * n)) / n).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_published_intervals() {
        // The seed's Table 1: 0.84 of 600 gives [0.81, 0.87].
        let [lo, hi] = wilson95(504, 600);
        assert!(
            (lo - 0.8088).abs() < 1e-3 && (hi - 0.8672).abs() < 1e-3,
            "{lo} {hi}"
        );
        assert!(wilson95(0, 100)[0].abs() < 1e-12);
        assert!((wilson95(0, 100)[1] - 0.037).abs() < 1e-3);
        assert_eq!(wilson95(0, 0), [0.0, 1.0]);
    }
}
