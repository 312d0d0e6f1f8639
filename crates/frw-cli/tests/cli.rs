//! End-to-end tests of the built `frw` binary on the bundled configs.
//!
//! (Over 600 lines on purpose: one test binary for every end-to-end test, since each
//! file under `tests/` links a binary of its own.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn frw(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_frw"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn json(args: &[&str], dir: &Path) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let out = frw(&a, dir);
    assert!(
        out.status.success(),
        "frw {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("frw {args:?}: stdout is not one JSON object: {e}"))
}

/// `frw twin --json` of 30 s cases from the diagnosis's nominal model into `dir/twin`.
fn twin(dir: &Path, extra: &[&str]) -> Value {
    let model = config("diagnose_nominal.toml");
    let mut args = vec![
        "twin",
        "--model",
        &model,
        "--out",
        "twin",
        "--duration",
        "30",
    ];
    args.extend_from_slice(extra);
    json(&args, dir)
}

fn config(name: &str) -> String {
    root().join("configs").join(name).display().to_string()
}

fn fails(args: &[&str], dir: &Path, needles: &[&str]) -> String {
    let out = frw(args, dir);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!out.status.success(), "frw {args:?} should fail");
    for n in needles {
        assert!(err.contains(n), "frw {args:?}: stderr lacks `{n}`:\n{err}");
    }
    err
}

#[test]
fn run_writes_a_log_and_prints_the_documented_keys() {
    let d = tempfile::tempdir().unwrap();
    for cfg in ["m113_frw.toml", "paper_linear.toml", "paper_nonlinear.toml"] {
        let log = d.path().join(cfg.replace(".toml", ".mcap"));
        let csv = d.path().join(cfg.replace(".toml", ".csv"));
        let v = json(
            &[
                "run",
                &config(cfg),
                "-o",
                log.to_str().unwrap(),
                "--csv",
                csv.to_str().unwrap(),
            ],
            d.path(),
        );
        for key in [
            "scenario",
            "mode",
            "contact",
            "static_loads",
            "metrics",
            "comfort",
            "outputs",
            "samples",
            "elapsed_s",
        ] {
            assert!(v.get(key).is_some(), "{cfg}: missing key {key}");
        }
        for name in &frw_core::channels::NAMES[1..] {
            assert!(
                v["metrics"][name]["rms"].is_f64(),
                "{cfg}: metrics.{name}.rms"
            );
        }
        assert!(v["comfort"]["cg"]["a_w"].as_f64().unwrap() > 0.0);
        assert!(v["comfort"]["seat"]["vdv"].as_f64().unwrap() > 0.0);
        assert!(log.exists() && csv.exists());
        check_log(&log, v["samples"].as_u64().unwrap());
    }
}

/// Checks a run's log: time stamps rising and sequence numbers counting 1, 2, … on
/// each channel; `/state` holds every sample; `/tf`, `/scene` and `/track` decode as
/// Foxglove's messages (protobuf, with the `foxglove` crate's own descriptors) or
/// carry Foxglove's published JSON schemas; the wheels spin.
fn check_log(path: &Path, samples: u64) {
    use foxglove::Encode as _;
    use foxglove::schemas::{FrameTransforms, SceneUpdate};
    use prost::Message as _;
    let bytes = std::fs::read(path).unwrap();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    let mut last = std::collections::BTreeMap::<String, u64>::new();
    let mut spin = vec![];
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let topic = msg.channel.topic.clone();
        let prev = last.insert(topic.clone(), msg.log_time);
        assert!(
            prev.is_none_or(|p| p < msg.log_time),
            "{topic}: time stamps not increasing"
        );
        let n = counts.entry(topic.clone()).or_default();
        *n += 1;
        assert_eq!(
            u64::from(msg.sequence),
            *n,
            "{topic}: sequence numbers per channel"
        );
        let schema = msg.channel.schema.as_ref().unwrap();
        let official = match topic.as_str() {
            "/tf" => Some(FrameTransforms::get_schema().unwrap()),
            "/scene" | "/track" => Some(SceneUpdate::get_schema().unwrap()),
            _ => None,
        };
        if schema.encoding == "protobuf" {
            assert_eq!(msg.channel.message_encoding, "protobuf");
            match official {
                Some(o) => {
                    assert_eq!(schema.name, o.name, "{topic}");
                    assert_eq!(schema.data.as_ref(), o.data.as_ref(), "{topic}: schema");
                    if topic == "/tf" {
                        let tf = FrameTransforms::decode(msg.data.as_ref()).unwrap();
                        assert_eq!(tf.transforms.len(), 6);
                        spin.push(tf.transforms[1].rotation.unwrap().y);
                    } else {
                        let scene = SceneUpdate::decode(msg.data.as_ref()).unwrap();
                        assert!(!scene.entities.is_empty(), "{topic}: no entities");
                    }
                }
                None => {
                    if topic == "/state" {
                        assert_eq!(schema.name, "frw.State");
                        let fields = frw_io::proto::decode_state(&msg.data).unwrap();
                        assert_eq!(fields.len(), frw_core::channels::N_CHANNELS);
                    }
                }
            }
            continue;
        }
        assert_eq!(schema.encoding, "jsonschema");
        let s: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(s["type"], "object");
        match topic.as_str() {
            "/tf" => assert_eq!(
                schema.data.as_ref(),
                frw_io::mcap_log::FRAME_TRANSFORMS_JSON_SCHEMA.as_bytes()
            ),
            "/scene" | "/track" => assert_eq!(
                schema.data.as_ref(),
                frw_io::mcap_log::SCENE_UPDATE_JSON_SCHEMA.as_bytes()
            ),
            _ => {}
        }
        let m: Value = serde_json::from_slice(&msg.data).unwrap();
        for req in s["required"].as_array().into_iter().flatten() {
            assert!(
                m.get(req.as_str().unwrap()).is_some(),
                "{}: message lacks required {req}",
                schema.name
            );
        }
        if topic == "/tf" {
            spin.push(m["transforms"][1]["rotation"]["y"].as_f64().unwrap());
        }
    }
    assert_eq!(counts["/state"], samples);
    assert!(counts["/tf"] > 1 && counts["/track"] == counts["/tf"]);
    // the road strip is re-sent by distance, far less often than the frames
    assert!(counts["/scene"] >= 1 && counts["/scene"] * 10 < counts["/tf"]);
    assert!(
        spin.windows(2).any(|w| (w[1] - w[0]).abs() > 1e-3),
        "the wheels do not spin"
    );
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
}

