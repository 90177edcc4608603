//! The follower's motor telemetry, one row per motor, colour-coded against the protection
//! thresholds: green below the warning level, orange from it, red from the halt level.

use eframe::egui::{self, Color32, RichText};
use pfp_feetech::{MOTORS, Thresholds};

use pfp_deploy::TelemetryStatus;

/// Heading of the telemetry table (and its accessibility label).
pub const TELEMETRY_LABEL: &str = "Motor telemetry";

const OK: Color32 = Color32::from_rgb(110, 200, 110);
const WARN: Color32 = Color32::from_rgb(240, 170, 60);
const HALT: Color32 = Color32::from_rgb(255, 90, 90);

fn level(value: f64, warn: f64, halt: f64) -> Color32 {
    if value >= halt {
        HALT
    } else if value >= warn {
        WARN
    } else {
        OK
    }
}

/// Label of the button that clears a motor-protection halt.
pub const CLEAR_PROTECTION_LABEL: &str = "Clear motor protection";

/// The telemetry table; `true` when the operator asked to clear a protection halt.
pub fn telemetry_ui(ui: &mut egui::Ui, t: &TelemetryStatus) -> bool {
    let th = Thresholds::default();
    ui.label(RichText::new(TELEMETRY_LABEL).strong());
    egui::Grid::new("telemetry")
        .striped(true)
        .num_columns(5)
        .show(ui, |ui| {
            for h in ["motor", "temperature", "load", "current", "voltage"] {
                ui.label(RichText::new(h).weak());
            }
            ui.end_row();
            for (i, (motor, sample)) in MOTORS.iter().zip(&t.motors).enumerate() {
                ui.label(motor.name);
                match sample {
                    Some(s) => {
                        let temp = level(
                            s.temperature_c,
                            th.warn_temperature_c,
                            th.halt_temperature_c,
                        );
                        ui.colored_label(temp, format!("{:.0} °C", s.temperature_c));
                        let (warn, halt) = if i == 5 {
                            (th.grip_load_pct, th.halt_load_pct)
                        } else {
                            (th.warn_load_pct, th.halt_load_pct)
                        };
                        let load = level(s.load_pct.abs(), warn, halt);
                        ui.colored_label(load, format!("{:.0} %", s.load_pct));
                        ui.label(format!("{:.0} mA", s.current_ma));
                        ui.label(format!("{:.1} V", s.voltage_v));
                    }
                    None => {
                        for _ in 0..4 {
                            ui.label("-");
                        }
                    }
                }
                ui.end_row();
            }
        });
    if t.grip_limited {
        ui.colored_label(WARN, "Gripper torque limited after a sustained grip");
    }
    if let Some(w) = &t.warning {
        ui.colored_label(WARN, format!("Motor warning: {w}"));
    }
    if let Some(p) = &t.protection {
        ui.colored_label(HALT, format!("Motor protection halted the arm: {p}"));
        return ui
            .button(CLEAR_PROTECTION_LABEL)
            .on_hover_text("Only after checking the motor named above (heat, a jam, the supply).")
            .clicked();
    }
    false
}
