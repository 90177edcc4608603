//! The Check arm window: `pfp check-arm` in the app, torque off and nothing written. A
//! background thread reads the arm every 250 ms (a USB adapter's latency would otherwise
//! stall the window) while the operator moves each joint by hand.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, sync_channel};
use std::time::Duration;

use eframe::egui::{self, Color32, RichText};
use pfp_feetech::{ArmRole, Calibration};

use pfp_deploy::arm_check::{ArmCheck, ArmChecker};

/// Label of the button that opens the window (in the hardware settings).
pub const CHECK_ARM_LABEL: &str = "Check arm";
/// Label of the button that starts (and stops) reading the arm.
pub const READ_ARM_LABEL: &str = "Read the arm";
/// Shown above the table when a reading found nothing wrong.
pub const ARM_OK_TEXT: &str = "Every joint within its range, the servos hold this calibration";

/// The window's state: which arm, and the readings while they come.
pub struct ArmCheckWindow {
    pub port: String,
    pub calibration: String,
    /// The other arm's calibration file, to recognise swapped ports.
    pub other_calibration: String,
    pub leader: bool,
    reader: Option<Reader>,
    /// The latest reading, its lines, or why there is none.
    pub latest: Option<Result<(ArmCheck, Vec<String>), String>>,
}

struct Reader {
    rx: Receiver<Result<(ArmCheck, Vec<String>), String>>,
    stop: Arc<AtomicBool>,
}

impl Drop for Reader {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
    }
}

impl ArmCheckWindow {
    /// For the follower of the app's hardware settings (the leader's file as the other one).
    pub fn new(port: &str, calibration: &str, other_calibration: &str) -> Self {
        Self {
            port: port.trim().to_owned(),
            calibration: calibration.trim().to_owned(),
            other_calibration: other_calibration.trim().to_owned(),
            leader: false,
            reader: None,
            latest: None,
        }
    }

    /// Whether the arm is being read.
    pub fn reading(&self) -> bool {
        self.reader.is_some()
    }

    /// Starts reading on a background thread (the window's Read button), or stops.
    pub fn toggle(&mut self) {
        if self.reader.take().is_some() {
            return;
        }
        let role = if self.leader {
            ArmRole::Leader
        } else {
            ArmRole::Follower
        };
        let other = (!self.other_calibration.is_empty())
            .then(|| Calibration::load(std::path::Path::new(&self.other_calibration)));
        let other = match other.transpose() {
            Ok(o) => o,
            Err(e) => {
                self.latest = Some(Err(format!("{e:#}")));
                return;
            }
        };
        let (port, calibration) = (self.port.clone(), self.calibration.clone());
        let (tx, rx) = sync_channel(2);
        let stop = Arc::new(AtomicBool::new(false));
        let quit = Arc::clone(&stop);
        let spawned = std::thread::Builder::new()
            .name("pfp-check-arm".into())
            .spawn(move || {
                let opened = ArmChecker::open(
                    &port,
                    role,
                    std::path::Path::new(&calibration),
                    other,
                    None,
                    None,
                );
                let mut checker = match opened {
                    Ok(c) => c,
                    Err(e) => {
                        let _ = tx.send(Err(format!("{e:#}")));
                        return;
                    }
                };
                while !quit.load(Ordering::Acquire) {
                    let reading = checker
                        .read()
                        .map(|c| {
                            let lines = c.lines(&checker.calibration);
                            (c, lines)
                        })
                        .map_err(|e| format!("{e:#}"));
                    let failed = reading.is_err();
                    if tx.send(reading).is_err() || failed {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(250));
                }
            });
        match spawned {
            Ok(_) => self.reader = Some(Reader { rx, stop }),
            Err(e) => self.latest = Some(Err(format!("cannot start the reading thread: {e}"))),
        }
    }

    /// Takes the readings that came in.
    pub fn poll(&mut self) {
        let Some(r) = &self.reader else {
            return;
        };
        let mut ended = false;
        while let Ok(reading) = r.rx.try_recv() {
            ended |= reading.is_err();
            self.latest = Some(reading);
        }
        if ended {
            self.reader = None;
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        ui.label("Torque stays off and nothing is written. Move each joint by hand.");
        let editable = !self.reading();
        ui.add_enabled_ui(editable, |ui| {
            for (label, value) in [
                ("Port", &mut self.port),
                ("Calibration file", &mut self.calibration),
                ("The other arm's calibration", &mut self.other_calibration),
            ] {
                ui.horizontal(|ui| {
                    let l = ui.label(label);
                    ui.text_edit_singleline(value).labelled_by(l.id);
                });
            }
            ui.checkbox(&mut self.leader, "This is the leader arm (5 V)");
        });
        let button = if self.reading() {
            "Stop reading"
        } else {
            READ_ARM_LABEL
        };
        if ui.button(button).clicked() {
            self.toggle();
        }
        match &self.latest {
            None => {}
            Some(Err(e)) => {
                ui.colored_label(Color32::from_rgb(220, 60, 60), e);
            }
            Some(Ok((check, lines))) => {
                if check.problems.is_empty() {
                    ui.colored_label(Color32::from_rgb(60, 170, 60), ARM_OK_TEXT);
                }
                for p in &check.problems {
                    ui.colored_label(Color32::from_rgb(220, 60, 60), p);
                }
                for line in lines {
                    ui.label(RichText::new(line).monospace());
                }
            }
        }
        if self.reading() {
            ui.ctx().request_repaint_after(Duration::from_millis(100));
        }
    }
}
