//! A new arm's first look, torque off and nothing written, shared by `pfp check-arm` and the
//! app's Check arm window: each joint against its calibrated range, the calibration its
//! servos hold (the other arm's: swapped ports), the supply against the arm's rating, heat.

use std::path::Path;

use anyhow::Context as _;
use pfp_feetech::inspect::{self, JointReading};
use pfp_feetech::{ArmRole, Bus, BusConfig, Calibration, SerialTransport};

/// How far outside its range a joint may rest (the driver's torque-on slack).
const SLACK_TICKS: i32 = pfp_feetech::arm::TORQUE_ON_RANGE_SLACK_TICKS;

/// One reading and what is wrong with it.
#[derive(Debug, Clone)]
pub struct ArmCheck {
    pub readings: [JointReading; 6],
    pub problems: Vec<String>,
}

impl ArmCheck {
    /// Each joint as a line: ticks, degrees from mid-range, range, volts, °C, torque.
    pub fn lines(&self, calibration: &Calibration) -> Vec<String> {
        self.readings
            .iter()
            .filter_map(|r| {
                let c = calibration.motors.get(r.name)?;
                let mid = f64::from(c.range_min + c.range_max) / 2.0;
                let degrees = (f64::from(r.position) - mid) * 360.0 / 4095.0;
                let (v, t) = r
                    .telemetry
                    .map_or((f64::NAN, f64::NAN), |t| (t.voltage_v, t.temperature_c));
                Some(format!(
                    "{:<14} {:>5} ticks {:>+7.1}°  range {}..{}  {:>4.1} V  {:>3.0} °C{}",
                    r.name,
                    r.position,
                    degrees,
                    c.range_min,
                    c.range_max,
                    v,
                    t,
                    if r.torque_on { "  TORQUE ON" } else { "" }
                ))
            })
            .collect()
    }
}

/// An arm's bus opened for checking (nothing is written to it).
pub struct ArmChecker {
    bus: Bus,
    pub role: ArmRole,
    pub calibration: Calibration,
    other: Option<Calibration>,
    supply_v: f64,
}

impl std::fmt::Debug for ArmChecker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmChecker")
            .field("role", &self.role)
            .finish_non_exhaustive()
    }
}

impl ArmChecker {
    /// Opens `port` and checks that six STS3215 answer. `other` is the other arm's
    /// calibration (to recognise swapped ports); `supply_v` the arm's rating.
    pub fn open(
        port: &str,
        role: ArmRole,
        calibration: &Path,
        other: Option<Calibration>,
        supply_v: Option<f64>,
        latency_ms: Option<u64>,
    ) -> anyhow::Result<Self> {
        let calibration = Calibration::load(calibration)?;
        let transport = SerialTransport::open(port, pfp_feetech::registers::DEFAULT_BAUD)?;
        let mut bus = Bus::new(
            Box::new(transport),
            BusConfig {
                latency: pfp_feetech::Latency::from_ms(latency_ms),
                ..BusConfig::default()
            },
        );
        // The servos' return delay is whatever they hold: the window keeps the most for it.
        bus.fit_latency(&pfp_feetech::so101::IDS)
            .with_context(|| format!("on {port}"))?;
        pfp_feetech::arm::check_motors(&mut bus).with_context(|| format!("on {port}"))?;
        Ok(Self {
            bus,
            role,
            calibration,
            other,
            supply_v: supply_v.unwrap_or_else(|| inspect::nominal_supply_v(role)),
        })
    }

    /// One reading of every joint, and its problems.
    pub fn read(&mut self) -> anyhow::Result<ArmCheck> {
        let readings = inspect::read_arm(&mut self.bus)?;
        let problems = problems(
            self.role,
            &readings,
            &self.calibration,
            self.other.as_ref(),
            self.supply_v,
        );
        Ok(ArmCheck { readings, problems })
    }
}

fn problems(
    role: ArmRole,
    readings: &[JointReading; 6],
    calibration: &Calibration,
    other: Option<&Calibration>,
    supply_v: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    if !inspect::holds(readings, calibration) {
        let other_role = match role {
            ArmRole::Follower => "leader",
            ArmRole::Leader => "follower",
        };
        if other.is_some_and(|o| inspect::holds(readings, o)) {
            out.push(format!(
                "the servos hold the {other_role}'s calibration: this looks like the \
                 {other_role} arm, so the ports may be swapped (USB ports can change names \
                 between plug-ins; see `pfp find-port`)"
            ));
        } else {
            out.push(
                "the servos hold other offsets or limits than the calibration file: a run \
                 would write the file to them; if this is the right arm, calibrate it again \
                 (`pfp calibrate`)"
                    .into(),
            );
        }
    }
    for (name, position, min, max) in inspect::out_of_range(readings, calibration, SLACK_TICKS) {
        out.push(format!(
            "{name} rests at {position} ticks, outside its range {min}..{max}: torque on would \
             be refused (the servo would jump to the range end); move it into range by hand"
        ));
    }
    let lowest = readings
        .iter()
        .filter_map(|r| r.telemetry.map(|t| t.voltage_v))
        .reduce(f64::min);
    if let Some(v) = lowest
        && (v < 0.8 * supply_v || v > 1.25 * supply_v)
    {
        out.push(format!(
            "the supply reads {v:.1} V, the {} is rated {supply_v:.0} V: check the power \
             supply (or give --supply-v for an arm built with other motors)",
            role.as_str()
        ));
    }
    for r in readings {
        if let Some(t) = r.telemetry
            && t.temperature_c >= pfp_feetech::Thresholds::default().warn_temperature_c
        {
            out.push(format!(
                "{} is at {:.0} °C with torque off",
                r.name, t.temperature_c
            ));
        }
        if r.torque_on {
            out.push(format!(
                "{} has torque on (another program drives it?)",
                r.name
            ));
        }
    }
    out
}
