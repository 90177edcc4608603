//! Fault injection, parsed from `drop=0.05,corrupt=0.01,...`.

use std::time::Duration;

/// What goes wrong on the virtual bus. Probabilities apply to each status packet, except
/// `lose` (each request) and `miss_sync` (each servo's part of a SYNC_WRITE).
#[derive(Debug, Clone, PartialEq)]
pub struct Faults {
    /// A request lost on the wire: no servo sees it (a lost goal packet, a lost torque
    /// command).
    pub lose: f64,
    /// A servo misses its part of a SYNC_WRITE (noise on its bytes): it keeps its old
    /// value, and nothing tells the sender.
    pub miss_sync: f64,
    /// The USB adapter's latency: each answered request's replies reach the host this much
    /// later (FTDI-type adapters buffer for 16 ms by default).
    pub latency_ms: u64,
    /// Reply not sent.
    pub drop: f64,
    /// One byte of the reply flipped.
    pub corrupt: f64,
    /// Reply sent `late_ms` late.
    pub late: f64,
    pub late_ms: u64,
    /// This servo stops answering `dead_after` after start.
    pub dead: Option<u8>,
    pub dead_after: Duration,
    /// The whole bus is unplugged this long after start.
    pub unplug_after: Option<Duration>,
    /// Seed of the fault dice (runs are reproducible).
    pub seed: u64,
    /// This servo's shaft is blocked (a jam, or a gripper closed on an object): it pushes
    /// against it and loads up.
    pub stall: Option<u8>,
    /// This servo heats by `hot_rate` °C/s on top of its load (a failing motor).
    pub hot: Option<u8>,
    pub hot_rate: f64,
    /// Supply voltage with no load, volts; it sags 0.6 V per full-torque servo.
    pub supply_v: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Self {
            lose: 0.0,
            miss_sync: 0.0,
            latency_ms: 0,
            drop: 0.0,
            corrupt: 0.0,
            late: 0.0,
            late_ms: 80,
            dead: None,
            dead_after: Duration::ZERO,
            unplug_after: None,
            seed: 1,
            stall: None,
            hot: None,
            hot_rate: 5.0,
            supply_v: 12.0,
        }
    }
}

/// The fault rates a user's bus shows (`--faults typical`): an adapter with 4 ms of latency,
/// 1 % of replies dropped, 0.5 % damaged, 0.5 % of requests lost and 0.5 % of SYNC_WRITE
/// parts missed.
pub const TYPICAL: &str = "latency_ms=4,drop=0.01,corrupt=0.005,lose=0.005,miss_sync=0.005";
/// `--faults harsh`: the typical rates times four, the same latency.
pub const HARSH: &str = "latency_ms=4,drop=0.04,corrupt=0.02,lose=0.02,miss_sync=0.02";

/// A fault list that does not parse.
#[derive(Debug, thiserror::Error)]
#[error(
    "bad fault `{item}`: {reason} (known: the presets typical and harsh, lose, miss_sync, latency_ms, drop, corrupt, late, late_ms, dead, dead_after, unplug_after, seed, stall, hot, hot_rate, supply)"
)]
pub struct FaultsError {
    pub item: String,
    pub reason: String,
}

