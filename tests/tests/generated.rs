//! Formations the project has never seen: `formation generate N --seed 1` (random nominal shape,
//! sensing graph built by `formation design`, the paper's scenario with random initial states),
//! run as separate processes in lockstep at 100 Hz, equal to the centralized reference
//! (`formation simulate`, wrapped relative yaw as the world measures it) over the whole run:
//! every column of trajectory.csv, every row, to 1e-9. Run one at a time (`--test-threads=1`).

use std::path::Path;
use std::time::Duration;

use formation_tests::*;

fn tmp() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("formation-generated-").tempdir().expect("temp dir")
}

/// Rows of a trajectory.csv: (header, numbers per row).
fn read_csv(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().expect("header").to_string();
    let rows = lines
        .enumerate()
        .map(|(r, l)| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().unwrap_or_else(|_| panic!("{} row {r}: `{x}`", path.display())))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Generate N agents, simulate the reference, run N + 2 processes in lockstep, compare.
fn generated_matches_reference(n: usize, domain: u16, duration: &str) {
    let dir = tmp();
    let file = dir.path().join(format!("generated_{n}.yaml"));
    formation(&["generate", &n.to_string(), "--seed", "1", "--out", file.to_str().unwrap()]).unwrap();
    formation(&["check", file.to_str().unwrap()]).expect("the generated formation passes check");
    let reference = dir.path().join("reference");
    formation(&[
        "simulate",
        file.to_str().unwrap(),
        "--rate",
        "100",
        "--duration",
        duration,
        "--no-plots",
        "--out",
        reference.to_str().unwrap(),
    ])
    .unwrap();
    let out = dir.path().join("lockstep");
    let got = run_example(
        &out,
        domain,
        &["--mode", "lockstep", "--rate", "100", "--duration", duration, "--formation", file.to_str().unwrap()],
        Duration::from_secs(900),
    )
    .unwrap();
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0, "lockstep timeouts: {got}");
    let (hw, want) = read_csv(&reference.join("trajectory.csv"));
    let (hg, have) = read_csv(&out.join("trajectory.csv"));
    assert_eq!(hw, hg, "same columns");
    assert_eq!(hw.split(',').count(), 1 + 6 * n, "t and (x, y, phi, x*, y*, phi*) per agent");
    assert_eq!(want.len(), have.len(), "same number of samples");
    let cols: Vec<&str> = hw.split(',').collect();
    let mut worst = (0.0f64, 0usize, 0usize);
    let mut wrapped_rows = 0usize;
    for (r, (a, b)) in want.iter().zip(&have).enumerate() {
        assert_eq!(a.len(), b.len(), "row {r}");
        for (c, (x, y)) in a.iter().zip(b).enumerate() {
            let d = (x - y).abs();
            if d > worst.0 {
                worst = (d, r, c);
            }
        }
        // rows where some follower's yaw is more than π from its target (where the linear law
        // and the wrapped measurement differ)
        if (0..n).any(|k| (a[1 + 6 * k + 2] - a[1 + 6 * k + 5]).abs() > 1.5) {
            wrapped_rows += 1;
        }
    }
    eprintln!(
        "{n} agents ({} processes), {} samples: max |reference - distributed| = {:.3e} (row {}, column {}); rows with a yaw error > 1.5 rad: {wrapped_rows}; summary {got}",
        n + 2,
        want.len(),
        worst.0,
        worst.1,
        cols[worst.2]
    );
    assert!(worst.0 <= 1e-9, "column {} row {}: |reference - distributed| = {:.3e}", cols[worst.2], worst.1, worst.0);
    let logs = std::fs::read_dir(out.join("logs"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "log"))
        .count();
    assert!(logs >= n + 2, "expected >= {} process logs, found {logs}", n + 2);
}

/// 21 agents (23 processes), the full 45 s scenario.
#[test]
fn generated_21_lockstep_matches_reference_whole_run() {
    generated_matches_reference(21, 41, "45");
}

/// 51 agents (53 processes), the first 20 s (the transient, where wrapping matters).
#[test]
fn generated_51_lockstep_matches_reference_whole_run() {
    generated_matches_reference(51, 42, "20");
}
