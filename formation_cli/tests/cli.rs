//! The `formation` binary as scripts use it: names, shapes, exit codes, messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_formation"))
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A copy of the example with `from` replaced by `to` (must occur).
fn variant(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(example()).unwrap();
    assert!(text.contains(from), "example lacks `{from}`");
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

fn assert_clean_error(o: &Output, code: i32, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains(needle), "`{needle}` not in: {err}");
}

/// The sweep's critical path and the pipeline depth it asks for (issue 21): 10 hops on the
/// example; at 400 Hz three ticks ahead, at 800 Hz none is enough (said); bad numbers refused.
#[test]
fn check_prints_the_critical_path_and_the_pipeline_depth() {
    let e = example();
    let o = run(&["check", e.to_str().unwrap(), "--rate", "400"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("sweep critical path: 10 hops: world → 2 (velocity)"), "{out}");
    assert!(out.contains("pipeline at 400 Hz: timing pipelined_3 (3 ticks ahead)"), "{out}");
    let o = run(&["check", e.to_str().unwrap(), "--json", "--rate", "800", "--hop-ms", "0.27"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["sweep_critical_path"]["hops"], 10);
    assert_eq!((v["pipeline"]["lookahead"].as_u64(), v["pipeline"]["fits"].as_bool()), (Some(4), Some(false)));
    assert_eq!(v["pipeline"]["timing"], "pipelined_4");
    assert_eq!(v["attitude_wraps"], serde_json::json!([]), "the paper example has no attitude past ±π");
    assert!(!out.contains("warning:"), "{out}");
    let o = run(&["check", e.to_str().unwrap(), "--hop-ms", "0"]);
    assert_ne!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("--hop-ms 0: must be a finite positive number"), "{}", stderr(&o));
}

#[test]
fn check_json_fields_on_the_example() {
    let o = run(&["check", example().to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["n"], 9);
    assert_eq!(v["leaders"], serde_json::json!([1, 2]));
    assert_eq!(v["theta"], 0.0);
    assert_eq!(v["admissible"], true);
    assert_eq!(v["rank_m"], 21);
    let deps = v["deps"].as_array().unwrap();
    assert_eq!(deps.len(), 3);
    let inner: Vec<usize> = deps.iter().map(|d| d["inner"].as_array().unwrap().len()).collect();
    assert_eq!(inner, vec![3, 2, 2]);
    let a = v["assumptions"].as_object().unwrap();
    for key in ["ass_2rootrank", "ass_2rootstab", "ass_c"] {
        assert_eq!(a[key]["ok"], true, "{key}");
    }
    assert_eq!(v["d"].as_array().unwrap().len(), 21, "3 per follower");
    let lap = v["laplacian"].as_array().unwrap();
    assert_eq!(lap.len(), 27);
    assert!(lap.iter().all(|r| r.as_array().unwrap().len() == 27));
    // every block row of M sums to zero (NOTES §1)
    for r in lap {
        let row: Vec<f64> = r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        for c in 0..3 {
            let s: f64 = (0..9).map(|b| row[3 * b + c]).sum();
            assert!(s.abs() < 1e-9);
        }
    }
}

#[test]
fn check_human_and_not_admissible() {
    let o = run(&["check", example().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("admissible"));
    let dir = tempfile::tempdir().unwrap();
    // agents 3 and 4 on the same x: an inner edge with p̃^x = 0 (Assumption ass_2rootrank)
    let p = variant(dir.path(), "na.yaml", "- { id: 4, x: 1,  y: -1", "- { id: 4, x: 0,  y: -1");
    let o = run(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("NOT admissible"));
    let o = run(&["check", p.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["admissible"], false);
    assert_eq!(v["assumptions"]["ass_2rootrank"]["ok"], false);
    // commands that need a design refuse it with exit 1 and one line
    let o = run(&["params", p.to_str().unwrap(), "--agent", "3"]);
    assert_clean_error(&o, 1, "not admissible");
}

#[test]
fn bad_inputs_give_one_clear_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let malformed = d.join("malformed.yaml");
    std::fs::write(&malformed, "formation: [\n  agents: {\n").unwrap();
    let cases: Vec<(PathBuf, &str)> = vec![
        (malformed, "malformed.yaml"),
        (variant(d, "unknown.yaml", "control_rate: 100.0", "control_rate: 100.0\n  bogus: 1"), "unknown field `bogus`"),
        (variant(d, "dup.yaml", "- { id: 4, x: 1,", "- { id: 3, x: 1,"), "agent 3: duplicate id"),
        (variant(d, "one.yaml", "    3: [2, 4]", "    3: [2]"), "follower 3"),
        (variant(d, "three.yaml", "    3: [2, 4]", "    3: [2, 4, 5]"), "follower 3"),
        (variant(d, "nan.yaml", "- { id: 5, x: -1, y: 0,", "- { id: 5, x: .nan, y: 0,"), "agent 5"),
        (variant(d, "unknown_agent.yaml", "    7: [6, 1]", "    7: [6, 42]"), "42"),
        (variant(d, "nan_table.yaml", "- [10, 0,   -15,", "- [10, .nan,   -15,"), "scenario.table row 2"),
        (d.join("missing.yaml"), "missing.yaml"),
    ];
    for (p, needle) in &cases {
        for cmd in [vec!["check"], vec!["targets"], vec!["params"]] {
            let mut args: Vec<&str> = cmd.clone();
            args.push(p.to_str().unwrap());
            match cmd[0] {
                "targets" => args.extend(["--at", "1"]),
                "params" => args.extend(["--agent", "3"]),
                _ => {}
            }
            let o = run(&args);
            assert_clean_error(&o, 2, needle);
        }
    }
    let three = &cases[4].0;
    let err = stderr(&run(&["check", three.to_str().unwrap()]));
    assert!(err.contains("exactly two"), "{err}");
    // unknown agent for params
    let o = run(&["params", example().to_str().unwrap(), "--agent", "42"]);
    assert_clean_error(&o, 2, "agent 42");
    // bad options (clap) exit 2 too
    let o = run(&["simulate", example().to_str().unwrap(), "--law", "magic", "--out", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["simulate", example().to_str().unwrap(), "--window", "5", "--out", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn targets_shape_and_values() {
    let o = run(&["targets", example().to_str().unwrap(), "--at", "0", "--at", "27.5"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), 2);
    assert_eq!(list[0]["t"], 0.0);
    assert_eq!(list[1]["t"], 27.5);
    assert_eq!(list[0]["s"], serde_json::json!([5.0, 2.5, 1.0]));
    assert_eq!(list[0]["tau"], serde_json::json!([-47.0, 4.0, 0.0]));
    let agents = list[0]["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 9);
    assert_eq!(agents[0]["id"], 1);
    // g*_1(0) = S g̃_1 + τ = (5·(−4) − 47, 2.5·(−2) + 4, π/8)
    let g: Vec<f64> = agents[0]["g"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(
        (g[0] + 67.0).abs() < 1e-12 && (g[1] + 1.0).abs() < 1e-12 && (g[2] - std::f64::consts::PI / 8.0).abs() < 1e-12
    );
    assert_eq!(agents[0]["g_dot"].as_array().unwrap().len(), 3);
    // natural spline: s_x(27.5) < 0 (NOTES)
    assert!(list[1]["s"][0].as_f64().unwrap() < 0.0);
}

#[test]
fn params_yaml_contents() {
    let o = run(&["params", example().to_str().unwrap(), "--agent", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let y = stdout(&o);
    assert!(y.starts_with("/**:\n  ros__parameters:\n"), "{y}");
    for needle in [
        "agent_id: 3",
        "role: follower",
        "law: tracking",
        "neighbors: [2, 4]",
        "k_f: 2",
        "sweep_left: 2",
        "sweep_right: 4",
        "w_jk: [",
        "d: [",
    ] {
        assert!(y.contains(needle), "`{needle}` missing:\n{y}");
    }
    let v: serde_yaml::Value = serde_yaml::from_str(&y).unwrap();
    let p = &v["/**"]["ros__parameters"];
    assert_eq!(p["w_jk"].as_sequence().unwrap().len(), 3);
    let o = run(&["params", example().to_str().unwrap(), "--agent", "1"]);
    let y = stdout(&o);
    assert!(y.contains("role: leader") && y.contains("nominal: [") && y.contains("k_l: 3"), "{y}");
    assert!(!y.contains("neighbors"));
    let dir = tempfile::tempdir().unwrap();
    let o = run(&["params", example().to_str().unwrap(), "--all", "--out-dir", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for k in 1..=9 {
        let text = std::fs::read_to_string(dir.path().join(format!("agent_{k}.yaml"))).unwrap();
        assert!(text.contains(&format!("agent_id: {k}\n")));
    }
}

fn is_png(p: &Path) -> bool {
    std::fs::read(p).map(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n")).unwrap_or(false)
}

#[test]
fn simulate_writes_csv_summary_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = run(&["simulate", example().to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let w = s["max_error_window"].as_f64().unwrap();
    assert!(w > 0.0 && w < 2e-3, "100 Hz window error {w}");
    assert_eq!(s["window"], serde_json::json!([40.0, 45.0]));
    for k in ["5", "10", "20", "end"] {
        assert!(s["error_at"][k].is_number(), "error_at.{k}");
    }
    assert_eq!(s["mode"], "sampled");
    assert_eq!(s["rate"], 100.0);
    assert_eq!(s["law"], "tracking");
    assert_eq!(s["seed"], 7);
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,x1,y1,phi1,x1_star,y1_star,phi1_star,x2,"));
    assert_eq!(header.split(',').count(), 1 + 6 * 9);
    assert_eq!(lines.count(), 4501);
    assert!(is_png(&out.join("paths.png")) && is_png(&out.join("errors.png")));

    // `plot` regenerates the PNGs from the CSV alone (as written by the world node)
    std::fs::remove_file(out.join("paths.png")).unwrap();
    std::fs::remove_file(out.join("errors.png")).unwrap();
    let o = run(&["plot", out.to_str().unwrap(), "--formation", example().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(is_png(&out.join("paths.png")) && is_png(&out.join("errors.png")));
    let o = run(&["plot", dir.path().to_str().unwrap()]);
    assert_clean_error(&o, 2, "trajectory.csv");
}

#[test]
fn simulate_options_and_no_fonts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gain");
    let o = bin()
        .env("FORMATION_NO_FONTS", "1")
        .args([
            "simulate",
            example().to_str().unwrap(),
            "--rate",
            "20",
            "--law",
            "gain",
            "--duration",
            "6",
            "--seed",
            "3",
            "--window",
            "4:6",
        ])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["rate"], 20.0);
    assert_eq!(s["law"], "gain");
    assert_eq!(s["seed"], 3);
    assert_eq!(s["window"], serde_json::json!([4.0, 6.0]));
    assert!(s["error_at"].get("10").is_none() && s["error_at"]["end"].is_number());
    assert!(is_png(&out.join("paths.png")) && is_png(&out.join("errors.png")));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 121);
    // continuous: recorded every 0.01 s
    let out = dir.path().join("cont");
    let o = run(&[
        "simulate",
        example().to_str().unwrap(),
        "--continuous",
        "--duration",
        "1",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["mode"], "continuous");
    assert!(s["max_error_window"].is_null(), "empty window is null");
    assert_eq!(std::fs::read_to_string(out.join("trajectory.csv")).unwrap().lines().count(), 1 + 101);
    // the same seed gives the same start
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    for d in [&a, &b] {
        let o = run(&[
            "simulate",
            example().to_str().unwrap(),
            "--duration",
            "0.05",
            "--no-plots",
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0));
    }
    assert_eq!(std::fs::read(a.join("trajectory.csv")).unwrap(), std::fs::read(b.join("trajectory.csv")).unwrap());
    // --rate with --continuous is refused
    let o =
        run(&["simulate", example().to_str().unwrap(), "--continuous", "--rate", "5", "--out", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["simulate", example().to_str().unwrap(), "--rate", "-1", "--out", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("panicked"));
}

/// `generate` writes a formation that `check` accepts; `design` on its shape (graph removed)
/// writes an equal graph; `simulate --yaw` is reported in the summary; refusals are one line.
#[test]
fn generate_design_and_yaw() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g21.yaml");
    let o = run(&["generate", "21", "--seed", "1", "--out", g.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("longest edge") && stderr(&o).contains("lower bound"), "{}", stderr(&o));
    assert_eq!(run(&["check", g.to_str().unwrap()]).status.code(), Some(0));
    let text = std::fs::read_to_string(&g).unwrap();
    // the same shape without its graph
    let mut shape = String::new();
    let mut skip = false;
    for l in text.lines() {
        if l == "  sensing:" || l == "  deps:" {
            skip = true;
            continue;
        }
        if skip && l.starts_with("    ") {
            continue;
        }
        skip = false;
        shape += l;
        shape += "\n";
    }
    let s = dir.path().join("shape.yaml");
    std::fs::write(&s, &shape).unwrap();
    let o = run(&["design", s.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let body = |t: &str| t.lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&stdout(&o)), body(&text), "design of the generated shape reproduces the generated file");
    // a complete file is not a shape
    assert_clean_error(&run(&["design", example().to_str().unwrap()]), 2, "formation design");
    // too few agents, a bad option
    assert_clean_error(&run(&["generate", "2", "--out", dir.path().join("x.yaml").to_str().unwrap()]), 2, "at least 3");
    let o = run(&["generate", "9", "--shape", "blob"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown shape `blob`"), "{}", stderr(&o));
    // max_range too short: not admissible, exit 1, agents named
    let tight = dir.path().join("tight.yaml");
    std::fs::write(&tight, shape.replacen("  control_rate:", "  max_range: 0.5\n  control_rate:", 1)).unwrap();
    assert_clean_error(&run(&["design", tight.to_str().unwrap()]), 1, "agents [");
    // the reference simulation names its yaw model
    let out = dir.path().join("sim");
    let o = run(&[
        "simulate",
        g.to_str().unwrap(),
        "--yaw",
        "linear",
        "--duration",
        "2",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["yaw"], "linear");
    let o = run(&["simulate", g.to_str().unwrap(), "--yaw", "spiral", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown yaw model `spiral`"), "{}", stderr(&o));
}

/// `simulate` on platform models (issue 18): one line `platform: diff_drive_payload` makes the
/// paper example run on diff-drive bases; trajectory.csv gains psi<k>,payload_yaw<k>, the summary
/// the platform and the saturated ticks; the plain file's outputs keep their layout.
#[test]
fn simulate_on_platforms() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example()).unwrap();
    let dd = dir.path().join("dd.yaml");
    std::fs::write(&dd, format!("platform: diff_drive_payload\n{text}")).unwrap();
    let out = dir.path().join("dd");
    let o = run(&["simulate", dd.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("diff_drive_payload platforms; 0 of 4500 ticks saturated"), "{}", stdout(&o));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(header.split(',').count(), 1 + 8 * 9);
    assert!(header.contains(",phi9_star,psi1,payload_yaw1,") && header.ends_with(",psi9,payload_yaw9"), "{header}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["platform"], "diff_drive_payload");
    assert_eq!(s["platforms"]["3"]["offset"], 0.2);
    assert_eq!((s["saturated_ticks"].as_u64(), s["control_ticks"].as_u64()), (Some(0), Some(4500)));
    let w = s["max_error_window"].as_f64().unwrap();
    assert!(w > 0.0 && w < 5e-2, "diff drive window error {w}");
    assert!(is_png(&out.join("headings.png")));
    // `plot` reads the platform columns back and draws the headings again
    std::fs::remove_file(out.join("headings.png")).unwrap();
    let o = run(&["plot", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(is_png(&out.join("headings.png")));
    // --platform on the plain file: the same run
    let out2 = dir.path().join("dd2");
    let o = run(&[
        "simulate",
        example().to_str().unwrap(),
        "--platform",
        "diff_drive_payload",
        "--no-plots",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out2.join("trajectory.csv")).unwrap(), csv);
    // the plain file: no platform keys, six columns per agent
    let plain = dir.path().join("plain");
    let o = run(&["simulate", example().to_str().unwrap(), "--no-plots", "--out", plain.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(plain.join("summary.json")).unwrap()).unwrap();
    assert!(s.get("platform").is_none() && s.get("saturated_ticks").is_none(), "{s}");
    let header = std::fs::read_to_string(plain.join("trajectory.csv")).unwrap().lines().next().unwrap().to_string();
    assert_eq!(header.split(',').count(), 1 + 6 * 9);
    // limits that bind during the maneuver: counted
    let lim = dir.path().join("lim.yaml");
    std::fs::write(&lim, format!("platform: {{ kind: diff_drive_payload, v_max: 6.0, omega_max: 8.0 }}\n{text}"))
        .unwrap();
    let out3 = dir.path().join("lim");
    let o = run(&["simulate", lim.to_str().unwrap(), "--no-plots", "--out", out3.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out3.join("summary.json")).unwrap()).unwrap();
    let sat = s["saturated_ticks"].as_u64().unwrap();
    eprintln!("v_max 6, omega_max 8: {sat} saturated ticks; window error {}", s["max_error_window"]);
    assert!(sat > 0 && sat < 4500, "{s}");
    assert_eq!(s["saturated_ticks_by_agent"].as_object().unwrap().len(), 9);
    // bad kinds: one line naming the value
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, format!("platform: tank\n{text}")).unwrap();
    assert_clean_error(&run(&["simulate", bad.to_str().unwrap(), "--out", out3.to_str().unwrap()]), 2, "`tank`");
    std::fs::write(&bad, format!("platform: {{ agents: {{ 3: {{ offset: -0.1 }} }} }}\n{text}")).unwrap();
    assert_clean_error(&run(&["check", bad.to_str().unwrap()]), 2, "agent 3: platform.offset = -0.1");
    let o = run(&["simulate", example().to_str().unwrap(), "--platform", "tank", "--out", out3.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`tank`"), "{}", stderr(&o));
}

/// `generate` and `design` declare the planner's safety radius and sensing range (issue 18).
#[test]
fn generate_declares_physical_constraints() {
    let o = run(&["generate", "12", "--seed", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("# safety_radius r = ") && text.contains("eq:collision_constraint"), "{text}");
    assert!(text.contains("# sensing_range r_max = ") && text.contains("eq:range_constraint"), "{text}");
    let line = text.lines().find(|l| l.starts_with("  constraints:")).expect("a constraints line");
    assert!(line.contains("safety_radius: ") && line.contains("sensing_range: "), "{line}");
    // a grid's nominal pairs are 2.5 m apart: the footprint radius stays
    let o = run(&["generate", "16", "--shape", "grid"]);
    assert!(stdout(&o).contains("constraints: { safety_radius: 0.25, sensing_range: "), "{}", stdout(&o));
}

#[test]
fn redesign_and_simulate_across_a_loss() {
    let dir = tempfile::tempdir().unwrap();
    let ex = example();
    let ex = ex.to_str().unwrap();
    // the survivors' file is a complete formation file that `check` admits, without agent 5
    let out = dir.path().join("without5.yaml");
    let o = run(&["redesign", ex, "--lose", "5", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&["check", out.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!((v["n"].as_u64(), v["admissible"].as_bool(), v["theta"].as_f64()), (Some(8), Some(true), Some(0.0)));
    // refusals: exit 1 with the reason; an unknown agent names it
    assert_clean_error(&run(&["redesign", ex, "--lose", "1"]), 1, "leader 1 is lost and no surviving follower");
    assert_clean_error(&run(&["redesign", ex, "--lose", "3,4,5,6,7,8,9"]), 1, "2 agent(s) would be left");
    assert_clean_error(&run(&["redesign", ex, "--lose", "12"]), 1, "agent 12 is not a member");
    // no loss: simulate --reconfigure is the plain sampled simulation (same summary figure)
    let empty = dir.path().join("none.yaml");
    std::fs::write(&empty, "losses: []\n").unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = run(&["simulate", ex, "--reconfigure", empty.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&["simulate", ex, "--out", b.to_str().unwrap(), "--no-plots"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let read = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let (sa, sb) = (read(&a), read(&b));
    let (wa, wb) = (sa["max_error_window"].as_f64().unwrap(), sb["max_error_window"].as_f64().unwrap());
    assert!((wa - wb).abs() <= 1e-9 * wb, "{wa} vs {wb}");
    // follower 5 lost at t = 15 s: two designs, the members' error back to the no-loss level
    let sched = dir.path().join("lose5.yaml");
    std::fs::write(&sched, "losses:\n  - { lose: [5], lost_at_tick: 1500, switch_at_tick: 1510 }\n").unwrap();
    let c = dir.path().join("c");
    let o = run(&["simulate", ex, "--reconfigure", sched.to_str().unwrap(), "--out", c.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sc = read(&c);
    assert_eq!(sc["segments"].as_array().unwrap().len(), 2);
    assert_eq!(sc["segments"][1]["from_tick"], 1510);
    assert_eq!(sc["lost_at_tick"]["5"], 1500);
    assert!(sc["max_error_window"].as_f64().unwrap() < 1e-2, "{}", sc["max_error_window"]);
    // a bad schedule names its field
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, "losses:\n  - { lose: [5], lost_at: 1500 }\n").unwrap();
    assert_clean_error(
        &run(&["simulate", ex, "--reconfigure", bad.to_str().unwrap(), "--out", c.to_str().unwrap()]),
        2,
        "lost_at",
    );
}

/// A spare joins (issue 19): `check` names it and leaves it out, `redesign --join` writes the
/// ten's admissible file, `simulate --reconfigure` with `joins:` switches at the join and the
/// ten settle (the spare's error among the members' from its join on).
#[test]
fn redesign_and_simulate_a_joining_spare() {
    let dir = tempfile::tempdir().unwrap();
    let ex = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_with_spare.yaml");
    let ex = ex.to_str().unwrap();
    let o = run(&["check", ex, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!((v["n"].as_u64(), v["spares"][0].as_u64()), (Some(9), Some(10)));
    let out = dir.path().join("ten.yaml");
    let o = run(&["redesign", ex, "--join", "10", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&["check", out.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!((v["n"].as_u64(), v["admissible"].as_bool(), v["spares"].as_array()), (Some(10), Some(true), None));
    assert_clean_error(&run(&["redesign", ex, "--join", "7"]), 1, "agent 7 is not a spare");
    let sched = dir.path().join("join10.yaml");
    std::fs::write(&sched, "joins:\n  - { join: [10], switch_at_tick: 1500 }\n").unwrap();
    let c = dir.path().join("c");
    let o = run(&["simulate", ex, "--reconfigure", sched.to_str().unwrap(), "--out", c.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("summary.json")).unwrap()).unwrap();
    assert_eq!(sc["segments"].as_array().unwrap().len(), 2);
    assert_eq!(sc["segments"][1]["ids"].as_array().unwrap().len(), 10);
    assert_eq!(sc["joined_at_tick"]["10"], 1500);
    assert!(sc["max_error_window"].as_f64().unwrap() < 1e-2, "{}", sc["max_error_window"]);
    let header = std::fs::read_to_string(c.join("trajectory.csv")).unwrap().lines().next().unwrap().to_string();
    assert!(header.contains(",x10,"), "{header}");
}

/// The attitude warning (formation_core::attitude): a chain whose target relative attitudes pass
/// ±π is still admissible (exit 0) and is warned about, each edge once, in text and JSON.
#[test]
fn check_warns_about_relative_attitudes_past_pi() {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("../formation_core/tests/data/gen_chain_21_seed1.yaml");
    let o = run(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let warnings: Vec<&str> = out.lines().filter(|l| l.starts_with("warning: agent")).collect();
    assert_eq!(warnings.len(), 3, "{out}");
    assert!(
        out.contains("warning: agent 13 senses 14: their target relative attitude reaches 3.279 rad at t = 39.23 s"),
        "{out}"
    );
    let o = run(&["check", f.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let edges: Vec<(u64, u64)> = v["attitude_wraps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["observer"].as_u64().unwrap(), w["target"].as_u64().unwrap()))
        .collect();
    assert_eq!(edges, vec![(6, 7), (13, 14), (20, 21)]);
}