#[test]
fn a_protobuf_log_holds_the_run_of_the_json_log_at_single_precision() {
    let d = tempfile::tempdir().unwrap();
    let (json_log, pb_log, csv) = (
        d.path().join("j.mcap"),
        d.path().join("p.mcap"),
        d.path().join("run.csv"),
    );
    let cfg = config("m113_frw.toml");
    let a = json(
        &[
            "run",
            &cfg,
            "-o",
            json_log.to_str().unwrap(),
            "--encoding",
            "json",
            "--csv",
            csv.to_str().unwrap(),
        ],
        d.path(),
    );
    let b = json(
        &[
            "run",
            &cfg,
            "-o",
            pb_log.to_str().unwrap(),
            "--encoding",
            "protobuf",
        ],
        d.path(),
    );
    assert_eq!(
        (
            a["outputs"]["encoding"].as_str(),
            b["outputs"]["encoding"].as_str()
        ),
        (Some("json"), Some("protobuf"))
    );
    check_log(&pb_log, b["samples"].as_u64().unwrap());
    check_log(&json_log, a["samples"].as_u64().unwrap());
    let exact = frw_io::mcap_log::read_log(&csv).unwrap().channels;
    let (j, p) = (
        frw_io::mcap_log::read_log(&json_log).unwrap().channels,
        frw_io::mcap_log::read_log(&pb_log).unwrap().channels,
    );
    assert_eq!(j.names, exact.names);
    assert_eq!(p.names, exact.names);
    for (k, name) in exact.names.iter().enumerate() {
        for (r, &x) in exact.columns[k].iter().enumerate() {
            let (xj, xp) = (j.columns[k][r], p.columns[k][r]);
            // JSON: 7 significant digits (t: 12); protobuf: f32 (t: f64), exactly.
            let digits = if k == 0 { 12 } else { 7 };
            let half_unit = 0.5 * 10f64.powi(1 - digits) * x.abs() * (1.0 + 1e-12);
            assert!(
                (xj - x).abs() <= half_unit,
                "{name}[{r}]: JSON {xj} against {x}"
            );
            let want = if k == 0 { x } else { f64::from(x as f32) };
            assert_eq!(xp, want, "{name}[{r}]: protobuf");
        }
    }
}

#[test]
fn compare_reproduces_the_direction_of_the_papers_result() {
    let d = tempfile::tempdir().unwrap();
    let report = d.path().join("rep");
    let v = json(
        &[
            "compare",
            &config("paper_linear.toml"),
            &config("paper_nonlinear.toml"),
            "--report",
            report.to_str().unwrap(),
        ],
        d.path(),
    );
    let rows = v["comparison"].as_array().unwrap();
    let ba = rows.iter().find(|r| r["name"] == "body_acc").unwrap();
    assert!(ba["rms_variation_pct"].as_f64().unwrap() < -20.0, "{ba}");
    assert!(report.join("index.md").exists() && report.join("body_acc_psd.svg").exists());
    let index = std::fs::read_to_string(report.join("index.md")).unwrap();
    assert!(index.contains("Table 5") && index.contains("road_psd.svg"));
}

#[test]
fn modes_reproduce_table_3_with_the_reference_stiffness() {
    let d = tempfile::tempdir().unwrap();
    let v = json(
        &[
            "modes",
            &config("paper_linear.toml"),
            "--wheel-stiffness",
            "6.24e5",
        ],
        d.path(),
    );
    let und = v["undamped"].as_array().unwrap();
    let f = |label: &str| {
        und.iter().find(|m| m["label"] == label).unwrap()["freq_hz"]
            .as_f64()
            .unwrap()
    };
    assert!((f("hull bounce") - 1.485).abs() < 0.01);
    assert!((f("wheel 1st bounce") - 12.75).abs() < 0.01);
    // Overdamped modes appear as pairs of real eigenvalues, so there are at least 7 entries.
    let damped = v["damped"].as_array().unwrap();
    assert!(
        damped.len() >= 7
            && damped
                .iter()
                .all(|m| m["damping_ratio"].as_f64().unwrap() > 0.0)
    );
}

