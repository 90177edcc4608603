//! Every `pfp` command the README shows exists: for each line of its `sh` blocks that starts
//! with `pfp`, `pfp <subcommand> --help` succeeds and lists every flag the line uses.

use std::path::Path;
use std::process::Command;

/// The lines of the fenced `sh` blocks of `markdown` that run `pfp`, comments cut off.
fn pfp_lines(markdown: &str) -> Vec<String> {
    let mut lines = Vec::new();
    let mut in_sh = false;
    for line in markdown.lines() {
        let trimmed = line.trim();
        if let Some(fence) = trimmed.strip_prefix("```") {
            in_sh = !in_sh && fence == "sh";
            continue;
        }
        if in_sh && trimmed.starts_with("pfp ") {
            let command = trimmed.split(" #").next().unwrap_or(trimmed);
            lines.push(command.trim().to_owned());
        }
    }
    lines
}

/// The words after `pfp` up to the first flag or value: the subcommand path and any plain
/// positional words (`pfp dataset info DIR` gives `dataset info`).
fn subcommand(line: &str) -> Vec<&str> {
    line.split_whitespace()
        .skip(1)
        .take_while(|w| {
            w.chars()
                .all(|c| c.is_ascii_lowercase() || c == '-' || c.is_ascii_digit())
                && !w.starts_with('-')
        })
        .collect()
}

fn help(words: &[&str]) -> Result<String, String> {
    let out = Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(words)
        .arg("--help")
        .output()
        .map_err(|e| format!("running pfp: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    if out.status.success() {
        Ok(text)
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

#[test]
fn every_pfp_command_in_the_readme_has_a_help_that_lists_its_flags() {
    let readme = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md");
    let text = std::fs::read_to_string(&readme).expect("README.md");
    let lines = pfp_lines(&text);
    assert!(
        lines.len() >= 10,
        "the README shows only {} pfp commands",
        lines.len()
    );
    let mut problems = Vec::new();
    for line in &lines {
        let words = subcommand(line);
        match help(&words) {
            Err(e) => problems.push(format!(
                "`{line}`: `pfp {} --help` fails: {e}",
                words.join(" ")
            )),
            Ok(help) => {
                for flag in line.split_whitespace().filter(|w| w.starts_with("--")) {
                    let flag = flag.split('=').next().unwrap_or(flag);
                    if !help.contains(flag) {
                        problems.push(format!("`{line}`: `{flag}` is not in its --help"));
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn a_command_that_does_not_exist_is_caught() {
    let lines = pfp_lines("```sh\npfp no-such-command --flag\n```\n```\npfp eval\n```\n");
    assert_eq!(lines, ["pfp no-such-command --flag"]);
    assert!(help(&subcommand(&lines[0])).is_err());
    let eval = help(&["eval"]).expect("pfp eval --help");
    assert!(eval.contains("--policy") && !eval.contains("--no-such-flag"));
}
