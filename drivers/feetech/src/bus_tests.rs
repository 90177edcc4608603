#![allow(clippy::unwrap_used)]

use std::collections::VecDeque;
use std::io;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::*;
use crate::protocol::{StatusErrors, encode_status};
use crate::registers::{GOAL_POSITION, HOMING_OFFSET, ID};

/// In-memory transport: each write pops the next scripted reply into the input.
#[derive(Default)]
struct Fake {
    replies: VecDeque<Vec<u8>>,
    input: VecDeque<u8>,
    sent: Arc<Mutex<Vec<Vec<u8>>>>,
}

impl Transport for Fake {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.sent.lock().unwrap().push(bytes.to_vec());
        if let Some(reply) = self.replies.pop_front() {
            self.input.extend(reply);
        }
        Ok(())
    }
    fn read(&mut self, buf: &mut [u8], _timeout: Duration) -> io::Result<usize> {
        let n = buf.len().min(self.input.len());
        for b in buf.iter_mut().take(n) {
            *b = self.input.pop_front().unwrap();
        }
        Ok(n)
    }
    fn clear_input(&mut self) -> io::Result<()> {
        self.input.clear();
        Ok(())
    }
    fn baud_rate(&self) -> u32 {
        1_000_000
    }
    fn set_baud_rate(&mut self, _baud: u32) -> io::Result<()> {
        Ok(())
    }
    fn name(&self) -> &str {
        "fake"
    }
}

fn bus(replies: Vec<Vec<u8>>) -> (Bus, Arc<Mutex<Vec<Vec<u8>>>>) {
    let fake = Fake {
        replies: replies.into(),
        ..Fake::default()
    };
    let sent = fake.sent.clone();
    let config = BusConfig {
        retries: 2,
        latency: Latency::Fixed(Duration::from_millis(1)),
    };
    (Bus::new(Box::new(fake), config), sent)
}

fn ok(id: u8, params: &[u8]) -> Vec<u8> {
    encode_status(id, StatusErrors(0), params)
}

/// The packets sent with instruction `code`.
fn sent_with(sent: &Mutex<Vec<Vec<u8>>>, code: u8) -> Vec<Vec<u8>> {
    let sent = sent.lock().unwrap();
    sent.iter()
        .filter(|p| p.get(4) == Some(&code))
        .cloned()
        .collect()
}

#[test]
fn the_reply_window_is_wire_time_return_delay_and_slack() {
    let (bus, _) = bus(vec![]);
    assert_eq!(bus.byte_time(), Duration::from_micros(10));
    // Until the arm's settings write a return delay of 0, the window allows for the most.
    assert_eq!(
        bus.packet_timeout(10),
        Duration::from_micros(130) + MAX_RETURN_DELAY + Duration::from_millis(1)
    );
    let mut bus = bus;
    bus.set_return_delay(Duration::ZERO);
    // A sync read of six 4-byte positions: its 14 request bytes, six 10-byte replies.
    assert_eq!(
        bus.reply_window(14, 60, 6),
        Duration::from_micros(770) + Duration::from_millis(1)
    );
}

#[test]
fn sync_read_returns_one_vector_per_id() {
    let reply = [ok(1, &[0x00, 0x08]), ok(2, &[0xFF, 0x07])].concat();
    let (mut bus, sent) = bus(vec![reply]);
    let data = bus.sync_read(56, 2, &[1, 2]).unwrap();
    assert_eq!(data, vec![vec![0x00, 0x08], vec![0xFF, 0x07]]);
    assert_eq!(
        sent.lock().unwrap()[0],
        protocol::encode_instruction(0xFE, protocol::SYNC_READ, &[56, 2, 1, 2])
    );
}

#[test]
fn noise_before_the_header_is_skipped() {
    let reply = [vec![0x00, 0x13, 0xFF], ok(1, &[0x01])].concat();
    let (mut bus, _) = bus(vec![reply]);
    assert_eq!(bus.read_bytes(1, 5, 1).unwrap(), vec![0x01]);
    assert_eq!(bus.stats().failed_attempts(), 0);
}

#[test]
fn a_corrupt_reply_is_retried_and_counted() {
    let mut bad = ok(1, &[0x00, 0x08]);
    bad[5] ^= 0x40;
    let (mut bus, sent) = bus(vec![bad, ok(1, &[0x00, 0x08])]);
    assert_eq!(bus.read_register(1, GOAL_POSITION).unwrap(), 2048);
    assert_eq!(sent.lock().unwrap().len(), 2);
    let stats = bus.stats();
    assert_eq!((stats.corrupt, stats.retries, stats.failures), (1, 1, 0));
}

