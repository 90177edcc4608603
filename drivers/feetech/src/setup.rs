//! Port discovery and motor set-up (ids 1..6 and 1 Mbaud, one motor at a time).

use crate::bus::Bus;
use crate::error::{Error, Result};
use crate::registers::{self as reg, BAUD_RATES, DEFAULT_BAUD, STS3215_MODEL};
use crate::so101::Motor;

/// Serial ports the system lists now.
pub fn list_ports() -> Result<Vec<String>> {
    let ports = serialport::available_ports()
        .map_err(|e| Error::Setup(format!("cannot list serial ports: {e}")))?;
    let mut names: Vec<String> = ports.into_iter().map(|p| p.port_name).collect();
    names.sort();
    Ok(names)
}

/// The one port in `before` that is gone from `after` (the arm's, once it is unplugged).
pub fn port_that_disappeared(before: &[String], after: &[String]) -> Result<String> {
    let gone: Vec<&String> = before.iter().filter(|p| !after.contains(p)).collect();
    match gone.as_slice() {
        [one] => Ok((*one).clone()),
        [] => Err(Error::Setup(
            "no port disappeared: was the arm's USB cable unplugged?".into(),
        )),
        many => Err(Error::Setup(format!(
            "several ports disappeared ({many:?}): unplug only the arm"
        ))),
    }
}

/// What [`setup_motor`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupOutcome {
    /// The motor already had its id and 1 Mbaud: nothing written (so set-up can be resumed).
    AlreadySet,
    /// The motor was found at `from_id`, `from_baud` and now has the wanted id at 1 Mbaud.
    Assigned { from_id: u8, from_baud: u32 },
}

/// Finds the single motor connected to `port` at any baud rate; returns its id and baud.
pub fn find_single_motor(port: &str) -> Result<(u8, u32)> {
    for (baud, _) in BAUD_RATES {
        let mut bus = Bus::open(port, baud)?;
        let ids = bus.broadcast_ping()?;
        match ids.as_slice() {
            [] => continue,
            [id] => return Ok((*id, baud)),
            many => {
                return Err(Error::Setup(format!(
                    "{} motors answer on {port} at {baud} baud (ids {many:?}): connect only one motor",
                    many.len()
                )));
            }
        }
    }
    Err(Error::NoServos {
        port: port.to_owned(),
        baud: DEFAULT_BAUD,
    })
}

/// Gives the one connected motor the id of `motor` and 1 Mbaud.
pub fn setup_motor(port: &str, motor: Motor) -> Result<SetupOutcome> {
    let (from_id, from_baud) = find_single_motor(port)?;
    let mut bus = Bus::open(port, from_baud)?;
    let model = bus.read_register(from_id, reg::MODEL_NUMBER)?;
    if model != i32::from(STS3215_MODEL) {
        return Err(Error::WrongModel {
            id: from_id,
            expected: STS3215_MODEL,
            got: model as u16,
        });
    }
    if from_id == motor.id && from_baud == DEFAULT_BAUD {
        return Ok(SetupOutcome::AlreadySet);
    }
    bus.write_register(from_id, reg::TORQUE_ENABLE, 0)?;
    bus.write_register(from_id, reg::LOCK, 0)?;
    if from_id != motor.id {
        // The status packet may come from the old or the new id; the ping below checks.
        match bus.write_register(from_id, reg::ID, i32::from(motor.id)) {
            Ok(()) | Err(Error::WrongId { .. }) => {}
            Err(e) => return Err(e),
        }
    }
    if from_baud != DEFAULT_BAUD {
        // The reply comes at the old speed; then the motor listens at 1 Mbaud.
        bus.write_register(motor.id, reg::BAUD_RATE, 0)?;
        bus.set_baud_rate(DEFAULT_BAUD)?;
    }
    bus.ping(motor.id)?;
    bus.write_register(motor.id, reg::LOCK, 1)?;
    tracing::info!(port, motor = motor.name, from_id, from_baud, "motor set up");
    Ok(SetupOutcome::Assigned { from_id, from_baud })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn the_unplugged_port_is_found() {
        let before = names(&["/dev/ttyACM0", "/dev/ttyACM1"]);
        let after = names(&["/dev/ttyACM0"]);
        assert_eq!(
            port_that_disappeared(&before, &after).unwrap(),
            "/dev/ttyACM1"
        );
        assert!(port_that_disappeared(&before, &before).is_err());
        assert!(port_that_disappeared(&before, &[]).is_err());
    }
}
