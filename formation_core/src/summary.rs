//! Run summaries and trajectory CSV files, shared by the centralized simulator (`formation
//! simulate`) and the distributed world node, so that both are judged by the same numbers.
//!
//! Independent of the simulator: it only sees times, errors and poses.
//!
//! CSV layout (one row per recorded instant, agents in ascending id order):
//! `t,x1,y1,phi1,x1_star,y1_star,phi1_star,x2,...` — `x<k>, y<k>, phi<k>` the pose g_k and
//! `x<k>_star, ...` the target g*_k. Numbers are written in Rust's shortest round-trip form, so
//! reading a file back gives the exact values.
//!
//! Runs of platforms with a base heading (omni, diff_drive_payload; crate::platform) append,
//! after every agent's six columns, two per agent in the same order: `psi<k>` the base heading
//! ψ_k and `payload_yaw<k>` the payload's yaw φ_k, both world frame as integrated (unwrapped;
//! `phi<k>` is the same payload yaw shifted by 2πm to the target's branch):
//! `t,x1,...,phi9_star,psi1,payload_yaw1,...,psi9,payload_yaw9`. Readers of the six-column
//! layout ([`read_trajectory_csv`]) accept and skip them.
//!
//! Platform limits: [`Summary::with_saturation`] adds `control_ticks`, `saturated_ticks` (ticks
//! at which some agent's command was saturated) and `saturated_ticks_by_agent`.

use std::collections::BTreeMap;
use std::io::{BufRead, BufWriter, Write};
use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::config::AgentId;
use crate::error::{FormationError, Result};

/// The times (s) at which `error_at` reports the error, besides `"end"`.
pub const REPORT_TIMES: [f64; 3] = [5.0, 10.0, 20.0];

/// Summary of a run (written as `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// max over the samples with t in `window` of max_k ‖g_k − g*_k‖ (NaN when the window holds
    /// no sample, +∞ when a sample is NaN or infinite; both are written as JSON null).
    #[serde(serialize_with = "ser_nan_null", deserialize_with = "de_null_nan")]
    pub max_error_window: f64,
    pub window: [f64; 2],
    /// max_k ‖g_k − g*_k‖ at the sample nearest each of 5, 10, 20 s (keys "5", "10", "20"), and at
    /// the last sample ("end"). A report time later than the last sample by more than half a
    /// sample interval is left out (the run did not reach it).
    pub error_at: BTreeMap<String, f64>,
    /// Anything else the producer adds (mode, rate, law, seed, ...), flattened into the object.
    #[serde(flatten)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

fn ser_nan_null<S: Serializer>(v: &f64, s: S) -> std::result::Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_none()
    }
}

fn de_null_nan<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Key of a report time in `error_at` ("5", "10", "20", "2.5", ...).
pub fn time_key(t: f64) -> String {
    if t.fract() == 0.0 && t.abs() < 1e15 {
        format!("{}", t as i64)
    } else {
        format!("{t}")
    }
}

/// Index of the sample nearest `time` (t sorted ascending, non-empty).
pub fn nearest_index(t: &[f64], time: f64) -> usize {
    let p = t.partition_point(|&x| x < time);
    if p == 0 {
        0
    } else if p >= t.len() {
        t.len() - 1
    } else if (t[p] - time).abs() < (time - t[p - 1]).abs() {
        p
    } else {
        p - 1
    }
}

