//! The hardware source's reads that ride through a bus's packet errors: the leader's
//! (its last reading kept for a few failed cycles) and the follower's telemetry (a failed
//! read counted, too many in a row an error).

use pfp_feetech::{TelemetryPoll, Verdict};

use super::{HardwareSource, MAX_LEADER_MISSES, MAX_TELEMETRY_FAILURES, lock};

impl HardwareSource {
    /// The leader's positions; a read that fails after its retries gives the last reading
    /// (the follower keeps its goals) up to [`MAX_LEADER_MISSES`] times in a row.
    pub(super) fn read_leader(&mut self) -> Option<anyhow::Result<[f64; 6]>> {
        let leader = self.leader.as_mut()?;
        Some(match leader.read_normalized() {
            Ok(goals) => {
                (self.leader_last, self.leader_misses) = (Some(goals), 0);
                Ok(goals)
            }
            Err(e) if e.is_retryable() && self.leader_misses < MAX_LEADER_MISSES => {
                match self.leader_last {
                    Some(last) => {
                        self.leader_misses += 1;
                        self.missed_leader_reads += 1;
                        tracing::debug!("leader read failed, its last reading kept: {e}");
                        Ok(last)
                    }
                    None => Err(anyhow::Error::new(e).context("reading the leader arm")),
                }
            }
            Err(e) => Err(anyhow::Error::new(e).context("reading the leader arm")),
        })
    }

    /// One telemetry read (the next motor); a halt verdict becomes an error, and so do
    /// [`MAX_TELEMETRY_FAILURES`] failed reads in a row (a single lost reply is only counted).
    pub(super) fn poll_telemetry(&mut self) -> anyhow::Result<()> {
        let mut arm = lock(&self.follower);
        let poll = arm.poll_telemetry();
        self.telemetry.grip_limited = arm.is_grip_limited();
        self.telemetry.protection = arm.protection().map(str::to_owned);
        drop(arm);
        let TelemetryPoll {
            motor,
            sample,
            verdict,
        } = match poll {
            Ok(p) => {
                self.telemetry_failures = 0;
                p
            }
            Err(e) if !e.is_fatal() && self.telemetry_failures + 1 < MAX_TELEMETRY_FAILURES => {
                self.telemetry_failures += 1;
                tracing::debug!("telemetry read failed: {e}");
                return Ok(());
            }
            Err(e) => return Err(anyhow::Error::new(e).context("reading the motors' telemetry")),
        };
        if sample.is_some() {
            self.telemetry.motors[motor] = sample;
        }
        match verdict {
            Verdict::Ok => {}
            Verdict::Warn(w) | Verdict::LimitGrip(w) => self.telemetry.warning = Some(w),
            Verdict::Halt(reason) => {
                anyhow::bail!("motor protection halted the arm: {reason}")
            }
        }
        Ok(())
    }
}
