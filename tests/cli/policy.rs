//! The learned-policy pipeline through the `pfp` binary: collect, train, export, quantize,
//! eval, interruption, the shipped model, and broken model files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn pfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .output()
        .expect("run pfp")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pfp-policy-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn check(o: &Output) -> String {
    assert!(
        o.status.success(),
        "pfp failed: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read json")).expect("parse json")
}

#[test]
fn collect_train_export_quantize_and_eval() {
    let dir = temp("pipeline");
    let data = dir.join("data");
    let out = check(&pfp(&[
        "collect",
        "--episodes",
        "3",
        "--seed",
        "77",
        "--out",
        s(&data),
        "--action-noise",
        "0.3",
    ]));
    assert!(out.contains("collected 3 of 3 episodes"), "{out}");
    let ds = pfp_dataset::Dataset::open(std::slice::from_ref(&data)).expect("open data");
    assert_eq!(ds.episodes().len(), 3);
    assert!(ds.len() > 100, "{} steps", ds.len());

    let run = dir.join("run");
    // `--stop-after-steps` checkpoints and stops (as on Ctrl-C); the same command without it
    // then finishes the run from that checkpoint.
    let train = |extra: &[&str]| {
        let mut args = vec![
            "train",
            "--data",
            s(&data),
            "--out",
            s(&run),
            "--epochs",
            "1",
            "--batch",
            "16",
        ];
        args.extend_from_slice(extra);
        pfp(&args)
    };
    let stopped = train(&["--stop-after-steps", "2"]);
    let text = String::from_utf8_lossy(&stopped.stderr);
    assert!(
        !stopped.status.success() && text.contains("interrupted; checkpoint saved"),
        "{text}"
    );
    let state = json(&run.join("state.json"));
    assert_eq!(state["global_step"], 2, "{state}");
    let out = check(&train(&[]));
    assert!(out.contains("epoch   1:") && out.contains("cube"), "{out}");
    let history = json(&run.join("history.json"));
    assert!(
        history[0]["val_cube_error_mm"]
            .as_f64()
            .expect("cube error")
            > 0.0
    );

    // One small filtered-DAgger round on top of it: rollouts, relabelling, retraining.
    let dagger = dir.join("dagger");
    let out = check(&pfp(&[
        "dagger",
        "--data",
        s(&data),
        "--model",
        s(&run.join("model.safetensors")),
        "--out",
        s(&dagger),
        "--episodes",
        "2",
        "--epochs",
        "1",
    ]));
    assert!(
        out.contains("round 1: student succeeded in") && out.contains("relabelled steps"),
        "{out}"
    );
    let report = json(&dagger.join("dagger.json"));
    assert_eq!(report["rounds"][0]["rollouts"], 2);
    let kept = report["rounds"][0]["filter"]["kept_steps"]
        .as_u64()
        .expect("kept steps");
    let episodes =
        pfp_dataset::Dataset::open(&[dagger.join("round_1/data")]).map_or(0, |d| d.len());
    assert_eq!(episodes as u64, kept, "relabelled steps on disk");
    assert!(pfp_net::Model::load(&dagger.join("model.safetensors")).is_ok());

    let (fp32, int8) = (dir.join("m.onnx"), dir.join("m8.onnx"));
    check(&pfp(&[
        "export",
        "--model",
        s(&run.join("model.safetensors")),
        "--out",
        s(&fp32),
    ]));
    let out = check(&pfp(&[
        "quantize",
        "--model",
        s(&fp32),
        "--bits",
        "8",
        "--out",
        s(&int8),
    ]));
    assert!(out.contains("8-bit"), "{out}");
    let (a, b) = (
        std::fs::metadata(&fp32).expect("fp32").len(),
        std::fs::metadata(&int8).expect("int8").len(),
    );
    assert!(b * 3 < a, "int8 {b} bytes vs fp32 {a}");

    let summary = dir.join("eval.json");
    check(&pfp(&[
        "eval",
        "--policy",
        s(&int8),
        "--episodes",
        "2",
        "--workers",
        "1",
        "--json",
        s(&summary),
    ]));
    let j = json(&summary);
    assert_eq!(j["episodes"], 2);
    assert!(
        j["perception"]["cube_error_mm"]["all"]
            .as_f64()
            .expect("cube error")
            > 0.0
    );
    assert!(j["results"][0]["target_error_mm"].as_f64().is_some());

    // The direct image-to-action baseline through the same commands: no state head, so the
    // export has no `state` output and the evaluation no perception error.
    let concat = dir.join("concat");
    check(&pfp(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&concat),
        "--epochs",
        "1",
        "--batch",
        "16",
        "--arch",
        "concat",
    ]));
    let model = pfp_net::Model::load(&concat.join("model.safetensors")).expect("concat model");
    assert_eq!(model.arch(), pfp_net::Arch::Concat);
    let (c32, c8) = (dir.join("c.onnx"), dir.join("c8.onnx"));
    let out = check(&pfp(&[
        "export",
        "--model",
        s(&concat.join("model.safetensors")),
        "--out",
        s(&c32),
    ]));
    assert!(out.contains("concat network, 5770022 parameters"), "{out}");
    check(&pfp(&[
        "quantize",
        "--model",
        s(&c32),
        "--bits",
        "8",
        "--out",
        s(&c8),
    ]));
    let proto = pfp_onnx::decode(&std::fs::read(&c8).expect("int8 file")).expect("decodes");
    assert_eq!(pfp_onnx::arch(&proto).expect("arch"), pfp_net::Arch::Concat);
    let summary = dir.join("eval_concat.json");
    check(&pfp(&[
        "eval",
        "--policy",
        s(&c8),
        "--episodes",
        "1",
        "--workers",
        "1",
        "--json",
        s(&summary),
    ]));
    let j = json(&summary);
    assert_eq!(j["episodes"], 1);
    assert!(
        j["perception"].is_null(),
        "no state head, no perception error: {j}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_interrupted_collection_keeps_finished_episodes_and_resumes() {
    let dir = temp("interrupt");
    let data = dir.join("data");
    let child = Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args([
            "collect",
            "--episodes",
            "200",
            "--workers",
            "1",
            "--out",
            s(&data),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn pfp collect");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while pfp_dataset::episode_files(&data).map_or(0, |f| f.len()) < 2 {
        assert!(std::time::Instant::now() < deadline, "no episode written");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .expect("kill")
            .success()
    );
    let out = child.wait_with_output().expect("wait");
    assert!(
        !out.status.success(),
        "an interrupted collection must not report success"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    let ds =
        pfp_dataset::Dataset::open(std::slice::from_ref(&data)).expect("finished episodes open");
    let kept = ds.episodes().len();
    assert!((2..200).contains(&kept), "{kept} episodes");

    // The same command with one more episode records exactly the missing one.
    let n = (kept + 1).to_string();
    let again = check(&pfp(&[
        "collect",
        "--episodes",
        &n,
        "--workers",
        "1",
        "--out",
        s(&data),
    ]));
    assert!(again.contains(&format!("collected {n} of {n}")), "{again}");
    let ds = pfp_dataset::Dataset::open(std::slice::from_ref(&data)).expect("open");
    assert_eq!(ds.episodes().len(), kept + 1);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_shipped_int8_model_runs_in_eval() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/pfp_int8.onnx");
    let dir = temp("shipped");
    let summary = dir.join("eval.json");
    check(&pfp(&[
        "eval",
        "--policy",
        s(&model),
        "--episodes",
        "3",
        "--seed",
        "0",
        "--json",
        s(&summary),
    ]));
    let j = json(&summary);
    assert!(j["successes"].as_u64().expect("successes") >= 1, "{j}");
    let cube = j["perception"]["cube_error_mm"]["all"]
        .as_f64()
        .expect("cube error");
    assert!(cube < 40.0, "mean predicted cube error {cube} mm");

    // The same file on the native int8 engine: the same episodes, perception within a few
    // millimetres of ONNX Runtime's.
    let native = dir.join("native.json");
    let spec = format!("native:{}", model.display());
    check(&pfp(&[
        "eval",
        "--policy",
        &spec,
        "--episodes",
        "3",
        "--seed",
        "0",
        "--json",
        s(&native),
    ]));
    let n = json(&native);
    assert!(n["successes"].as_u64().expect("successes") >= 1, "{n}");
    let native_cube = n["perception"]["cube_error_mm"]["all"]
        .as_f64()
        .expect("cube error");
    assert!(
        (native_cube - cube).abs() < 3.0,
        "{native_cube} vs {cube} mm"
    );
    // The engine is chosen at start-up and named; every native kernel gives the same
    // episodes, and a kernel this CPU lacks is refused by name.
    let mut episodes = Vec::new();
    for engine in ["native", "native-portable"] {
        let out = dir.join(format!("{engine}.json"));
        let o = pfp(&[
            "eval",
            "--policy",
            s(&model),
            "--episodes",
            "3",
            "--seed",
            "0",
            "--engine",
            engine,
            "--json",
            s(&out),
        ]);
        let text = check(&o);
        assert!(text.contains("engine: native int8 engine"), "{text}");
        let j = json(&out);
        assert!(
            j["engine"].as_str().unwrap_or("").starts_with("native-"),
            "{j}"
        );
        episodes.push(j["results"].clone());
    }
    assert_eq!(episodes[0], episodes[1]);
    let auto = check(&pfp(&["eval", "--policy", s(&model), "--episodes", "1"]));
    assert!(auto.contains("(auto: fastest per step here"), "{auto}");
    let lacking = ["avx512-vnni", "avx-vnni", "avx2", "neon-dot"]
        .into_iter()
        .map(|k| k.parse::<pfp_net::Int8Kernel>().expect("kernel"))
        .find(|k| !k.usable());
    if let Some(k) = lacking {
        let o = pfp(&[
            "eval",
            "--policy",
            s(&model),
            "--episodes",
            "1",
            "--engine",
            &format!("native-{k}"),
        ]);
        let text = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && text.contains("cannot run"), "{text}");
    }
    let ops = check(&pfp(&[
        "eval",
        "--policy",
        s(&model),
        "--episodes",
        "1",
        "--engine",
        "ort-integer",
    ]));
    assert!(ops.contains("integer kernels"), "{ops}");
    // `native:` takes a quantized ONNX file only.
    let bad = pfp(&[
        "eval",
        "--policy",
        "native:model.safetensors",
        "--episodes",
        "1",
    ]);
    let text = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && text.contains("quantized ONNX"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Batched evaluation (several episodes per worker in lockstep, one batched inference per
/// step, slots refilled as episodes end) gives exactly the unbatched episodes.
#[test]
fn batched_evaluation_is_bit_identical_to_one_episode_at_a_time() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/pfp_int8.onnx");
    let dir = temp("batched");
    let run = |batch: &str, workers: &str| {
        let summary = dir.join(format!("eval_{batch}_{workers}.json"));
        check(&pfp(&[
            "eval",
            "--policy",
            s(&model),
            "--domain",
            "target",
            "--episodes",
            "7",
            "--seed",
            "40",
            "--workers",
            workers,
            "--batch",
            batch,
            "--json",
            s(&summary),
        ]));
        let j = json(&summary);
        assert_eq!(j["batch"].as_u64(), batch.parse().ok());
        j["results"].clone()
    };
    let one = run("1", "1");
    assert_eq!(one.as_array().map(Vec::len), Some(7));
    assert_eq!(run("3", "1"), one, "batch 3, one worker");
    assert_eq!(run("8", "2"), one, "batch 8, two workers");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn broken_model_files_are_clear_errors() {
    let dir = temp("broken");
    let corrupt = dir.join("corrupt.onnx");
    std::fs::write(&corrupt, b"\x08\x01this is not a model").expect("write");
    let truncated = dir.join("truncated.safetensors");
    std::fs::write(&truncated, b"\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":").expect("write");
    for (path, want) in [
        (dir.join("missing.onnx"), "does not exist"),
        (corrupt, "corrupt.onnx"),
        (truncated, "not a PFP model file"),
    ] {
        let o = pfp(&["eval", "--policy", s(&path), "--episodes", "1"]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let o = pfp(&[
        "quantize",
        "--model",
        s(&dir.join("m.onnx")),
        "--bits",
        "3",
        "--out",
        s(&dir.join("q.onnx")),
    ]);
    assert!(!o.status.success());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_study_records_a_row_once_and_a_second_run_reruns_nothing() {
    let dir = temp("study");
    let (work, results) = (dir.join("work"), dir.join("results"));
    let args = [
        "study",
        "--only",
        "quant_32",
        "--episodes",
        "2",
        "--out",
        s(&work),
        "--results",
        s(&results),
    ];
    let first = check(&pfp(&args));
    assert!(first.contains("[study] pfp eval"), "{first}");
    let row = json(&results.join("runs/quant_32.json"));
    assert_eq!(row["evals"]["train"]["episodes"], 2);
    assert_eq!(row["evals"]["target"]["episodes"], 2);
    assert_eq!(row["bits"], 32);
    assert!(
        row["commands"][0]["command"]
            .as_str()
            .is_some_and(|c| c.starts_with("pfp eval --policy assets/models/pfp_fp32.onnx"))
    );
    let second = check(&pfp(&args));
    assert!(second.contains("quant_32: recorded"), "{second}");
    assert!(
        !second.contains("[study] pfp "),
        "nothing runs again: {second}"
    );
    let all = json(&results.join("results.json"));
    assert_eq!(all["rows"].as_array().map(Vec::len), Some(1));
    let report = std::fs::read_to_string(results.join("README.md")).expect("report");
    assert!(report.contains("| fp32 |"), "{report}");
    assert!(check(&pfp(&["study", "--list", "--results", s(&results)])).contains("recorded"));
    std::fs::remove_dir_all(&dir).ok();
}