/// Summarize a run: `max_err[i]` = max over agents of ‖g_k − g*_k‖ at `t[i]` (t ascending).
pub fn summarize(t: &[f64], max_err: &[f64], window: (f64, f64)) -> Summary {
    assert_eq!(t.len(), max_err.len(), "summarize: t and max_err differ in length");
    let max_error_window = t
        .iter()
        .zip(max_err)
        .filter(|(&ti, _)| ti >= window.0 && ti <= window.1)
        // a NaN sample (diverged run) counts as +∞, never as "small"
        .map(|(_, &e)| if e.is_nan() { f64::INFINITY } else { e })
        .fold(f64::NAN, f64::max);
    let mut error_at = BTreeMap::new();
    if !t.is_empty() {
        let last = *t.last().unwrap();
        let half_step = if t.len() > 1 { 0.5 * (last - t[t.len() - 2]) } else { 0.0 };
        for &rt in &REPORT_TIMES {
            if rt <= last + half_step + 1e-9 {
                error_at.insert(time_key(rt), max_err[nearest_index(t, rt)]);
            }
        }
        error_at.insert("end".to_string(), *max_err.last().unwrap());
    }
    Summary { max_error_window, window: [window.0, window.1], error_at, extra: BTreeMap::new() }
}

/// [`summarize`] one sample at a time, in constant memory (a long-running node cannot keep every
/// sample): the same [`Summary`] from the same samples, pushed in ascending `t`.
#[derive(Debug, Clone)]
pub struct SummaryBuilder {
    window: (f64, f64),
    max_error_window: f64,
    /// per report time: (distance to the nearest sample so far, its error)
    nearest: [Option<(f64, f64)>; REPORT_TIMES.len()],
    /// the last two sample times, and the last error
    last: Option<(f64, f64)>,
    before_last: Option<f64>,
    samples: usize,
}

impl Default for SummaryBuilder {
    /// No window (max_error_window NaN): set one with [`SummaryBuilder::new`].
    fn default() -> Self {
        SummaryBuilder::new((f64::NAN, f64::NAN))
    }
}

impl SummaryBuilder {
    pub fn new(window: (f64, f64)) -> Self {
        SummaryBuilder {
            window,
            max_error_window: f64::NAN,
            nearest: [None; REPORT_TIMES.len()],
            last: None,
            before_last: None,
            samples: 0,
        }
    }

    /// The sample (t, max_k ‖g_k − g*_k‖); t not before the previous one.
    pub fn push(&mut self, t: f64, max_err: f64) {
        if t >= self.window.0 && t <= self.window.1 {
            self.max_error_window = self.max_error_window.max(if max_err.is_nan() { f64::INFINITY } else { max_err });
        }
        for (slot, &rt) in self.nearest.iter_mut().zip(&REPORT_TIMES) {
            let d = (t - rt).abs();
            // strictly nearer only: on a tie the earlier sample stays (as nearest_index)
            if slot.is_none_or(|(best, _)| d < best) {
                *slot = Some((d, max_err));
            }
        }
        self.before_last = self.last.map(|(t, _)| t);
        self.last = Some((t, max_err));
        self.samples += 1;
    }

    /// The last error pushed.
    pub fn last_error(&self) -> Option<f64> {
        self.last.map(|(_, e)| e)
    }

    pub fn samples(&self) -> usize {
        self.samples
    }

    pub fn finish(&self) -> Summary {
        let mut error_at = BTreeMap::new();
        if let Some((last, e_last)) = self.last {
            let half_step = self.before_last.map_or(0.0, |b| 0.5 * (last - b));
            for (slot, &rt) in self.nearest.iter().zip(&REPORT_TIMES) {
                if let (true, Some((_, e))) = (rt <= last + half_step + 1e-9, slot) {
                    error_at.insert(time_key(rt), *e);
                }
            }
            error_at.insert("end".to_string(), e_last);
        }
        Summary {
            max_error_window: self.max_error_window,
            window: [self.window.0, self.window.1],
            error_at,
            extra: BTreeMap::new(),
        }
    }
}

/// max_k ‖g_k − g*_k‖ for one instant.
pub fn max_error(g: &[Vector3<f64>], g_star: &[Vector3<f64>]) -> f64 {
    g.iter().zip(g_star).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
}

impl Summary {
    pub fn with(mut self, key: &str, value: impl Into<serde_json::Value>) -> Self {
        self.extra.insert(key.to_string(), value.into());
        self
    }

