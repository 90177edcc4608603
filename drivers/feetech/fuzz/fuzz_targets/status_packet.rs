//! Status-packet parser: never panics, and whatever it accepts re-encodes to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pfp_feetech::protocol::{encode_instruction, find_header, parse_frame};

fuzz_target!(|data: &[u8]| {
    let mut rest = data;
    while let Some(start) = find_header(rest) {
        rest = &rest[start..];
        match parse_frame(rest) {
            Ok((frame, used)) => {
                assert_eq!(encode_instruction(frame.id, frame.code, &frame.params), &rest[..used]);
                rest = &rest[used..];
            }
            Err(_) => rest = &rest[1..],
        }
    }
});