#[test]
fn silence_fails_after_the_retries_with_a_timeout() {
    let (mut bus, sent) = bus(vec![]);
    let err = bus.ping(3).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Timeout {
                id: 3,
                instruction: "PING",
                ..
            }
        ),
        "{err}"
    );
    // Before the first retry two marker reads listen for a late reply and hear nothing: the
    // servo is silent, and its later timeouts need no marker until it is heard from again.
    assert_eq!(sent_with(&sent, protocol::PING).len(), 3);
    let markers = sent_with(&sent, protocol::READ);
    let lengths: Vec<u8> = markers.iter().map(|m| m[6]).collect();
    assert_eq!(lengths, [3, 5], "{markers:?}");
    assert_eq!(bus.stats().timeouts, 3);
    assert_eq!(bus.stats().failures, 1);
    assert!(bus.ping(3).is_err());
    assert_eq!(sent_with(&sent, protocol::READ).len(), 2);
    assert_eq!(bus.stats().resyncs, 0);
}

#[test]
fn after_a_timeout_a_late_reply_is_dropped_before_the_marker_and_the_retry_gets_its_own() {
    // A read of Goal_Position gets nothing; its reply comes late, after the marker read went
    // out, followed by the marker's answer; the retry then reads its own value, not the late
    // one (a status packet does not say which request it answers).
    let late_then_marker = [ok(1, &[0x00, 0x08]), ok(1, &[1, 2, 3])].concat();
    let script = vec![vec![], late_then_marker, ok(1, &[0x10, 0x00])];
    let (mut bus, sent) = bus(script);
    assert_eq!(bus.read_register(1, GOAL_POSITION).unwrap(), 16);
    let stats = bus.stats();
    assert_eq!(
        (
            stats.timeouts,
            stats.resyncs,
            stats.stale_replies,
            stats.retries
        ),
        (1, 1, 1, 1)
    );
    // The first attempt, the marker (3 bytes from address 0), the retry.
    let reads = sent_with(&sent, protocol::READ);
    assert_eq!(reads.len(), 3);
    assert_eq!(reads[1][5..7], [0, 3]);
}

#[test]
fn a_servo_taken_for_silent_that_answers_is_brought_in_step_before_its_reply_counts() {
    // A read of Goal_Position hears nothing, nor do the two markers after it: the servo is
    // taken for silent. But it was only slow: its reply to the first read arrives during the
    // next read, of Homing_Offset (same length). Taken as that read's answer it would give
    // Homing_Offset Goal_Position's value; instead a marker goes first and the retry gets its
    // own reply.
    let script = vec![
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        ok(1, &[0x00, 0x08]),
        ok(1, &[1, 2, 3, 4, 5, 6]),
        ok(1, &[0x10, 0x00]),
    ];
    let (mut bus, sent) = bus(script);
    assert!(bus.read_register(1, GOAL_POSITION).is_err());
    assert_eq!(bus.stats().resyncs, 0);
    assert_eq!(bus.read_register(1, HOMING_OFFSET).unwrap(), 16);
    let stats = bus.stats();
    assert_eq!((stats.resyncs, stats.stale_replies), (1, 1));
    // Each marker's length follows on from the one before, none of those still unanswered.
    let markers: Vec<u8> = sent_with(&sent, protocol::READ)
        .into_iter()
        .filter(|p| p[5] == 0)
        .map(|p| p[6])
        .collect();
    assert_eq!(markers, [3, 5, 6]);
}

#[test]
fn a_reply_from_another_servo_is_a_wrong_id() {
    let (mut bus, _) = bus(vec![ok(2, &[]), ok(2, &[]), ok(2, &[])]);
    let err = bus.ping(1).unwrap_err();
    assert!(
        matches!(
            err,
            Error::WrongId {
                expected: 1,
                got: 2
            }
        ),
        "{err}"
    );
    assert_eq!(bus.stats().wrong_id, 3);
}

#[test]
fn servo_error_bits_on_a_read_are_surfaced_not_retried() {
    let reply = encode_status(4, StatusErrors(StatusErrors::OVERLOAD), &[0x64, 0x00]);
    let (mut bus, sent) = bus(vec![reply]);
    let err = bus.read_register(4, GOAL_POSITION).unwrap_err();
    assert_eq!(err.to_string(), "servo 4 reports: overload");
    assert_eq!(sent.lock().unwrap().len(), 1);
}

#[test]
fn sync_write_sends_one_packet_and_waits_for_nothing() {
    let (mut bus, sent) = bus(vec![]);
    bus.sync_write(42, 2, &[(1, &[0x00, 0x08]), (2, &[0x10, 0x00])])
        .unwrap();
    let expected = protocol::encode_instruction(
        0xFE,
        protocol::SYNC_WRITE,
        &[42, 2, 1, 0x00, 0x08, 2, 0x10, 0x00],
    );
    assert_eq!(sent.lock().unwrap()[0], expected);
}

