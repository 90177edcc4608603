//! The study's record and report from the recorded rows: `results.json` (every row, its
//! per-episode results left in the row's own file) and `README.md` with Tables 1–3 (rows not
//! yet run are listed as pending) and the figures.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context as _;
use serde_json::Value;

use super::format::weight_text;
use super::plan::{ACT_ENSEMBLE, Row};

fn rate(eval: &Value) -> String {
    let (Some(r), Some(lo), Some(hi)) = (
        eval["success_rate"].as_f64(),
        eval["wilson95"][0].as_f64(),
        eval["wilson95"][1].as_f64(),
    ) else {
        return "–".into();
    };
    format!("{r:.3} [{lo:.2}, {hi:.2}]")
}

fn cube_mm(eval: &Value) -> Option<f64> {
    eval["perception"]["cube_error_mm"]["all"].as_f64()
}

fn mm(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:.1}"))
}

/// Mean and range of the success rates of the rows whose ids start with `prefix` and end in
/// a seed (`_s0`, `_s1`, ...), per domain.
fn seed_summary(results: &[Value], prefix: &str) -> Option<String> {
    let rows: Vec<&Value> = results
        .iter()
        .filter(|r| {
            r["id"].as_str().is_some_and(|id| {
                id.strip_prefix(prefix).is_some_and(|rest| {
                    rest.len() > 2 && rest[2..].parse::<u32>().is_ok() && rest.starts_with("_s")
                })
            })
        })
        .collect();
    if rows.len() < 2 {
        return None;
    }
    let mut cells = Vec::new();
    for domain in ["train", "target"] {
        let v: Vec<f64> = rows
            .iter()
            .filter_map(|r| r["evals"][domain]["success_rate"].as_f64())
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
        cells.push(format!("{mean:.3} (range {lo:.3}–{hi:.3})"));
    }
    Some(format!(
        "| {prefix}, w/o DAgger: mean of {} seeds | | {} | {} | |\n",
        rows.len(),
        cells[0],
        cells[1]
    ))
}

fn find<'a>(results: &'a [Value], id: &str) -> Option<&'a Value> {
    results.iter().find(|r| r["id"] == id)
}

