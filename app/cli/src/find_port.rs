//! `pfp find-port`: the serial port that disappears when the arm's cable is unplugged.

use std::io::BufRead as _;

use clap::Args;
use pfp_feetech::setup::{list_ports, port_that_disappeared};

#[derive(Debug, Args)]
pub struct FindPortArgs {}

pub fn run(_args: FindPortArgs) -> anyhow::Result<()> {
    let before = list_ports()?;
    eprintln!(
        "Ports now: {}",
        if before.is_empty() {
            "none".to_owned()
        } else {
            before.join(", ")
        }
    );
    anyhow::ensure!(
        !before.is_empty(),
        "no serial ports found: is the arm's USB cable plugged in?"
    );
    eprintln!("Unplug the arm's USB cable, then press Enter.");
    let mut line = String::new();
    anyhow::ensure!(
        std::io::stdin().lock().read_line(&mut line)? > 0,
        "standard input closed"
    );
    std::thread::sleep(std::time::Duration::from_millis(500));
    let port = port_that_disappeared(&before, &list_ports()?)?;
    println!("{port}");
    eprintln!("Plug the cable back in.");
    Ok(())
}