    /// The platform-limit counters: `control_ticks` (ticks of the run), `saturated_ticks` (ticks
    /// at which some agent's command was saturated) and `saturated_ticks_by_agent` ({"k": ticks}
    /// for every agent).
    pub fn with_saturation(self, control_ticks: usize, saturated_ticks: usize, by_agent: &[(AgentId, usize)]) -> Self {
        let per: serde_json::Map<String, serde_json::Value> =
            by_agent.iter().map(|(k, n)| (k.to_string(), serde_json::Value::from(*n))).collect();
        self.with("control_ticks", control_ticks)
            .with("saturated_ticks", saturated_ticks)
            .with("saturated_ticks_by_agent", serde_json::Value::Object(per))
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("summary serializes")
    }

    pub fn write_json(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.to_json_pretty() + "\n").map_err(|e| io_err(path, e))
    }

    pub fn read_json(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| FormationError::Parse { path: path.display().to_string(), message: e.to_string() })
    }
}

fn io_err(path: &Path, e: std::io::Error) -> FormationError {
    FormationError::Io { path: path.display().to_string(), message: e.to_string() }
}

/// The CSV header for these agents.
pub fn trajectory_csv_header(ids: &[AgentId]) -> String {
    let mut h = String::from("t");
    for k in ids {
        for name in ["x", "y", "phi"] {
            h.push_str(&format!(",{name}{k}"));
        }
        for name in ["x", "y", "phi"] {
            h.push_str(&format!(",{name}{k}_star"));
        }
    }
    h
}

/// The header with the platform columns `psi<k>,payload_yaw<k>` appended (module documentation).
pub fn trajectory_csv_header_with_platform(ids: &[AgentId]) -> String {
    let mut h = trajectory_csv_header(ids);
    for k in ids {
        h.push_str(&format!(",psi{k},payload_yaw{k}"));
    }
    h
}

/// One CSV row (no newline).
pub fn trajectory_csv_row(t: f64, g: &[Vector3<f64>], g_star: &[Vector3<f64>]) -> String {
    let mut line = format!("{t}");
    for (a, b) in g.iter().zip(g_star) {
        for v in a.iter().chain(b.iter()) {
            line.push(',');
            line.push_str(&format!("{v}"));
        }
    }
    line
}

/// One CSV row with the platform columns: `platform[a]` = (ψ, payload yaw) of agent a.
pub fn trajectory_csv_row_with_platform(
    t: f64,
    g: &[Vector3<f64>],
    g_star: &[Vector3<f64>],
    platform: &[[f64; 2]],
) -> String {
    let mut line = trajectory_csv_row(t, g, g_star);
    for v in platform.iter().flatten() {
        line.push(',');
        line.push_str(&format!("{v}"));
    }
    line
}

/// Write a trajectory: `g[i][a]` is agent `ids[a]`'s pose at `t[i]`, `g_star` likewise.
pub fn write_trajectory_csv(
    path: &Path,
    ids: &[AgentId],
    t: &[f64],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
) -> Result<()> {
    write_csv(path, ids, t, g, g_star, None)
}

/// [`write_trajectory_csv`] with the platform columns: `platform[i][a]` = (ψ, payload yaw) of
/// agent `ids[a]` at `t[i]`.
pub fn write_trajectory_csv_with_platform(
    path: &Path,
    ids: &[AgentId],
    t: &[f64],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
    platform: &[Vec<[f64; 2]>],
) -> Result<()> {
    write_csv(path, ids, t, g, g_star, Some(platform))
}