/// Writes `results.json` and `README.md` into `dir`.
/// `repo` is where the shipped model and the simulator's assets are (for the overlay grid).
pub fn write(dir: &Path, repo: &Path, rows: &[Row], results: &[Value]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    // Every row without its per-episode results (those stay in `runs/<id>.json`).
    let rows_only: Vec<Value> = results
        .iter()
        .map(|r| {
            let mut r = r.clone();
            for domain in ["train", "target"] {
                if let Some(e) = r["evals"][domain].as_object_mut() {
                    e.remove("results");
                }
            }
            r
        })
        .collect();
    let all = serde_json::json!({ "rows": rows_only });
    std::fs::write(
        dir.join("results.json"),
        serde_json::to_string_pretty(&all)?,
    )
    .context("writing results.json")?;
    let mut md = String::new();
    let _ = write!(
        md,
        "# The study on the hardened benchmark\n\n\
         Made by `pfp study` (see `app/README.md`); every number is from `results.json`, which \
         holds each row's commands, seeds, wall time, git revision and machine. Success is on \
         600 evaluation episodes per domain (100 for the learned-blind control), seeds 0.., with \
         Wilson 95 % intervals; cube error is the mean predicted-to-true cube distance. Every \
         trained PFP-family network is evaluated as the deployed 8-bit file; ACT as the fp32 \
         LeRobot checkpoint folder it is deployed as, its chunks from ONNX Runtime with \
         temporal ensembling ({ACT_ENSEMBLE}), and with no scene state, so no cube error.\n\n",
    );
    let pending: Vec<&str> = rows
        .iter()
        .filter(|r| find(results, &r.id).is_none())
        .map(|r| r.id.as_str())
        .collect();
    if !pending.is_empty() {
        let _ = writeln!(md, "Rows not yet run: {}.\n", pending.join(", "));
    }
    md.push_str("## Table 1: architectures, with and without filtered DAgger\n\n");
    md.push_str("| policy | parameters | train | target | cube error train / target (mm) |\n|---|---|---|---|---|\n");
    for row in rows.iter().filter(|r| r.table == 1) {
        if let Some(r) = find(results, &row.id) {
            let e = &r["evals"];
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} / {} |",
                row.label,
                r["parameters"],
                rate(&e["train"]),
                rate(&e["target"]),
                mm(cube_mm(&e["train"])),
                mm(cube_mm(&e["target"]))
            );
        }
    }
    for prefix in ["pfp", "concat"] {
        if let Some(line) = seed_summary(results, prefix) {
            md.push_str(&line);
        }
    }
    md.push_str("\n## Table 2: the weight λ_priv of the state loss (PFP)\n\n");
    md.push_str(
        "| λ_priv | train | target | cube error train / target (mm) |\n|---|---|---|---|\n",
    );
    let mut lambda_rows: Vec<(f64, &Value)> = results
        .iter()
        .filter(|r| r["table"] == 2 || r["id"] == "pfp_s0")
        .filter_map(|r| r["recipe"]["lambda_priv"].as_f64().map(|l| (l, r)))
        .collect();
    lambda_rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (lambda, r) in lambda_rows {
        let e = &r["evals"];
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} / {} |",
            weight_text(lambda),
            rate(&e["train"]),
            rate(&e["target"]),
            mm(cube_mm(&e["train"])),
            mm(cube_mm(&e["target"]))
        );
    }
    md.push_str("\n## Table 3: weight precision of the shipped PFP\n\n");
    md.push_str(
        "| weights | file (MB) | packed at the bit width (MB) | train | target | cube error train / target (mm) |\n|---|---|---|---|---|---|\n",
    );
    for row in rows.iter().filter(|r| r.table == 3) {
        if let Some(r) = find(results, &row.id) {
            let e = &r["evals"];
            let megabytes = |k: &str| {
                r[k].as_f64()
                    .map_or("–".into(), |b| format!("{:.2}", b / 1e6))
            };
            let bits = r["bits"].as_u64().unwrap_or(0);
            let weights = if bits == 32 {
                "fp32".to_string()
            } else {
                format!("{bits}-bit")
            };
            let _ = writeln!(
                md,
                "| {weights} | {} | {} | {} | {} | {} / {} |",
                megabytes("file_bytes"),
                megabytes("packed_bytes"),
                rate(&e["train"]),
                rate(&e["target"]),
                mm(cube_mm(&e["train"])),
                mm(cube_mm(&e["target"]))
            );
        }
    }
    md.push_str(
        "\nBelow 8 bits the weights are still stored one byte each (int8 with a per-channel \
         scale, holding only 2^bits levels); the packed column is the size with the weights \
         packed at the bit width, computed from the weight count.\n",
    );
    perception_table(&mut md, results);
    let mut figures = super::figures::write(dir, results)?;
    figures.extend(super::overlay_grid::write(dir, repo, results)?);
    if !figures.is_empty() {
        md.push_str("\n## Figures\n\n");
        for f in &figures {
            if let Some(name) = f.file_name().and_then(|n| n.to_str()) {
                let _ = writeln!(md, "![{name}]({name})\n");
            }
        }
    }
    // The discussion is prose, written by hand once the rows it cites are in.
    let discussion = dir.join("discussion.md");
    if let Ok(text) = std::fs::read_to_string(&discussion) {
        md.push_str("\n## Discussion\n\n");
        md.push_str(text.trim_end());
        md.push('\n');
    }
    std::fs::write(dir.join("README.md"), md).context("writing the report")?;
    Ok(())
}

/// The seed's Figure 5a as a table: the deployed (8-bit) shipped PFP's perception error over
/// its successful and its failed episodes, per domain.
fn perception_table(md: &mut String, results: &[Value]) {
    let Some(r) = find(results, "quant_8") else {
        return;
    };
    md.push_str(
        "\n## Perception error, successful against failed episodes (the shipped PFP, 8-bit)\n\n\
         | domain | successful / failed episodes | cube error, successful / failed (mm) | target error, successful / failed (mm) |\n|---|---|---|---|\n",
    );
    for domain in ["train", "target"] {
        let e = &r["evals"][domain];
        let (ok, n) = (e["successes"].as_u64(), e["episodes"].as_u64());
        let (Some(ok), Some(n)) = (ok, n) else {
            continue;
        };
        let p = &e["perception"];
        let get = |what: &str, k: &str| mm(p[what][k].as_f64());
        let _ = writeln!(
            md,
            "| {domain} | {ok} / {} | {} / {} | {} / {} |",
            n - ok,
            get("cube_error_mm", "successful"),
            get("cube_error_mm", "failed"),
            get("target_error_mm", "successful"),
            get("target_error_mm", "failed")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_read_back_from_f32_print_as_set() {
        assert_eq!(weight_text(f64::from(0.1f32)), "0.1");
        assert_eq!(weight_text(f64::from(0.5f32)), "0.5");
        assert_eq!(weight_text(0.0), "0");
        assert_eq!(weight_text(5.0), "5");
    }
}
