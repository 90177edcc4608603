//! The seed's Figure 4: the shipped PFP's first-step prediction drawn over the overview image,
//! next to the truth, for episodes of both domains picked across success and failure (from the
//! recorded `quant_8` row, the shipped int8 file). Predicted cube: yellow circle; predicted
//! target: yellow square; the truth: cyan crosses.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use plotters::prelude::*;
use serde_json::Value;

use pfp_deploy::overview_camera;
use pfp_deploy::policy::{PolicyChoice, load_policy};

/// Rendered side of each tile, pixels, and tiles per domain.
const SIDE: u32 = 240;
const PER_DOMAIN: usize = 8;
const CAPTION: u32 = 22;

/// Up to `PER_DOMAIN` episode seeds of `eval`, half successes and half failures (as many of
/// each as there are), in episode order.
fn pick(eval: &Value) -> Vec<(u64, bool)> {
    let results = eval["results"].as_array().cloned().unwrap_or_default();
    let of = |want: bool| -> Vec<(u64, bool)> {
        results
            .iter()
            .filter(|r| r["success"] == want)
            .filter_map(|r| r["seed"].as_u64().map(|s| (s, want)))
            .collect()
    };
    let (mut good, mut bad) = (of(true), of(false));
    let half = PER_DOMAIN / 2;
    let take_good = good.len().min(PER_DOMAIN - bad.len().min(half));
    good.truncate(take_good);
    bad.truncate(PER_DOMAIN - good.len());
    let mut all = [good, bad].concat();
    all.sort();
    all
}

/// Writes `overlays.png` into `dir` when the `quant_8` row is recorded; returns its path.
pub fn write(dir: &Path, repo: &Path, results: &[Value]) -> anyhow::Result<Option<PathBuf>> {
    let Some(row) = results.iter().find(|r| r["id"] == "quant_8") else {
        return Ok(None);
    };
    let model = repo.join("assets/models/pfp_int8.onnx");
    let mut policy = load_policy(&PolicyChoice::Onnx(model))?
        .context("the shipped model is a learned policy")?;
    let mut env = pfp_sim::Env::new(&pfp_sim::SimPaths::under(repo))?;
    let path = dir.join("overlays.png");
    let (w, h) = (SIDE * PER_DOMAIN as u32, 2 * (SIDE + CAPTION));
    let root = BitMapBackend::new(&path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(super::format::err)?;
    for (d, domain) in ["train", "target"].into_iter().enumerate() {
        for (k, (seed, success)) in pick(&row["evals"][domain]).into_iter().enumerate() {
            env.reset(seed, domain)?;
            let observation = env.observation()?;
            let (_, predicted) = policy.act(&observation)?;
            let rgb = env.render_overview(SIDE)?;
            let camera = overview_camera(&env);
            let truth = env.scene_state();
            let (x0, y0) = (
                (k as u32 * SIDE) as i32,
                (d as u32 * (SIDE + CAPTION)) as i32,
            );
            let tile: BitMapElement<_> =
                BitMapElement::with_owned_buffer((x0, y0), (SIDE, SIDE), rgb)
                    .context("a rendered frame of the wrong size")?;
            root.draw(&tile).map_err(super::format::err)?;
            let px = |p: [f32; 3]| {
                camera
                    .project_f32(p, SIDE, SIDE)
                    .map(|[u, v]| (x0 + u as i32, y0 + v as i32))
            };
            let cyan = RGBColor(0, 230, 230).stroke_width(2);
            let yellow = RGBColor(255, 220, 0).stroke_width(2);
            for p in [truth.cube_pos(), truth.target_pos()]
                .into_iter()
                .filter_map(px)
            {
                root.draw(&Cross::new(p, 6, cyan))
                    .map_err(super::format::err)?;
            }
            if let Some(s) = predicted {
                if let Some(c) = px(s.cube_pos()) {
                    root.draw(&Circle::new(c, 7, yellow))
                        .map_err(super::format::err)?;
                }
                if let Some((u, v)) = px(s.target_pos()) {
                    let square = Rectangle::new([(u - 7, v - 7), (u + 7, v + 7)], yellow);
                    root.draw(&square).map_err(super::format::err)?;
                }
            }
            let caption = format!(
                "{domain} seed {seed}: {}",
                if success { "success" } else { "failure" }
            );
            root.draw(&Text::new(
                caption,
                (x0 + 4, y0 + SIDE as i32 + 3),
                ("sans-serif", 15).into_font().color(&BLACK),
            ))
            .map_err(super::format::err)?;
        }
    }
    root.present().map_err(super::format::err)?;
    drop(root);
    Ok(Some(path))
}