fn write_csv(
    path: &Path,
    ids: &[AgentId],
    t: &[f64],
    g: &[Vec<Vector3<f64>>],
    g_star: &[Vec<Vector3<f64>>],
    platform: Option<&[Vec<[f64; 2]>]>,
) -> Result<()> {
    if g.len() != t.len() || g_star.len() != t.len() || platform.is_some_and(|p| p.len() != t.len()) {
        return Err(FormationError::Invalid {
            item: path.display().to_string(),
            message: format!(
                "{} times, {} poses, {} targets, {} platform rows",
                t.len(),
                g.len(),
                g_star.len(),
                platform.map_or(t.len(), |p| p.len())
            ),
        });
    }
    let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = BufWriter::new(file);
    let mut go = || -> std::io::Result<()> {
        let header = match platform {
            Some(_) => trajectory_csv_header_with_platform(ids),
            None => trajectory_csv_header(ids),
        };
        writeln!(w, "{header}")?;
        for i in 0..t.len() {
            let np = platform.map_or(ids.len(), |p| p[i].len());
            if g[i].len() != ids.len() || g_star[i].len() != ids.len() || np != ids.len() {
                return Err(std::io::Error::other(format!(
                    "row {i}: {} poses / {} targets / {np} platform states for {} agents",
                    g[i].len(),
                    g_star[i].len(),
                    ids.len()
                )));
            }
            let line = match platform {
                Some(p) => trajectory_csv_row_with_platform(t[i], &g[i], &g_star[i], &p[i]),
                None => trajectory_csv_row(t[i], &g[i], &g_star[i]),
            };
            writeln!(w, "{line}")?;
        }
        w.flush()
    };
    go().map_err(|e| io_err(path, e))
}

/// A trajectory read back from CSV: (ids, t, g, g_star).
pub type TrajectoryTable = (Vec<AgentId>, Vec<f64>, Vec<Vec<Vector3<f64>>>, Vec<Vec<Vector3<f64>>>);

/// The platform columns read back: `[i][a]` = (ψ, payload yaw) of agent a at row i.
pub type PlatformColumns = Vec<Vec<[f64; 2]>>;

/// Read a file written by [`write_trajectory_csv`] (or by the world node). Agents come in the
/// order of the header. Blank lines are skipped. Platform columns, if any, are skipped
/// ([`read_trajectory_csv_with_platform`] returns them).
pub fn read_trajectory_csv(path: &Path) -> Result<TrajectoryTable> {
    read_trajectory_csv_with_platform(path).map(|(table, _)| table)
}

/// A parse error of `origin` at `line` (1-based).
fn line_err(origin: &str, line: usize, message: String) -> FormationError {
    FormationError::Parse { path: origin.to_string(), message: format!("line {line}: {message}") }
}

/// The agent ids of a trajectory CSV header (`t`, 6 columns per agent, then optionally
/// `psi<k>,payload_yaw<k>` per agent), and whether it has the platform columns.
fn parse_trajectory_header(header: &str, origin: &str) -> Result<(Vec<AgentId>, bool)> {
    let parse_err = |message: String| line_err(origin, 1, message);
    let cols: Vec<&str> = header.trim().split(',').map(str::trim).collect();
    // the pose block ends where the platform block (psi<k>, ...) begins
    let split = cols.iter().position(|c| c.starts_with("psi")).unwrap_or(cols.len());
    if cols.first() != Some(&"t") || !(split - 1).is_multiple_of(6) {
        return Err(parse_err(format!("header must be `t` then 6 columns per agent, got `{header}`")));
    }
    let mut ids = Vec::new();
    for (a, chunk) in cols[1..split].chunks(6).enumerate() {
        let id: AgentId = chunk[0]
            .strip_prefix('x')
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| parse_err(format!("column {} `{}` is not x<id>", 1 + 6 * a, chunk[0])))?;
        let want = [
            format!("x{id}"),
            format!("y{id}"),
            format!("phi{id}"),
            format!("x{id}_star"),
            format!("y{id}_star"),
            format!("phi{id}_star"),
        ];
        for (c, w) in chunk.iter().zip(&want) {
            if c != w {
                return Err(parse_err(format!("expected column `{w}`, found `{c}`")));
            }
        }
        ids.push(id);
    }
    let has_platform = split < cols.len();
    if has_platform {
        let want: Vec<String> = ids.iter().flat_map(|k| [format!("psi{k}"), format!("payload_yaw{k}")]).collect();
        if cols[split..] != want.iter().map(String::as_str).collect::<Vec<_>>()[..] {
            return Err(parse_err(format!(
                "platform columns must be psi<k>,payload_yaw<k> for agents {ids:?}, got `{}`",
                cols[split..].join(",")
            )));
        }
    }
    Ok((ids, has_platform))
}

