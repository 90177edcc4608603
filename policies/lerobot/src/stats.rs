//! Per-feature statistics as LeRobot stores them: min, max, mean, std, count and the
//! quantiles q01 … q99, per episode (episodes table) and over the data set (`stats.json`).

/// The quantiles LeRobot keeps, with their key names.
pub(crate) const QUANTILES: [(f64, &str); 5] = [
    (0.01, "q01"),
    (0.10, "q10"),
    (0.50, "q50"),
    (0.90, "q90"),
    (0.99, "q99"),
];

/// Statistics of one feature, one value per entry (per channel for images).
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    /// Samples behind the figures (frames; sampled frames for images).
    pub count: u64,
    /// One vector per entry of [`QUANTILES`].
    pub quantiles: [Vec<f64>; 5],
}

impl Stats {
    /// Exact statistics of `rows` (row-major, `dim` values per row). Quantiles interpolate
    /// linearly between order statistics (numpy's default).
    pub fn of_rows(rows: &[f64], dim: usize) -> Self {
        let n = rows.len().checked_div(dim).unwrap_or(0);
        let mut s = Self::empty(dim, n as u64);
        let mut column = Vec::with_capacity(n);
        for d in 0..dim {
            column.clear();
            column.extend((0..n).map(|r| rows[r * dim + d]));
            column.sort_by(f64::total_cmp);
            if n == 0 {
                continue;
            }
            let mean = column.iter().sum::<f64>() / n as f64;
            let var = column.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
            s.min[d] = column[0];
            s.max[d] = column[n - 1];
            s.mean[d] = mean;
            s.std[d] = var.sqrt();
            for (k, (q, _)) in QUANTILES.iter().enumerate() {
                s.quantiles[k][d] = interpolate(&column, *q);
            }
        }
        s
    }

    /// Statistics of 8-bit channels from one 256-bin histogram per channel, in [0, 1] (values
    /// divided by 255, as LeRobot normalises images); `count` is the number of sampled frames.
    pub fn of_histograms(histograms: &[[u64; 256]], count: u64) -> Self {
        let mut s = Self::empty(histograms.len(), count);
        for (c, h) in histograms.iter().enumerate() {
            let n: u64 = h.iter().sum();
            if n == 0 {
                continue;
            }
            let value = |bin: usize| bin as f64 / 255.0;
            let mean = h
                .iter()
                .enumerate()
                .map(|(b, &k)| value(b) * k as f64)
                .sum::<f64>()
                / n as f64;
            let var = h
                .iter()
                .enumerate()
                .map(|(b, &k)| (value(b) - mean).powi(2) * k as f64)
                .sum::<f64>()
                / n as f64;
            s.min[c] = value(h.iter().position(|&k| k > 0).unwrap_or(0));
            s.max[c] = value(h.iter().rposition(|&k| k > 0).unwrap_or(0));
            s.mean[c] = mean;
            s.std[c] = var.sqrt();
            for (k, (q, _)) in QUANTILES.iter().enumerate() {
                let rank = (q * (n - 1) as f64).round() as u64;
                let mut seen = 0;
                for (b, &k_b) in h.iter().enumerate() {
                    seen += k_b;
                    if seen > rank {
                        s.quantiles[k][c] = value(b);
                        break;
                    }
                }
            }
        }
        s
    }

    /// The statistics over several episodes: exact min, max, mean and (pooled) std; the
    /// quantiles are the count-weighted mean of the episodes' quantiles (as LeRobot does).
    pub fn aggregate(parts: &[Stats]) -> Option<Self> {
        let first = parts.first()?;
        let dim = first.mean.len();
        let total: u64 = parts.iter().map(|p| p.count).sum();
        let mut s = Self::empty(dim, total);
        let w = |p: &Stats| p.count as f64 / total.max(1) as f64;
        for d in 0..dim {
            s.min[d] = parts.iter().map(|p| p.min[d]).fold(f64::INFINITY, f64::min);
            s.max[d] = parts
                .iter()
                .map(|p| p.max[d])
                .fold(f64::NEG_INFINITY, f64::max);
            let mean: f64 = parts.iter().map(|p| w(p) * p.mean[d]).sum();
            let var: f64 = parts
                .iter()
                .map(|p| w(p) * (p.std[d].powi(2) + (p.mean[d] - mean).powi(2)))
                .sum();
            s.mean[d] = mean;
            s.std[d] = var.max(0.0).sqrt();
            for k in 0..QUANTILES.len() {
                s.quantiles[k][d] = parts.iter().map(|p| w(p) * p.quantiles[k][d]).sum();
            }
        }
        Some(s)
    }

