//! The progress bars of long commands.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar counting `len` `unit`s, with elapsed time and ETA.
pub fn bar(len: u64, unit: &str) -> ProgressBar {
    ProgressBar::new(len).with_style(
        ProgressStyle::with_template(&format!(
            "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{elapsed}} eta {{eta}} {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    )
}
