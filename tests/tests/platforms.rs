//! Robot bases (issue 18) as separate processes: every agent of the paper's example on a
//! differential-drive base carrying a steerable payload (`platform: diff_drive_payload`). The
//! agents read their base's `odom`, send the body-frame command (linear.x = v, angular.z = ω_b)
//! and the payload joint's rate; the world simulates each base's exact motion. Checked against
//! the centralized reference `formation simulate` of the same file (same platform models), which
//! is computed without any of the nodes' code (formation_core::sim::Simulator::run_platforms).
//! Run one at a time (`--test-threads=1`); each test uses its own ROS_DOMAIN_ID.

use std::path::{Path, PathBuf};
use std::time::Duration;

use formation_tests::*;

fn tmp() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("formation-platforms-").tempdir().expect("temp dir")
}

fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The paper example with one more top-level line, `platform: <platform>`.
fn paper_example_on(dir: &Path, platform: &str) -> PathBuf {
    let text = std::fs::read_to_string(paper_example()).unwrap();
    let path = dir.join("formation.yaml");
    std::fs::write(&path, format!("{text}\nplatform: {platform}\n")).unwrap();
    path
}

fn simulate(file: &Path, out: &Path) -> serde_json::Value {
    formation(&["simulate", file.to_str().unwrap(), "--rate", "100", "--seed", "7", "--out", out.to_str().unwrap()])
        .unwrap();
    read_json(&out.join("summary.json")).unwrap()
}

/// The last row of a trajectory.csv: (header, values).
fn last_row(path: &Path) -> (Vec<String>, Vec<f64>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let last = lines.next_back().unwrap();
    (header, last.split(',').map(|x| x.trim().parse::<f64>().unwrap()).collect())
}

/// Lockstep at 100 Hz for 45 s, every agent on `platform` (base headings drawn from the seed): the
/// distributed run equals the centralized reference with the same models to 1e-9 relative (max
/// error over 40–45 s, error at the end, and every column of the final row of trajectory.csv:
/// formation states, targets, base headings, payload yaws), and every follower converted every
/// command at the odometry of its own tick. Returns (run, reference, single-integrator reference)
/// max errors over 40–45 s.
fn lockstep_on(platform: &str, domain: u16) -> (f64, f64, f64) {
    let dir = tmp();
    let file = paper_example_on(dir.path(), platform);
    let want = simulate(&file, &dir.path().join("reference"));
    let si = simulate(&paper_example(), &dir.path().join("reference_si"));
    let out = dir.path().join("lockstep");
    let got = run_example(
        &out,
        domain,
        &["--mode", "lockstep", "--rate", "100", "--seed", "7", "--formation", file.to_str().unwrap()],
        Duration::from_secs(900),
    )
    .unwrap();
    let (w, g) = (num(&want, &["max_error_window"]).unwrap(), num(&got, &["max_error_window"]).unwrap());
    let s = num(&si, &["max_error_window"]).unwrap();
    eprintln!(
        "{platform} lockstep: max error over [40, 45] distributed {g:.6e}, reference {w:.6e}; single integrator reference {s:.6e}"
    );
    assert!(w > 0.0 && g.is_finite());
    assert!(rel_diff(g, w) < 1e-9, "{platform}: max_error_window {g:.12e} vs the reference {w:.12e}");
    let (a, b) = (num(&got, &["error_at", "end"]).unwrap(), num(&want, &["error_at", "end"]).unwrap());
    assert!(rel_diff(a, b) < 1e-9, "{platform}: error at the end: distributed {a:.12e}, reference {b:.12e}");
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0, "lockstep timeouts: {got}");
    // the final state, column by column (including psi<k>, payload_yaw<k>)
    let (hw, rw) = last_row(&dir.path().join("reference/trajectory.csv"));
    let (hg, rg) = last_row(&out.join("trajectory.csv"));
    assert_eq!(hg, hw, "trajectory.csv columns differ from the reference's");
    assert!(hg.iter().any(|c| c == "psi3") && hg.iter().any(|c| c == "payload_yaw3"), "no platform columns: {hg:?}");
    for ((name, x), y) in hw.iter().zip(&rg).zip(&rw) {
        assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "final {name}: distributed {x:.12e}, reference {y:.12e}");
    }
    // every command was converted at the odometry of its own tick: none predicted, none stale
    for k in 3..=9 {
        let log = std::fs::read_to_string(out.join(format!("logs/agent_{k}.log"))).unwrap();
        let line = log.lines().find(|l| l.contains("base BaseCounters")).unwrap_or_else(|| panic!("agent {k}:\n{log}"));
        assert!(line.contains("stale: 0") && line.contains("predicted: 0"), "agent {k}: {line}");
    }
    (g, w, s)
}

/// Every agent a differential-drive base with a steerable payload (offset 0.2 m). Its figure
/// differs from the single integrator's: a rotating base under a zero-order hold does not move its
/// point by h·u (the difference is the model's, not an error).
#[test]
fn diff_drive_lockstep_matches_reference() {
    let (_, w, s) = lockstep_on("diff_drive_payload", 31);
    assert!(
        rel_diff(w, s) > 1e-3,
        "the diff drive's figure should differ from the single integrator's ({w:e} vs {s:e}): is the platform simulated?"
    );
}

/// Every agent an omnidirectional base (attitude = base yaw, body-frame twist R(ψ)ᵀ u).
#[test]
fn omni_lockstep_matches_reference() {
    lockstep_on("omni", 33);
}

/// Realtime (wall-paced, pipelined, the debug build) with speed and yaw-rate limits low enough
/// that the bases saturate during the maneuver: the run stays bounded, converges after the
/// maneuver, and the summary reports how many ticks saturated.
#[test]
fn diff_drive_realtime_saturates_and_converges() {
    let dir = tmp();
    let file = paper_example_on(dir.path(), SATURATING);
    let want = simulate(&file, &dir.path().join("reference"));
    let out = dir.path().join("realtime");
    let got = run_example(
        &out,
        32,
        &["--mode", "realtime", "--debug", "--rate", "100", "--seed", "7", "--formation", file.to_str().unwrap()],
        Duration::from_secs(600),
    )
    .unwrap();
    eprintln!("saturating diff drive, realtime: {got}\nreference: {want}");
    let sat = num(&got, &["saturated_ticks"]).unwrap();
    let ticks = num(&got, &["control_ticks"]).unwrap();
    let ref_sat = num(&want, &["saturated_ticks"]).unwrap();
    assert!(ref_sat > 0.0, "the reference never saturates with {SATURATING}: the test checks nothing");
    assert!(sat > 0.0 && sat < ticks, "saturated ticks {sat} of {ticks}");
    let end = num(&got, &["error_at", "end"]).unwrap();
    let e20 = num(&got, &["error_at", "20"]).unwrap();
    let ref_end = num(&want, &["error_at", "end"]).unwrap();
    assert!(e20.is_finite() && e20 < 1.0, "unbounded: error at 20 s {e20:.3e}");
    assert!(end < 0.05, "did not converge after the maneuver: error at the end {end:.3e} (reference {ref_end:.3e})");
}

/// Limits that bind in the paper example's maneuver (measured with `formation simulate`).
/// (`formation simulate` of it, 100 Hz, seed 7: 1718 of 4500 ticks saturated; error at 5 s 11.8,
/// 10 s 0.256, 20 s 1.21e-3, at the end 1.27e-4.)
const SATURATING: &str = "{ kind: diff_drive_payload, v_max: 6.0, omega_max: 8.0 }";