#[test]
fn road_fit_spectra_check() {
    let d = tempfile::tempdir().unwrap();
    let road = d.path().join("road.csv");
    let v = json(
        &[
            "road",
            "--class",
            "C",
            "--length",
            "1000",
            "--seed",
            "4",
            "-o",
            road.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(v["max_band_deviation_db"].as_f64().unwrap() < 3.0);
    assert!(v["within_1_5_db"].is_boolean() && road.exists());
    let data = root().join("data/frw_load_deflection_synthetic.csv");
    let v = json(&["fit-wheel", data.to_str().unwrap()], d.path());
    assert!(
        v["quadratic"]["adj_r_squared"].as_f64().unwrap()
            > v["linear"]["adj_r_squared"].as_f64().unwrap()
    );
    let log = d.path().join("r.mcap");
    let csv = d.path().join("r.csv");
    json(
        &[
            "run",
            &config("paper_nonlinear.toml"),
            "-o",
            log.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
        d.path(),
    );
    for file in [&log, &csv] {
        let v = json(
            &["spectra", file.to_str().unwrap(), "--channel", "body_acc"],
            d.path(),
        );
        assert!(
            v["psd"].as_array().unwrap().len() > 10
                && v["bands"].is_array()
                && v["peaks"].is_array()
        );
    }
    let v = json(&["check", &config("m113_frw.toml")], d.path());
    assert_eq!(v["valid"], true);
    let w: f64 = v["static_loads"]["W"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .sum();
    assert!((w - (5109.0 + 5.0 * 113.5) * 9.81).abs() < 1e-3);
    fails(
        &["spectra", log.to_str().unwrap(), "--channel", "body_ac"],
        d.path(),
        &["did you mean `body_acc`"],
    );
}

#[test]
fn synthetic_wheel_data_is_what_its_generator_makes() {
    // data/frw_load_deflection_synthetic.csv: 40 samples to 39 mm, σ = 1200 N, seed 7.
    let (x, y) = frw_core::wheel::synthetic_samples(40, 0.039, 1200.0, 7);
    let path = root().join("data/frw_load_deflection_synthetic.csv");
    let mut text = String::from(
        "# SYNTHETIC load-deflection data, not a measurement: F = 2.01e5*d + 3.47e7*d^2 (Table 1)\n\
         # plus Gaussian noise sigma = 1200 N, 40 deflections evenly spaced to 39 mm, ChaCha20 seed 7.\n\
         # Regenerate: FRW_REGENERATE=1 cargo test -p frw-cli synthetic_wheel_data\n\
         deflection,load\n",
    );
    for (a, b) in x.iter().zip(&y) {
        text.push_str(&format!("{a},{b}\n"));
    }
    if std::env::var_os("FRW_REGENERATE").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
}

#[test]
fn bad_input_gets_a_clear_error_and_nonzero_exit() {
    let d = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let s = write("typo.toml", "[vehicle]\nhull_mas = 5109.0\n");
    fails(
        &["run", &s],
        d.path(),
        &["typo.toml:2:", "hull_mas", "did you mean `hull_mass`"],
    );
    let s = write("type.toml", "[run]\nspeed = \"fast\"\n");
    fails(&["check", &s], d.path(), &["type.toml:2:"]);
    let s = write("mass.toml", "[vehicle]\nhull_mass = -1.0\n");
    fails(
        &["run", &s],
        d.path(),
        &["mass.toml:2:", "vehicle.hull_mass"],
    );
    let s = write("speed.toml", "[run]\nspeed = 0.0\n");
    fails(&["run", &s], d.path(), &["run.speed"]);
    let s = write("profile.toml", "[road]\nprofile = \"missing.csv\"\n");
    fails(
        &["run", &s],
        d.path(),
        &["profile.toml:2:", "missing.csv", "does not exist"],
    );
    let s = write("dt.toml", "[run]\ndt = 0.05\noutput_rate = 20.0\n");
    fails(
        &["run", &s],
        d.path(),
        &["dt.toml:2:", "too large for stability", "run.dt"],
    );
    let out = d.path().join("no/such/dir/run.mcap");
    fails(
        &["run", &config("m113_frw.toml"), "-o", out.to_str().unwrap()],
        d.path(),
        &["no/such/dir"],
    );
    assert!(!out.exists());
    fails(&["run", "missing.toml"], d.path(), &["missing.toml"]);
    fails(
        &[
            "fit-wheel",
            &write("bad.csv", "deflection,load\n0.01,abc\n"),
        ],
        d.path(),
        &["bad.csv: line 2", "not a number"],
    );
    fails(
        &[
            "spectra",
            &write("junk.mcap", "not an mcap file at all"),
            "--channel",
            "body_acc",
        ],
        d.path(),
        &["junk.mcap", "MCAP"],
    );
}

#[test]
fn a_killed_run_leaves_no_partial_log() {
    let d = tempfile::tempdir().unwrap();
    let s = d.path().join("long.toml");
    std::fs::write(&s, "[run]\nduration = 3000.0\n").unwrap();
    let out = d.path().join("long.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_frw"))
        .args(["run", s.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(400));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists(), "a killed run left {}", out.display());
}

#[test]
fn a_run_that_diverges_midway_leaves_no_log_and_no_temporary() {
    // A wheel that stiffens steeply with compression: stable where linearised, so the
    // scenario passes its checks, but it blows up once class H (faded in over 200 m)
    // compresses it, near t = 8 s: some 800 samples into the log, three batches of which
    // the writer thread has already written.
    let d = tempfile::tempdir().unwrap();
    let s = d.path().join("blowup.toml");
    std::fs::write(
        &s,
        "mode = \"paper\"\n[wheel]\nlaw = \"quadratic\"\nk1 = 2.0e5\nk2 = 1.0e8\n\
         [road]\nclass = \"H\"\nlead_in = 200.0\n[run]\ndt = 0.01\noutput_rate = 100.0\nduration = 20.0\n",
    )
    .unwrap();
    let out = d.path().join("blowup.mcap");
    fails(
        &["run", s.to_str().unwrap(), "-o", out.to_str().unwrap()],
        d.path(),
        &["diverged at t = 7."],
    );
    let left: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["blowup.toml"], "files left behind: {left:?}");
}

#[test]
fn sweeps_are_identical_on_any_thread_count_and_bad_specs_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let base = root().join("configs/paper_nonlinear.toml");
    let spec = d.path().join("s.toml");
    std::fs::write(
        &spec,
        format!(
            "base = {:?}\n[axes]\nspeed = {{ start = 5.0, stop = 15.0, num = 3 }}\nclass = [\"C\", \"D\"]\nduration = [5.0]\n[ride_limit]\na_w = [0.5]\nposition = \"cg\"\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    let s = spec.to_str().unwrap();
    let one = json(&["sweep", s, "--threads", "1"], d.path());
    let two = json(
        &[
            "sweep",
            s,
            "--threads",
            "2",
            "-o",
            d.path().join("r.csv").to_str().unwrap(),
        ],
        d.path(),
    );
    assert_eq!(one["points"], 6);
    assert_eq!(
        one["rows"], two["rows"],
        "results depend on the thread count"
    );
    assert_eq!(one["limits"].as_array().unwrap().len(), 2);
    // --json-lines: the same rows, one line each in grid order, then the summary
    let out = frw(&["sweep", s, "--json-lines"], d.path());
    assert!(out.status.success());
    let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 7);
    let streamed: Vec<Value> = lines[..6].iter().map(|l| l["row"].clone()).collect();
    assert_eq!(Value::Array(streamed), one["rows"]);
    assert_eq!(lines[6]["summary"]["limits"], one["limits"]);
    assert!(lines[6]["summary"].get("rows").is_none());
    fails(
        &["sweep", s, "--json-lines", "--json"],
        d.path(),
        &["--json or --json-lines"],
    );
    // the text table: long keys and coordinates in columns of their own, to 6 digits
    let long = d.path().join("long.toml");
    std::fs::write(
        &long,
        format!(
            "base = {:?}\n[axes]\nduration = [1.0]\n\"vehicle.hull_mass\" = {{ start = 4500.0, stop = 5500.0, num = 4 }}\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    let out = frw(&["sweep", long.to_str().unwrap()], d.path());
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let table: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .take(5)
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(
        table[0],
        [
            "run.duration",
            "vehicle.hull_mass",
            "BA",
            "RMS",
            "a_w",
            "cg",
            "a_w",
            "seat"
        ],
        "{text}"
    );
    assert_eq!(table[2][..2], ["1", "4833.33"], "{text}");
    assert!(table[1..].iter().all(|r| r.len() == 5), "{text}");
    let csv = std::fs::read_to_string(d.path().join("r.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .starts_with("index,road.class,run.duration,run.speed,body_z.max")
    );
    let bad = |name: &str, axes: &str, needles: &[&str]| {
        let p = d.path().join(name);
        std::fs::write(
            &p,
            format!("base = {:?}\n{axes}", base.display().to_string()),
        )
        .unwrap();
        fails(&["sweep", p.to_str().unwrap()], d.path(), needles);
    };
    bad(
        "unknown.toml",
        "[axes]\nsped = [1.0]\n",
        &["unknown axis `sped`", "did you mean `speed`"],
    );
    bad(
        "empty.toml",
        "[axes]\nspeed = []\n",
        &["axis `speed` has no values"],
    );
    bad(
        "range.toml",
        "[axes]\nspeed = { start = 1.0, stop = 2.0, num = 0 }\n",
        &["no values"],
    );
    bad(
        "conflict.toml",
        "[axes]\nspeed = [5.0]\n\"run.speed\" = [6.0]\n",
        &["both set run.speed"],
    );
    bad("noaxes.toml", "[axes]\n", &["[axes] is empty"]);
    bad(
        "value.toml",
        "[axes]\nspeed = [-1.0]\n",
        &["point 0", "run.speed"],
    );
    bad(
        "limit.toml",
        "[axes]\nclass = [\"C\"]\n[ride_limit]\na_w = [1.0]\n",
        &["needs a speed axis"],
    );
}

#[test]
fn twin_then_diagnose_in_separate_processes_finds_the_hidden_effect() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = config("diagnose_nominal.toml");
    let t = twin(d, &["--effects", "damper_asymmetry", "--seed", "5"]);
    let case = &t["cases"][0];
    std::fs::write(
        d.join("plan.toml"),
        "[plan]\nclasses = [\"C\", \"E\"]\nspeeds = [5.0, 10.0, 15.0]\nduration = 25.0\nrehearse = 1\n",
    )
    .unwrap();
    let (fit, hold) = (
        case["fit"].as_str().unwrap(),
        case["holdout"].as_str().unwrap(),
    );
    // the runs hold no answer: only dictionary channels and the speed
    let header = std::fs::read_to_string(d.join(fit)).unwrap();
    let header = header.lines().next().unwrap();
    assert!(!header.contains("damper"), "{header}");
    let v = json(
        &[
            "diagnose",
            "--model",
            &model,
            "--fit",
            fit,
            "--holdout",
            hold,
            "--report",
            "rep",
            "--corrected",
            "fixed.toml",
            "--plan",
            "plan.toml",
        ],
        d,
    );
    for key in [
        "gap_fit",
        "gap_holdout",
        "candidates",
        "verdict",
        "sensors",
        "shrink",
        "params",
        "drift",
        "corrected",
        "spectra",
        "fingerprint",
        "limits",
        "next_test",
    ] {
        assert!(v.get(key).is_some(), "no `{key}` in the diagnosis");
    }
    // how sure: weights that add up to one, heaviest first, the winner on top; every
    // value inside its interval
    let weights = v["verdict"]["weights"].as_array().unwrap();
    let total: f64 = weights.iter().map(|w| w["weight"].as_f64().unwrap()).sum();
    assert!((total - 1.0).abs() < 1e-9, "{weights:?}");
    assert_eq!(weights[0]["hypothesis"], "damper_asymmetry", "{weights:?}");
    for p in v["params"].as_array().unwrap() {
        let (lo, hi, x) = (
            p["interval"][0].as_f64().unwrap(),
            p["interval"][1].as_f64().unwrap(),
            p["value"].as_f64().unwrap(),
        );
        assert!(lo <= x && x <= hi, "{p}");
    }
    // the ride-limited speed with its band, in the report and the corrected file's head
    let band = &v["limits"][0];
    assert_eq!(band["criterion"], "absorbed_power", "{band}");
    // the next test: the plan's 2 classes × 3 speeds ranked, written as a scenario and
    // a measurement plan
    let nt = &v["next_test"];
    assert_eq!(nt["ranking"].as_array().unwrap().len(), 6, "{nt}");
    // one rehearsal, of the best-separated test: each hypothesis's twin diagnosed in
    // turn, both when it settles, the first not recovered last when it does not
    let rehearsal = &nt["ranking"][0]["rehearsal"];
    let said = rehearsal["said"].as_array().unwrap();
    let hypotheses = nt["hypotheses"].as_array().unwrap();
    assert_eq!(hypotheses.len(), 2, "{nt}");
    if rehearsal["settled"].as_bool().unwrap() {
        assert_eq!(said.len(), 2, "{nt}");
    } else {
        assert!(!said.is_empty() && said.len() <= 2, "{nt}");
    }
    assert!(
        said.iter().all(|s| hypotheses.contains(&s["hypothesis"])),
        "{nt}"
    );
    assert!(nt["ranking"][1]["rehearsal"].is_null(), "{nt}");
    // and in the report: the ranking as bars and as its table
    let index = std::fs::read_to_string(d.join("rep").join("index.md")).unwrap();
    assert!(
        index.contains("![next test](next_test.svg)") && index.contains("rehearsal"),
        "{index}"
    );
    assert!(d.join("rep").join("next_test.svg").exists());
    let plan = std::fs::read_to_string(d.join("next_test_plan.toml")).unwrap();
    assert!(
        plan.contains("[test]") && plan.contains("speed ="),
        "{plan}"
    );
    assert_eq!(json(&["check", "next_test.toml"], d)["valid"], true);
    assert_eq!(v["verdict"]["kind"], "effect", "{}", v["verdict"]);
    assert_eq!(
        v["verdict"]["effects"][0], "damper_asymmetry",
        "{}",
        v["verdict"]
    );
    let answer: Value = serde_json::from_str(
        &std::fs::read_to_string(d.join(case["answer"].as_str().unwrap())).unwrap(),
    )
    .unwrap();
    let truth = answer["magnitude"][0][1].as_f64().unwrap();
    let fitted = v["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["key"] == "effects.damper.rebound_ratio")
        .unwrap()["value"]
        .as_f64()
        .unwrap();
    assert!((fitted / truth - 1.0).abs() < 0.03, "{fitted} vs {truth}");
    // the corrected scenario is a valid scenario with the effect on
    let c = json(&["check", "fixed.toml"], d);
    assert_eq!(c["valid"], true, "{c}");
    let text = std::fs::read_to_string(d.join("fixed.toml")).unwrap();
    assert!(text.contains("[effects.damper]"), "{text}");
    assert!(
        text.contains("# absorbed power 6 W at the seat: "),
        "{text}"
    );
    for f in [
        "index.md",
        "gap_map.svg",
        "candidates.svg",
        "windows.svg",
        "psd_body_acc.svg",
        "weights.svg",
        "intervals.svg",
    ] {
        assert!(d.join("rep").join(f).exists(), "report lacks {f}");
    }
}

/// `--road estimate`: the road estimated from the channels of both runs, the road
/// channel set against it, each estimate written as a course profile that `frw run`
/// drives over.
#[test]
fn an_estimated_road_is_reported_and_written_as_a_course_frw_run_takes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = config("diagnose_nominal.toml");
    let t = twin(d, &["--effects", "none", "--class", "D", "--seed", "4"]);
    let case = &t["cases"][0];
    let v = json(
        &[
            "diagnose",
            "--model",
            &model,
            "--fit",
            case["fit"].as_str().unwrap(),
            "--holdout",
            case["holdout"].as_str().unwrap(),
            "--road",
            "estimate",
        ],
        d,
    );
    let roads = v["roads"].as_array().unwrap();
    assert_eq!(roads.len(), 2, "{roads:?}");
    for r in roads {
        // a twin's road channel is the road: the estimate reads it at its own gain
        let c = &r["against_measured"];
        assert!((c["gain"].as_f64().unwrap() - 1.0).abs() < 0.1, "{c}");
        assert!(c["finding"].is_null(), "{c}");
        // with deflections at every station, every band up to 20 Hz
        let bands = r["bands"].as_array().unwrap();
        let low: Vec<_> = bands
            .iter()
            .filter(|b| b["center"].as_f64().unwrap() <= 20.0)
            .collect();
        assert!(
            low.len() >= 15 && low.iter().all(|b| b["resolved"] == true),
            "{low:?}"
        );
    }
    let files = v["road_files"].as_array().unwrap();
    assert_eq!(files.len(), 2);
    let file = files[0].as_str().unwrap();
    std::fs::write(
        d.join("over_it.toml"),
        format!(
            "mode = \"physical\"\n[road]\nprofile = \"{file}\"\n[run]\nspeed = {}\nduration = 10.0\n",
            roads[0]["speed"].as_f64().unwrap()
        ),
    )
    .unwrap();
    let run = json(&["run", "over_it.toml", "-o", "over_it.mcap"], d);
    assert!(run["samples"].as_u64().unwrap() > 0, "{run}");
    assert!(run.get("metrics").is_some(), "{run}");
}

#[test]
fn diagnose_refuses_bad_runs_with_the_place_and_a_fix() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = config("diagnose_nominal.toml");
    let mut csv = String::from("t,road_1,body_accel\n");
    for k in 0..100 {
        csv.push_str(&format!("{},0,0\n", k as f64 * 0.005));
    }
    std::fs::write(d.join("bad.csv"), &csv).unwrap();
    fails(
        &["diagnose", "--model", &model, "--fit", "bad.csv"],
        d,
        &["bad.csv", "body_accel", "did you mean `body_acc`"],
    );
    fails(
        &["diagnose", "--model", &model, "--fit", "missing.csv"],
        d,
        &["missing.csv"],
    );
    fails(
        &[
            "diagnose", "--model", &model, "--fit", "bad.csv", "--only", "bumpstop",
        ],
        d,
        &[
            "`only`: bumpstop (is not a candidate effect)",
            "did you mean `bump_stop`",
        ],
    );
    // a plan with an unknown key, or with no class, is refused with the file and line
    for (plan, said) in [
        ("[plan]\nspeed = [5.0]\n", &["plan.toml", "2", "speed"][..]),
        (
            "[plan]\nclasses = []\n",
            &["plan `classes`", "at least one road class"],
        ),
    ] {
        std::fs::write(d.join("plan.toml"), plan).unwrap();
        let args = [
            "diagnose",
            "--model",
            &model,
            "--fit",
            "bad.csv",
            "--plan",
            "plan.toml",
        ];
        fails(&args, d, said);
    }
    assert!(
        !d.join("corrected.toml").exists(),
        "a failed diagnosis wrote a corrected scenario"
    );
}

#[test]
fn a_logger_rate_and_channel_set_twin_diagnoses_to_a_named_sensor_fault() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = config("diagnose_nominal.toml");
    let t = twin(
        d,
        &[
            "--effects",
            "sensor_polarity",
            "--rate",
            "500",
            "--channels",
            "body_acc,pitch_rate,defl_1,defl_3,defl_5,load_1,load_3,load_5",
        ],
    );
    let case = &t["cases"][0];
    let fit = case["fit"].as_str().unwrap();
    let text = std::fs::read_to_string(d.join(fit)).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,speed,road_1,body_acc,pitch_rate,defl_1,defl_3,defl_5,load_1,load_3,load_5"
    );
    let t1: f64 = lines
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (t1 - 0.002).abs() < 1e-9,
        "second sample at {t1} s, not 2 ms"
    );
    let answer: Value = serde_json::from_str(
        &std::fs::read_to_string(d.join(case["answer"].as_str().unwrap())).unwrap(),
    )
    .unwrap();
    let faulty = answer["fault_channel"].as_str().unwrap();
    let out = frw(
        &[
            "diagnose",
            "--model",
            &model,
            "--fit",
            fit,
            "--holdout",
            case["holdout"].as_str().unwrap(),
            "--corrected",
            "c.toml",
        ],
        d,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("verdict: SENSOR"), "{text}");
    assert!(
        text.contains(&format!("sensor fault: {faulty}")) && text.contains("polarity flipped"),
        "{text}"
    );
}