impl std::str::FromStr for Faults {
    type Err = FaultsError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut faults = Faults::default();
        // A preset stands for its list, and the items after it change it.
        let expanded: Vec<&str> = s
            .split(',')
            .map(str::trim)
            .flat_map(|item| match item {
                "typical" => TYPICAL.split(',').collect(),
                "harsh" => HARSH.split(',').collect(),
                other => vec![other],
            })
            .collect();
        for item in expanded.into_iter().filter(|i| !i.is_empty()) {
            let bad = |reason: &str| FaultsError {
                item: item.to_owned(),
                reason: reason.to_owned(),
            };
            let (key, value) = item
                .split_once('=')
                .ok_or_else(|| bad("expected key=value"))?;
            let number = || value.parse::<f64>().map_err(|_| bad("not a number"));
            let probability = || {
                number().and_then(|p| {
                    if (0.0..=1.0).contains(&p) {
                        Ok(p)
                    } else {
                        Err(bad("probability must be in 0..1"))
                    }
                })
            };
            let seconds = || {
                number().and_then(|s| {
                    Duration::try_from_secs_f64(s).map_err(|_| bad("not a duration in seconds"))
                })
            };
            match key {
                "lose" => faults.lose = probability()?,
                "miss_sync" => faults.miss_sync = probability()?,
                "latency_ms" => {
                    faults.latency_ms = value.parse().map_err(|_| bad("not a whole number"))?
                }
                "drop" => faults.drop = probability()?,
                "corrupt" => faults.corrupt = probability()?,
                "late" => faults.late = probability()?,
                "late_ms" => {
                    faults.late_ms = value.parse().map_err(|_| bad("not a whole number"))?
                }
                "dead" => faults.dead = Some(value.parse().map_err(|_| bad("not a servo id"))?),
                "dead_after" => faults.dead_after = seconds()?,
                "unplug_after" => faults.unplug_after = Some(seconds()?),
                "seed" => faults.seed = value.parse().map_err(|_| bad("not a whole number"))?,
                "stall" => faults.stall = Some(value.parse().map_err(|_| bad("not a servo id"))?),
                "hot" => faults.hot = Some(value.parse().map_err(|_| bad("not a servo id"))?),
                "hot_rate" => faults.hot_rate = number()?,
                "supply" => faults.supply_v = number()?,
                _ => return Err(bad("unknown fault")),
            }
        }
        Ok(faults)
    }
}

/// Small deterministic generator (xorshift64*) for the fault dice.
#[derive(Debug, Clone)]
pub struct Dice(u64);

impl Dice {
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn roll(&mut self, probability: f64) -> bool {
        probability > 0.0 && self.next_f64() < probability
    }

    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n.saturating_sub(1))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_list_parses() {
        let f: Faults = "drop=0.05, corrupt=0.01,dead=3,unplug_after=2.5,seed=9,hot=6,hot_rate=20"
            .parse()
            .unwrap();
        assert_eq!((f.hot, f.hot_rate, f.stall), (Some(6), 20.0, None));
        assert_eq!(f.drop, 0.05);
        assert_eq!(f.corrupt, 0.01);
        assert_eq!(f.dead, Some(3));
        assert_eq!(f.unplug_after, Some(Duration::from_millis(2500)));
        assert_eq!(f.seed, 9);
        let f: Faults = "lose=0.1,miss_sync=0.5,latency_ms=16".parse().unwrap();
        assert_eq!((f.lose, f.miss_sync, f.latency_ms), (0.1, 0.5, 16));
        assert_eq!("".parse::<Faults>().unwrap(), Faults::default());
    }

    #[test]
    fn the_presets_are_the_rates_users_see_and_four_times_them() {
        let typical: Faults = "typical".parse().unwrap();
        assert_eq!(
            (typical.latency_ms, typical.drop, typical.corrupt),
            (4, 0.01, 0.005)
        );
        assert_eq!((typical.lose, typical.miss_sync), (0.005, 0.005));
        let harsh: Faults = "harsh".parse().unwrap();
        assert_eq!(harsh.latency_ms, typical.latency_ms);
        for (h, t) in [
            (harsh.drop, typical.drop),
            (harsh.corrupt, typical.corrupt),
            (harsh.lose, typical.lose),
            (harsh.miss_sync, typical.miss_sync),
        ] {
            assert!((h - 4.0 * t).abs() < 1e-12, "{h} vs {t}");
        }
        let seeded: Faults = "typical,seed=9".parse().unwrap();
        assert_eq!((seeded.seed, seeded.drop), (9, 0.01));
    }

    #[test]
    fn bad_fault_lists_say_why() {
        assert!(
            "drop=2"
                .parse::<Faults>()
                .unwrap_err()
                .to_string()
                .contains("probability")
        );
        assert!(
            "wobble=1"
                .parse::<Faults>()
                .unwrap_err()
                .to_string()
                .contains("unknown fault")
        );
        assert!("drop".parse::<Faults>().is_err());
    }

    #[test]
    fn dice_hit_about_the_asked_rate() {
        let mut d = Dice::new(7);
        let hits = (0..100_000).filter(|_| d.roll(0.05)).count();
        assert!((4_000..6_000).contains(&hits), "{hits}");
    }
}
