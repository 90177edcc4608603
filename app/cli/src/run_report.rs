//! The end of a `pfp run` as the operator reads it: the follower's motors as last read, and
//! one line per recorded episode with a warning where the loop ran late.

use pfp_deploy::RunReport;

/// The follower's motors as last read.
pub fn print_telemetry(t: &pfp_deploy::TelemetryStatus) {
    let motors: Vec<String> = pfp_feetech::MOTORS
        .iter()
        .zip(&t.motors)
        .filter_map(|(m, s)| {
            s.map(|s| {
                format!(
                    "{} {:.0} °C {:.0} % load {:.1} V",
                    m.name, s.temperature_c, s.load_pct, s.voltage_v
                )
            })
        })
        .collect();
    println!("follower motors: {}", motors.join("; "));
    if let Some(p) = &t.protection {
        println!("motor protection halted the arm: {p}");
    }
}

/// One line per recorded episode, and a warning where the loop ran late.
pub fn print_recorded(r: &RunReport) {
    for e in &r.recorded {
        let t = &e.timing;
        println!(
            "recorded episode {}: {} frames, {:.2} s nominal, {:.2} s captured, {}",
            e.index,
            e.frames,
            t.nominal_s,
            t.real_s,
            e.data_file.display()
        );
        if t.off_time_frames > 0 {
            println!(
                "  warning: {} frames were captured more than half a period off their \
                 timestamp (worst {:.1} ms): the loop ran late",
                t.off_time_frames, t.max_offset_ms
            );
        }
    }
    if r.repeated_frames > 0 {
        println!(
            "warning: {} recorded frames repeat the frame before, for ticks skipped while the \
             loop ran more than a period late",
            r.repeated_frames
        );
    }
    if r.dropped_frames > 0 {
        println!(
            "warning: {} frames were left out of the recording: the video encoders fell behind",
            r.dropped_frames
        );
    }
}
