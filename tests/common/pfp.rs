//! Running the `pfp` binary from a test: stdin closed (nobody is at a terminal), its output
//! as one text.
#![allow(dead_code)]

use std::process::{Command, Output, Stdio};

pub fn pfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run pfp")
}

/// Standard output, then standard error.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}
