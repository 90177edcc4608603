//! `pfp study`: runs the study's rows (resumable; recorded rows are never run again) and
//! writes `results.json` and the report.

use std::path::PathBuf;

use pfp_lab::study::{plan, report, runner};

#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Work folder: demonstrations, training runs, model files, logs (large).
    #[arg(long, default_value = "out/study")]
    out: PathBuf,
    /// Where each row's result, `results.json` and the report go (committed).
    #[arg(long, default_value = "assets/study")]
    results: PathBuf,
    /// Run only these rows: ids (`pfp_s0`) or tables (`table3`), comma-separated.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// List the rows and whether each is recorded, then exit.
    #[arg(long)]
    list: bool,
    /// Rewrite `results.json` and the report from the recorded rows; run nothing.
    #[arg(long)]
    report_only: bool,
    /// Evaluation episodes per domain instead of the protocol's (smoke tests only; such rows
    /// say so in their record).
    #[arg(long, hide = true)]
    episodes: Option<u64>,
}

pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let mut rows = plan::rows();
    if let Some(n) = args.episodes {
        anyhow::ensure!(n > 0, "--episodes must be positive");
        rows.iter_mut().for_each(|r| r.episodes = n);
    }
    let repo = pfp_deploy::paths::repo_root();
    let absolute = |p: &PathBuf| {
        if p.is_absolute() {
            p.clone()
        } else {
            repo.join(p)
        }
    };
    let paths = runner::Paths {
        work: absolute(&args.out),
        results: absolute(&args.results),
        repo: repo.clone(),
    };
    for wanted in &args.only {
        anyhow::ensure!(
            rows.iter()
                .any(|r| &r.id == wanted || format!("table{}", r.table) == *wanted),
            "--only {wanted}: no such row or table (see `pfp study --list`)"
        );
    }
    let selected: Vec<&plan::Row> = rows
        .iter()
        .filter(|r| {
            args.only.is_empty()
                || args
                    .only
                    .iter()
                    .any(|w| w == &r.id || *w == format!("table{}", r.table))
        })
        .collect();
    if args.list {
        for r in &rows {
            let state = if paths.row_file(&r.id).exists() {
                "recorded"
            } else {
                "pending"
            };
            println!("table {} {:<22} {state:<9} {}", r.table, r.id, r.label);
        }
        return Ok(());
    }
    let mut outcome = Ok(());
    if !args.report_only {
        for row in selected {
            if let Err(e) = runner::run_row(row, &paths) {
                outcome = Err(e.context(format!("row {}", row.id)));
                break;
            }
        }
    }
    let recorded = runner::recorded(&rows, &paths)?;
    report::write(&paths.results, &paths.repo, &rows, &recorded)?;
    println!(
        "[study] {} of {} rows recorded; report in {}",
        recorded.len(),
        rows.len(),
        paths.results.join("README.md").display()
    );
    outcome
}
