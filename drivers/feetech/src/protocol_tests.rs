#![allow(clippy::unwrap_used)]

use super::*;
use proptest::prelude::*;

#[test]
fn ping_packet_matches_the_datasheet() {
    // PING id 1: FF FF 01 02 01 FB
    assert_eq!(
        encode_instruction(1, PING, &[]),
        [0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]
    );
}

#[test]
fn read_present_position_packet() {
    // READ id 1, addr 56, len 2: checksum !(1+4+2+56+2) = !65 = 0xBE
    assert_eq!(
        encode_instruction(1, READ, &[56, 2]),
        [0xFF, 0xFF, 0x01, 0x04, 0x02, 0x38, 0x02, 0xBE]
    );
}

#[test]
fn write_goal_position_packet() {
    // WRITE id 1, addr 42, 2048 = 00 08: !(1+5+3+42+0+8) = !59 = 0xC4
    assert_eq!(
        encode_instruction(1, WRITE, &[42, 0x00, 0x08]),
        [0xFF, 0xFF, 0x01, 0x05, 0x03, 0x2A, 0x00, 0x08, 0xC4]
    );
}

#[test]
fn sync_read_packet_for_two_ids() {
    // SYNC_READ to FE: addr 56, len 4, ids 1 2 -> LEN 6
    let sum: u32 = 0xFE + 6 + 0x82 + 56 + 4 + 1 + 2;
    let chk = !(sum as u8);
    assert_eq!(
        encode_instruction(BROADCAST_ID, SYNC_READ, &[56, 4, 1, 2]),
        [0xFF, 0xFF, 0xFE, 0x06, 0x82, 0x38, 0x04, 0x01, 0x02, chk]
    );
}

#[test]
fn status_packet_decodes() {
    // Status from id 1, no error, position 2048.
    let bytes = [0xFF, 0xFF, 0x01, 0x04, 0x00, 0x00, 0x08, 0xF2];
    let (frame, used) = parse_frame(&bytes).unwrap();
    assert_eq!(used, 8);
    assert_eq!(
        frame,
        Frame {
            id: 1,
            code: 0,
            params: vec![0x00, 0x08]
        }
    );
}

#[test]
fn bad_checksum_is_reported_with_the_id() {
    let bytes = [0xFF, 0xFF, 0x03, 0x02, 0x00, 0x00];
    assert_eq!(
        parse_frame(&bytes),
        Err(FrameError::BadChecksum {
            id: 3,
            computed: 0xFA,
            received: 0x00
        })
    );
}

#[test]
fn short_input_is_incomplete_not_an_error() {
    let bytes = [0xFF, 0xFF, 0x01, 0x04, 0x00];
    assert_eq!(
        parse_frame(&bytes),
        Err(FrameError::Incomplete { needed: 3 })
    );
    assert_eq!(
        parse_frame(&[0xFF]),
        Err(FrameError::Incomplete { needed: 3 })
    );
    assert_eq!(parse_frame(&[0x12, 0xFF]), Err(FrameError::NoHeader));
    assert_eq!(
        parse_frame(&[0xFF, 0xFF, 0x01, 0x01]),
        Err(FrameError::BadLength { len: 1 })
    );
}

#[test]
fn header_search_skips_noise_and_ff_runs() {
    assert_eq!(find_header(&[0x00, 0x12, 0xFF, 0xFF, 0x01]), Some(2));
    assert_eq!(find_header(&[0xFF, 0xFF, 0xFF, 0x01]), Some(1));
    assert_eq!(find_header(&[0x00, 0xFF]), None);
}

#[test]
fn status_error_bits_have_meanings() {
    let e = StatusErrors(StatusErrors::OVERHEAT | StatusErrors::OVERLOAD);
    assert_eq!(e.to_string(), "overheat, overload");
    assert_eq!(StatusErrors(0).to_string(), "none");
    assert_eq!(StatusErrors(1).meanings(), ["input voltage"]);
}

#[test]
fn sign_magnitude_matches_the_register_layout() {
    assert_eq!(encode_sign_magnitude(-5, 11), Some(0x0805));
    assert_eq!(encode_sign_magnitude(2047, 11), Some(0x07FF));
    assert_eq!(encode_sign_magnitude(2048, 11), None);
    assert_eq!(encode_sign_magnitude(-2073, 11), None);
    assert_eq!(decode_sign_magnitude(0x8010, 15), -16);
    assert_eq!(decode_sign_magnitude(0x0400 | 7, 10), -7);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn frames_round_trip(id in 0u8..=0xFE, code: u8, params in proptest::collection::vec(any::<u8>(), 0..64)) {
        let bytes = encode_instruction(id, code, &params);
        prop_assert_eq!(bytes.len(), OVERHEAD + params.len());
        let (frame, used) = parse_frame(&bytes).unwrap();
        prop_assert_eq!(used, bytes.len());
        prop_assert_eq!(frame, Frame { id, code, params });
    }

    #[test]
    fn one_flipped_byte_never_decodes_to_the_same_frame(
        id in 0u8..=0xFC, params in proptest::collection::vec(any::<u8>(), 0..16),
        at: prop::sample::Index, flip in 1u8..=255,
    ) {
        let original = encode_status(id, StatusErrors(0), &params);
        let mut bytes = original.clone();
        let i = at.index(bytes.len());
        bytes[i] ^= flip;
        if let Ok((frame, _)) = parse_frame(&bytes) {
            prop_assert_ne!(frame, Frame { id, code: 0, params });
        }
    }

    #[test]
    fn sign_magnitude_round_trips(value in -32767i32..=32767, bit in prop::sample::select(vec![10u8, 11, 15])) {
        match encode_sign_magnitude(value, bit) {
            Some(raw) => prop_assert_eq!(decode_sign_magnitude(raw, bit), value),
            None => prop_assert!(value.unsigned_abs() >= 1u32 << bit),
        }
    }
}