    /// The values of statistic `k` of [`Self::named`]'s order (`count`, index 4, has none here).
    pub fn values(&self, k: usize) -> &[f64] {
        match k {
            0 => &self.min,
            1 => &self.max,
            2 => &self.mean,
            3 => &self.std,
            4 => &[],
            _ => &self.quantiles[k - 5],
        }
    }

    /// `(name, values)` for every statistic, `count` included, in LeRobot's key order.
    pub fn named(&self) -> Vec<(&'static str, Vec<f64>)> {
        let mut out = vec![
            ("min", self.min.clone()),
            ("max", self.max.clone()),
            ("mean", self.mean.clone()),
            ("std", self.std.clone()),
            ("count", vec![self.count as f64]),
        ];
        for (k, (_, name)) in QUANTILES.iter().enumerate() {
            out.push((name, self.quantiles[k].clone()));
        }
        out
    }

    /// The inverse of [`Self::named`] (used when resuming from the episodes table).
    pub fn from_named(get: impl Fn(&str) -> Option<Vec<f64>>) -> Option<Self> {
        let count = get("count")?.first().copied()? as u64;
        Some(Self {
            min: get("min")?,
            max: get("max")?,
            mean: get("mean")?,
            std: get("std")?,
            count,
            quantiles: [
                get("q01")?,
                get("q10")?,
                get("q50")?,
                get("q90")?,
                get("q99")?,
            ],
        })
    }

    fn empty(dim: usize, count: u64) -> Self {
        let z = vec![0.0; dim];
        Self {
            min: z.clone(),
            max: z.clone(),
            mean: z.clone(),
            std: z.clone(),
            count,
            quantiles: [z.clone(), z.clone(), z.clone(), z.clone(), z],
        }
    }
}

fn interpolate(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn rows_give_numpy_like_figures() {
        // Two columns: 0..=100 and its negation.
        let rows: Vec<f64> = (0..=100)
            .flat_map(|i| [f64::from(i), -f64::from(i)])
            .collect();
        let s = Stats::of_rows(&rows, 2);
        assert_eq!(s.count, 101);
        assert_eq!((s.min[0], s.max[0], s.mean[0]), (0.0, 100.0, 50.0));
        assert_eq!((s.min[1], s.max[1]), (-100.0, 0.0));
        assert!((s.quantiles[0][0] - 1.0).abs() < 1e-12);
        assert!((s.quantiles[4][1] + 1.0).abs() < 1e-12);
        assert!((s.std[0] - 29.154_759_474_226_5).abs() < 1e-9);
    }

    #[test]
    fn aggregate_of_halves_matches_the_whole() {
        let all: Vec<f64> = (0..200).map(|i| f64::from(i % 37) * 0.5).collect();
        let whole = Stats::of_rows(&all, 1);
        let parts = [Stats::of_rows(&all[..80], 1), Stats::of_rows(&all[80..], 1)];
        let agg = Stats::aggregate(&parts).unwrap();
        assert_eq!(agg.count, whole.count);
        assert!((agg.mean[0] - whole.mean[0]).abs() < 1e-12);
        assert!((agg.std[0] - whole.std[0]).abs() < 1e-12);
        assert_eq!((agg.min[0], agg.max[0]), (whole.min[0], whole.max[0]));
    }

    #[test]
    fn histograms_are_normalised_to_unit_range() {
        let mut h = [[0u64; 256]; 1];
        h[0][0] = 50;
        h[0][255] = 50;
        let s = Stats::of_histograms(&h, 3);
        assert_eq!((s.min[0], s.max[0], s.mean[0], s.count), (0.0, 1.0, 0.5, 3));
        assert!((s.std[0] - 0.5).abs() < 1e-12);
        assert_eq!(s.quantiles[2][0], 1.0);
    }
}