/// [`read_trajectory_csv`] and the platform columns `psi<k>,payload_yaw<k>` when the file has them.
pub fn read_trajectory_csv_with_platform(path: &Path) -> Result<(TrajectoryTable, Option<PlatformColumns>)> {
    let file = std::fs::File::open(path).map_err(|e| io_err(path, e))?;
    let reader = std::io::BufReader::new(file);
    let origin = path.display().to_string();
    let mut lines = reader.lines().enumerate();
    let header = match lines.next() {
        Some((_, l)) => l.map_err(|e| io_err(path, e))?,
        None => return Err(line_err(&origin, 1, "empty file (no header)".into())),
    };
    let (ids, has_platform) = parse_trajectory_header(&header, &origin)?;
    let n = ids.len();
    let width = 1 + 6 * n + if has_platform { 2 * n } else { 0 };
    let (mut t, mut g, mut gs, mut pf) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (ln, line) in lines {
        let line = line.map_err(|e| io_err(path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        let vals: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| line_err(&origin, ln + 1, format!("not a number: {e}")))?;
        if vals.len() != width {
            return Err(line_err(&origin, ln + 1, format!("{} values, expected {width}", vals.len())));
        }
        t.push(vals[0]);
        let mut row_g = Vec::with_capacity(n);
        let mut row_s = Vec::with_capacity(n);
        for a in 0..n {
            let b = 1 + 6 * a;
            row_g.push(Vector3::new(vals[b], vals[b + 1], vals[b + 2]));
            row_s.push(Vector3::new(vals[b + 3], vals[b + 4], vals[b + 5]));
        }
        g.push(row_g);
        gs.push(row_s);
        if has_platform {
            pf.push((0..n).map(|a| [vals[1 + 6 * n + 2 * a], vals[2 + 6 * n + 2 * a]]).collect());
        }
    }
    Ok(((ids, t, g, gs), has_platform.then_some(pf)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_window_and_report_times() {
        let t: Vec<f64> = (0..=4500).map(|i| i as f64 * 0.01).collect();
        let e: Vec<f64> = t.iter().map(|&x| (-x).exp()).collect();
        let s = summarize(&t, &e, (40.0, 45.0));
        assert!((s.max_error_window - (-40.0f64).exp()).abs() < 1e-25);
        assert_eq!(s.window, [40.0, 45.0]);
        assert_eq!(s.error_at.keys().cloned().collect::<Vec<_>>(), vec!["10", "20", "5", "end"]);
        assert!((s.error_at["5"] - (-5.0f64).exp()).abs() < 1e-15);
        assert!((s.error_at["end"] - (-45.0f64).exp()).abs() < 1e-25);
        // nearest sample, not the one before
        assert_eq!(nearest_index(&[0.0, 4.0, 5.9], 5.0), 2);
        assert_eq!(nearest_index(&[0.0, 4.9, 5.9], 5.0), 1);
        // a short run has no "20"
        let s = summarize(&t[..1100], &e[..1100], (40.0, 45.0));
        assert!(s.error_at.contains_key("10") && !s.error_at.contains_key("20"));
        assert!(s.max_error_window.is_nan());
        let json = s.clone().with("mode", "sampled").to_json_pretty();
        assert!(json.contains("\"max_error_window\": null") && json.contains("\"mode\": \"sampled\""));
        let back: Summary = serde_json::from_str(&json).unwrap();
        assert!(back.max_error_window.is_nan());
        assert_eq!(back.extra["mode"], "sampled");
    }

    #[test]
    fn csv_round_trip() {
        let dir = std::env::temp_dir().join(format!("fc_summary_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("traj.csv");
        let ids = [1, 2, 10];
        let t = vec![0.0, 0.01, 0.1 + 0.2];
        let g: Vec<Vec<Vector3<f64>>> = (0..3)
            .map(|i| ids.iter().map(|&k| Vector3::new(k as f64, 1.0 / 3.0 + i as f64, -1e-300)).collect())
            .collect();
        let gs: Vec<Vec<Vector3<f64>>> =
            g.iter().map(|r| r.iter().map(|v| v * std::f64::consts::PI).collect()).collect();
        write_trajectory_csv(&path, &ids, &t, &g, &gs).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("t,x1,y1,phi1,x1_star,y1_star,phi1_star,x2,"));
        assert!(text.lines().next().unwrap().ends_with(",phi10_star"));
        let (ids2, t2, g2, gs2) = read_trajectory_csv(&path).unwrap();
        assert_eq!((ids2, t2, g2, gs2), (ids.to_vec(), t, g, gs));
        std::fs::write(&path, "t,x1,y1\n").unwrap();
        assert!(read_trajectory_csv(&path).is_err());
        std::fs::write(&path, "t,x1,y1,phi1,x1_star,y1_star,phi1_star\n0,1,2,3,4,5\n").unwrap();
        let e = read_trajectory_csv(&path).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn csv_with_platform_columns_round_trip() {
        let dir = std::env::temp_dir().join(format!("fc_summary_pf_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("traj.csv");
        let ids = [1, 2];
        let t = vec![0.0, 0.01];
        let g: Vec<Vec<Vector3<f64>>> = (0..2).map(|i| vec![Vector3::new(1.0, 2.0, i as f64); 2]).collect();
        let pf: Vec<Vec<[f64; 2]>> = (0..2).map(|i| vec![[0.1 * i as f64, -3.5], [1.0 / 3.0, 7.0]]).collect();
        write_trajectory_csv_with_platform(&path, &ids, &t, &g, &g, &pf).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("t,x1,y1,phi1,x1_star,y1_star,phi1_star,x2,"), "{text}");
        assert!(text.lines().next().unwrap().ends_with(",phi2_star,psi1,payload_yaw1,psi2,payload_yaw2"), "{text}");
        let (table, back) = read_trajectory_csv_with_platform(&path).unwrap();
        assert_eq!(table, (ids.to_vec(), t.clone(), g.clone(), g.clone()));
        assert_eq!(back, Some(pf));
        // the six-column reader skips them
        assert_eq!(read_trajectory_csv(&path).unwrap(), (ids.to_vec(), t, g.clone(), g));
        std::fs::write(&path, "t,x1,y1,phi1,x1_star,y1_star,phi1_star,psi1\n").unwrap();
        assert!(read_trajectory_csv(&path).unwrap_err().to_string().contains("platform columns"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_streamed_summary_equals_the_batch_one() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..200 {
            let n = rng.gen_range(0..3000usize);
            let dt = [0.01, 0.005, 0.1, 1.0, 2.5][case % 5];
            let t0 = [0.0, 3.0, 19.99, 44.0][case % 4];
            let t: Vec<f64> = (0..n).map(|i| t0 + i as f64 * dt).collect();
            let e: Vec<f64> =
                (0..n).map(|_| if rng.gen_bool(0.001) { f64::NAN } else { rng.gen_range(0.0..1.0) }).collect();
            let mut b = SummaryBuilder::new((40.0, 45.0));
            for (&ti, &ei) in t.iter().zip(&e) {
                b.push(ti, ei);
            }
            let (got, want) = (b.finish(), summarize(&t, &e, (40.0, 45.0)));
            let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
            assert!(same(got.max_error_window, want.max_error_window), "case {case}: {got:?} vs {want:?}");
            assert_eq!(
                got.error_at.keys().collect::<Vec<_>>(),
                want.error_at.keys().collect::<Vec<_>>(),
                "case {case}"
            );
            for (k, v) in &want.error_at {
                assert!(same(got.error_at[k], *v), "case {case} {k}: {got:?} vs {want:?}");
            }
        }
    }
}
