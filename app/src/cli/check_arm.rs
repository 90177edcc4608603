//! `pfp check-arm`: a new arm's first look, with torque off throughout and nothing written.
//! Per joint: the position in ticks and degrees against the calibrated range, the offsets and
//! limits its servo holds against the file, supply voltage (against the kit's rating: 12 V
//! follower, 5 V leader) and temperature. It flags a joint outside its range (torque on
//! would be refused: the servo would jump to the range end) and servos that hold another
//! calibration, naming the other arm's file where they hold that one (swapped ports).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Args;
use pfp_feetech::inspect::{self, JointReading};
use pfp_feetech::{ArmRole, Bus, BusConfig, Calibration, SerialTransport};

use crate::arms::calibration_file;

#[derive(Debug, Args)]
pub struct CheckArmArgs {
    /// Serial port of the arm.
    #[arg(long)]
    pub port: String,
    /// Which arm the port should be: `follower` or `leader`.
    #[arg(long, default_value = "follower")]
    pub arm: String,
    /// The arm's calibration (LeRobot JSON). Default: LeRobot's place for the role.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// The other arm's calibration, to recognise swapped ports. Default: LeRobot's place for
    /// the other role, where it exists.
    #[arg(long)]
    pub other_calibration: Option<PathBuf>,
    /// The arm's rated supply, volts (default: 12 for a follower, 5 for a leader; 5 for a
    /// follower built with 7.4 V motors).
    #[arg(long)]
    pub supply_v: Option<f64>,
    /// Keep reading for this many seconds (move the joints by hand and watch them).
    #[arg(long, default_value_t = 0.0)]
    pub seconds: f64,
    /// Reply timeout slack per packet, ms (USB latency).
    #[arg(long, default_value_t = 50)]
    pub latency_ms: u64,
}

/// How far outside its range a joint may rest (the driver's torque-on slack).
const SLACK_TICKS: i32 = pfp_feetech::arm::TORQUE_ON_RANGE_SLACK_TICKS;

pub fn run(args: CheckArmArgs) -> anyhow::Result<()> {
    let role = match args.arm.as_str() {
        "follower" => ArmRole::Follower,
        "leader" => ArmRole::Leader,
        other => anyhow::bail!("--arm {other}: use follower or leader"),
    };
    let other_role = match role {
        ArmRole::Follower => ArmRole::Leader,
        ArmRole::Leader => ArmRole::Follower,
    };
    let path = calibration_file(args.calibration.as_deref(), role)?;
    let calibration = Calibration::load(&path)?;
    let other = match &args.other_calibration {
        Some(p) => Some(Calibration::load(p)?),
        None => calibration_file(None, other_role)
            .ok()
            .filter(|p| p.exists())
            .and_then(|p| Calibration::load(&p).ok()),
    };
    let supply_v = args
        .supply_v
        .unwrap_or_else(|| inspect::nominal_supply_v(role));
    let transport = SerialTransport::open(&args.port, pfp_feetech::registers::DEFAULT_BAUD)?;
    let mut bus = Bus::new(
        Box::new(transport),
        BusConfig {
            latency: Duration::from_millis(args.latency_ms),
            ..BusConfig::default()
        },
    );
    pfp_feetech::arm::check_motors(&mut bus).with_context(|| format!("on {}", args.port))?;
    let start = Instant::now();
    let readings = loop {
        let readings = inspect::read_arm(&mut bus)?;
        print_readings(&readings, &calibration);
        if start.elapsed().as_secs_f64() >= args.seconds {
            break readings;
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    let problems = problems(role, &readings, &calibration, other.as_ref(), supply_v);
    if problems.is_empty() {
        println!(
            "{} on {}: every joint within its range, the servos hold {}, supply as rated; \
             torque was off and nothing was written",
            role.as_str(),
            args.port,
            path.display()
        );
        return Ok(());
    }
    for p in &problems {
        println!("problem: {p}");
    }
    anyhow::bail!(
        "{} problem(s) on {} (torque was off and nothing was written)",
        problems.len(),
        args.port
    )
}

fn print_readings(readings: &[JointReading; 6], calibration: &Calibration) {
    for r in readings {
        let Some(c) = calibration.motors.get(r.name) else {
            continue;
        };
        let mid = f64::from(c.range_min + c.range_max) / 2.0;
        let degrees = (f64::from(r.position) - mid) * 360.0 / 4095.0;
        let (v, t) = r
            .telemetry
            .map_or((f64::NAN, f64::NAN), |t| (t.voltage_v, t.temperature_c));
        println!(
            "{:<14} {:>5} ticks {:>+7.1}°  range {}..{}  {:>4.1} V  {:>3.0} °C{}",
            r.name,
            r.position,
            degrees,
            c.range_min,
            c.range_max,
            v,
            t,
            if r.torque_on { "  TORQUE ON" } else { "" }
        );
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
    let volts: Vec<f64> = readings
        .iter()
        .filter_map(|r| r.telemetry.map(|t| t.voltage_v))
        .collect();
    if let Some(v) = volts.iter().copied().reduce(f64::min)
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