#[test]
fn values_encode_by_register_kind() {
    assert_eq!(encode_value(HOMING_OFFSET, -100).unwrap(), vec![100, 0x08]);
    assert_eq!(encode_value(ID, 6).unwrap(), vec![6]);
    assert!(matches!(
        encode_value(HOMING_OFFSET, 2073),
        Err(Error::OutOfRange { max: 2047, .. })
    ));
    assert!(encode_value(ID, 300).is_err());
    assert_eq!(decode_value(HOMING_OFFSET, &[100, 0x08]), -100);
}

#[test]
fn a_write_acknowledged_with_error_bits_took_effect_and_a_read_does_not_pass() {
    // An overheated servo still executes a torque-off and says so in its status packet.
    let hot = |params: &[u8]| encode_status(1, StatusErrors(StatusErrors::OVERHEAT), params);
    let (mut bus, sent) = bus(vec![hot(&[]), hot(&[0x00, 0x08])]);
    bus.write_register(1, crate::registers::TORQUE_ENABLE, 0)
        .unwrap();
    assert_eq!(sent.lock().unwrap().len(), 1, "not retried");
    let stats = bus.stats();
    assert_eq!((stats.flagged_acks, stats.failures), (1, 0));
    let err = bus.read_register(1, GOAL_POSITION).unwrap_err();
    assert!(matches!(err, Error::Servo { id: 1, .. }), "{err}");
}

#[test]
fn an_aborted_bus_gives_up_at_once_and_works_again_once_cleared() {
    let (mut bus, sent) = bus(vec![]);
    let abort = bus.abort_handle();
    abort.abort();
    let err = bus.ping(1).unwrap_err();
    assert!(matches!(err, Error::Aborted { .. }), "{err}");
    assert!(sent.lock().unwrap().is_empty(), "nothing sent, no retries");
    abort.clear();
    assert!(bus.ping(1).is_err(), "no reply scripted: a timeout now");
    assert_eq!(sent_with(&sent, protocol::PING).len(), 3);
}

#[test]
fn the_fitted_slack_covers_the_worst_latency_seen_with_a_margin() {
    use super::latency::slack_for;
    let ms = Duration::from_millis;
    assert_eq!(slack_for(Duration::ZERO), ms(2));
    assert_eq!(slack_for(ms(4)), ms(8));
    assert_eq!(slack_for(ms(16)), ms(26));
    assert_eq!(slack_for(ms(1000)), ms(200));
}

#[test]
fn a_fixed_latency_is_kept_and_a_measured_one_fitted_to_the_pings() {
    let (mut bus, _) = bus(vec![]);
    assert_eq!(bus.fit_latency(&[1, 2]).unwrap(), None);
    assert_eq!(bus.slack(), Duration::from_millis(1));
    let pings: Vec<Vec<u8>> = (0..4).map(|i| ok(1 + i % 2, &[])).collect();
    let fake = Fake {
        replies: pings.into(),
        ..Fake::default()
    };
    let mut bus = Bus::new(Box::new(fake), BusConfig::default());
    assert_eq!(bus.slack(), UNMEASURED_SLACK);
    let fit = bus.fit_latency(&[1, 2]).unwrap().unwrap();
    assert_eq!((fit.answered, fit.sent), (4, 4));
    // An adapter that answers at once: the least slack.
    assert_eq!(bus.slack(), Duration::from_millis(2));
    assert_eq!(bus.latency_fit(), Some(fit));
}

#[test]
fn a_sync_reads_retry_asks_only_the_servo_whose_reply_was_lost() {
    // Servo 2's reply is lost, servo 3's still comes in its turn; the retry reads servo 2
    // alone, and the answer holds all three.
    let first = [ok(1, &[0x00, 0x08]), ok(3, &[0x02, 0x00])].concat();
    let (mut bus, sent) = bus(vec![first, ok(2, &[0x01, 0x00])]);
    let data = bus.sync_read(56, 2, &[1, 2, 3]).unwrap();
    assert_eq!(
        data,
        vec![vec![0x00, 0x08], vec![0x01, 0x00], vec![0x02, 0x00]]
    );
    let reads = sent_with(&sent, protocol::SYNC_READ);
    assert_eq!(reads.len(), 2);
    assert_eq!(
        reads[1],
        protocol::encode_instruction(0xFE, protocol::SYNC_READ, &[56, 2, 2])
    );
    let stats = bus.stats();
    assert_eq!((stats.wrong_id, stats.retries, stats.failures), (1, 1, 0));
}
