//! `--episodes` lists as the data-set verbs take them.

use anyhow::Context as _;

/// `0-39,45,50-52` as episode numbers, sorted and without repeats.
pub fn episode_list(text: &str) -> anyhow::Result<Vec<u64>> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let number = |t: &str| {
            t.trim()
                .parse::<u64>()
                .with_context(|| format!("`{t}` in --episodes is not an episode number"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                anyhow::ensure!(a <= b, "--episodes range `{part}` runs backwards");
                out.extend(a..=b);
            }
            None => out.push(number(part)?),
        }
    }
    anyhow::ensure!(!out.is_empty(), "--episodes names no episode");
    out.sort_unstable();
    out.dedup();
    Ok(out)
}