#[test]
fn the_shock_course_reports_the_peak_and_every_run_its_absorbed_power() {
    let dir = tempfile::tempdir().unwrap();
    let v = json(
        &["run", &config("shock_half_round.toml"), "--no-log"],
        dir.path(),
    );
    let shock = v["shock"].as_array().unwrap();
    assert_eq!(shock.len(), 1, "{v}");
    assert_eq!(shock[0]["shape"], "half_round");
    let peak = shock[0]["peak_g"].as_f64().unwrap();
    assert!(peak > 0.1 && peak < 20.0, "{peak} g");
    for pos in ["cg", "seat"] {
        let p = v["comfort"][pos]["absorbed_power"].as_f64().unwrap();
        assert!(p > 0.0, "{pos}: {p} W");
    }
    // the text output has both tables
    let out = frw(
        &["run", &config("shock_half_round.toml"), "--no-log"],
        dir.path(),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Shock at the seat") && text.contains("P W"),
        "{text}"
    );
    // a random road has no shock table
    let v = json(&["run", &config("m113_frw.toml"), "--no-log"], dir.path());
    assert!(v["shock"].as_array().unwrap().is_empty());
}

#[test]
fn virtual_sensors_in_a_scenario_become_log_channels_in_their_units() {
    let d = tempfile::tempdir().unwrap();
    let s = d.path().join("s.toml");
    std::fs::write(
        &s,
        "[run]\nduration = 2.0\nspeed = { t = [0.0, 2.0], v = [8.0, 12.0] }\n\
         [[sensors]]\nname = \"acc_seat_z\"\nkind = \"seat\"\nunit = \"g\"\ngravity = true\n\
         [[sensors]]\nname = \"pot_3\"\nkind = \"deflection\"\nstation = 3\nunit = \"mm\"\n",
    )
    .unwrap();
    let out = frw(
        &["run", "s.toml", "--csv", "r.csv", "-o", "r.mcap"],
        d.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(d.path().join("r.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (seat, pot) = (col("acc_seat_z"), col("pot_3"));
    let (acc, pacc, defl) = (col("body_acc"), col("pitch_acc"), col("defl_3"));
    for line in lines.skip(1).take(300) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        // the seat at comfort.seat_x = 0.5 m, in g with gravity; the pot in mm
        let want = (v[acc] + 0.5 * v[pacc] + 9.80665) / 9.80665;
        assert!(
            (v[seat] - want).abs() < 1e-9 * want.abs().max(1.0),
            "{line}"
        );
        assert!((v[pot] - 1e3 * v[defl]).abs() < 1e-9, "{line}");
    }
    // and in the MCAP log, on a topic of its own
    let bytes = std::fs::read(d.path().join("r.mcap")).unwrap();
    assert!(
        bytes.windows(8).any(|w| w == b"/sensors"),
        "no /sensors channel in the log"
    );
    // a scenario's sensor may not name a file column
    std::fs::write(
        &s,
        "[[sensors]]\nname = \"a\"\nkind = \"pitch_rate\"\ncolumn = \"GYRO\"\n",
    )
    .unwrap();
    fails(
        &["run", "s.toml"],
        d.path(),
        &["s.toml:4", "sensors[0].column"],
    );
}

#[test]
fn a_logger_twin_is_described_and_bad_descriptions_are_refused_with_the_place() {
    let d = tempfile::tempdir().unwrap();
    let model = config("diagnose_nominal.toml");
    let v = json(
        &[
            "twin",
            "--model",
            &model,
            "--out",
            "tw",
            "--duration",
            "30",
            "--layout",
            "logger",
            "--effects",
            "none",
        ],
        d.path(),
    );
    let m = PathBuf::from(v["cases"][0]["measurement"].as_str().unwrap());
    let m = if m.is_absolute() { m } else { d.path().join(m) };
    let runs = m.parent().unwrap();
    let text = std::fs::read_to_string(&m).unwrap();
    assert!(
        text.contains("ACC_SEAT_Z") && text.contains("km/h"),
        "{text}"
    );
    let csv = std::fs::read_to_string(runs.join("case_000_fit.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("TIME,VEH_SPEED,ACC_SEAT_Z,GYRO_PITCH,POT_1"),
        "{header}"
    );
    // 1 kHz with a 2 s gap in the fit run
    let t: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let gaps = t.windows(2).filter(|w| w[1] - w[0] > 1.5e-3).count();
    assert_eq!(gaps, 1);
    assert!(runs.join("case_000_course.csv").exists());
    assert!(d.path().join("tw/ideal/case_000_fit.csv").exists());
    // bad descriptions: each refused before any fit, naming what and where
    let bad = |edit: &dyn Fn(&str) -> String, needles: &[&str]| {
        let p = runs.join("bad.toml");
        std::fs::write(&p, edit(&text)).unwrap();
        fails(
            &[
                "diagnose",
                "--model",
                &model,
                "--measurement",
                p.to_str().unwrap(),
            ],
            d.path(),
            needles,
        );
    };
    bad(
        &|t| t.replacen("column = \"POT_1\"", "column = \"POT_01\"", 1),
        &["no column `POT_01`", "did you mean `POT_1`"],
    );
    bad(
        &|t| t.replacen("unit = \"mm\"", "unit = \"deg\"", 1),
        &["sensors[2].unit", "is not a unit of m", "mm"],
    );
    bad(
        &|t| {
            t.replacen(
                "profile = \"case_000_course.csv\"",
                "profile = \"nope.csv\"",
                1,
            )
        },
        &[
            "bad.toml:5",
            "the course profile",
            "nope.csv does not exist",
        ],
    );
    bad(
        &|t| {
            t.replacen(
                "role = \"holdout\"",
                "role = \"holdout\"\nwindows = [[0.0, 20.0], [10.0, 25.0]]",
                1,
            )
        },
        &["runs[1].windows[1]", "overlaps windows[0]"],
    );
    bad(
        &|t| t.replacen("[align]", "[align]\nstart_at = 3.0", 1),
        &["unknown field `start_at`"],
    );
}

/// A design file of the bundled M113, its shock course and constraints, small enough for
/// a test (`extra` lines appended to `[design]`).
fn small_design(dir: &Path, extra: &str) -> PathBuf {
    let path = dir.join("design.toml");
    let text = format!(
        "[design]\nscenario = \"{}\"\nobjectives = [\"absorbed_power\", \"wheel_load\"]\n\
         budget = 48\ncompare_budget = 24\nparticles = 8\nduration = 8.0\n{extra}\
         [variables]\nk1 = [1.5e5, 1.3e6]\nk2 = [0.0, 6.0e7]\nsuspension_damping = [5.0e3, 4.0e4]\n\
         [[mission]]\nclass = \"C\"\nspeed = 12.0\nweight = 2.0\n\
         [[mission]]\nclass = \"D\"\nspeed = 6.0\nweight = 1.0\n\
         [shock]\nscenario = \"{}\"\nspeed = 5.0\n\
         [constraints]\nshock = 2.5\nlift_off = 0.2\nstatic_deflection = [0.002, 0.08]\n",
        config("m113_frw.toml"),
        config("shock_half_round.toml")
    );
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn design_writes_the_front_its_scenarios_and_plot_and_answers_the_papers_question() {
    let d = tempfile::tempdir().unwrap();
    let file = small_design(d.path(), "");
    let v = json(
        &["design", file.to_str().unwrap(), "--out", "out"],
        d.path(),
    );
    let front = v["front"].as_array().unwrap();
    assert!(!front.is_empty());
    // sorted by the first objective, each feasible, each within the shock limit
    let ride: Vec<f64> = front
        .iter()
        .map(|r| r["objectives"]["absorbed_power"].as_f64().unwrap())
        .collect();
    assert!(ride.windows(2).all(|w| w[0] <= w[1]), "{ride:?}");
    for r in front {
        assert_eq!(r["feasible"], true);
        assert!(r["figures"]["shock"].as_f64().unwrap() <= 2.5);
    }
    // every front design's scenario is a valid scenario with its values
    let csv = std::fs::read_to_string(d.path().join("out/front.csv")).unwrap();
    assert_eq!(csv.lines().count(), front.len() + 1);
    for k in 0..front.len() {
        let sc = d.path().join(format!("out/front_{k:03}.toml"));
        let c = json(&["check", sc.to_str().unwrap()], d.path());
        assert_eq!(c["valid"], true, "{c}");
        let text = std::fs::read_to_string(&sc).unwrap();
        let k2 = front[k]["values"]["k2"].as_f64().unwrap();
        assert!(text.contains(&format!("k2 = {k2:?}")) || text.contains(&format!("k2 = {k2}")));
    }
    let svg = std::fs::read_to_string(d.path().join("out/front.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("bundled design"));
    // three marks, and the quadratic-vs-linear answer in both modes
    assert_eq!(v["marks"].as_array().unwrap().len(), 3);
    let laws = v["laws"].as_array().unwrap();
    let modes: Vec<&str> = laws.iter().map(|l| l["mode"].as_str().unwrap()).collect();
    assert_eq!(modes, ["physical", "paper"]);
    for l in laws {
        assert_eq!(
            l["linear"]["values"].get("k2"),
            None,
            "k2 is not searched for the linear law"
        );
    }
    // the text report says it too, and the same seed gives the same front
    let out = frw(&["design", file.to_str().unwrap()], d.path());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("quadratic against the best linear wheel"),
        "{text}"
    );
    let again = json(&["design", file.to_str().unwrap()], d.path());
    assert_eq!(again["front"], v["front"]);
}

/// Ctrl-C (SIGINT) stops the search after its running generation: the front so far is
/// reported, marked interrupted, with a zero exit.
#[cfg(unix)]
#[test]
fn a_design_stopped_by_ctrl_c_reports_its_front_so_far() {
    let d = tempfile::tempdir().unwrap();
    let file = small_design(d.path(), "");
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replacen("budget = 48", "budget = 100000", 1)).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_frw"))
        .args(["design", file.to_str().unwrap(), "--json"])
        .current_dir(d.path())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{:?}", out.status);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["interrupted"], true, "{v}");
    assert!(!v["front"].as_array().unwrap().is_empty());
}

#[test]
fn a_bad_design_file_is_refused_with_its_line_and_key() {
    let d = tempfile::tempdir().unwrap();
    let file = small_design(d.path(), "budjet = 10\n");
    fails(
        &["design", file.to_str().unwrap()],
        d.path(),
        &["design.toml:", "budjet"],
    );
    let bad = d.path().join("bounds.toml");
    let text = std::fs::read_to_string(small_design(d.path(), ""))
        .unwrap()
        .replace("k1 = [1.5e5, 1.3e6]", "k1 = [1.3e6, 1.5e5]");
    std::fs::write(&bad, text).unwrap();
    fails(
        &["design", bad.to_str().unwrap()],
        d.path(),
        &["variables.k1", "0 < low < high"],
    );
}
