//! `formation redesign` (the new design when agents are lost or spares join) and `formation simulate
//! --reconfigure SCHEDULE` (the centralized reference across switches), both from
//! formation_core::reconfig.

use std::collections::BTreeSet;
use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::design::Design;
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::reconfig::{redesign_team, simulate_reconfig, ReconfigSchedule};
use formation_core::sim::YawModel;
use formation_core::summary::{summarize, write_trajectory_csv};
use serde_json::json;

use super::{emit, scenario_of};
use crate::error::{fail, Fail};

/// The survivors' formation file (stdout without --out); exit 1 with the refusal's reason when no
/// admissible design exists.
pub(crate) fn cmd_redesign(path: &Path, lose: &[u32], join: &[u32], out: Option<&Path>) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let lost: BTreeSet<u32> = lose.iter().copied().collect();
    let joined: BTreeSet<u32> = join.iter().copied().collect();
    let r = redesign_team(&file, &lost, &BTreeSet::new(), &joined)
        .map_err(|e| Fail { code: 1, message: format!("no design: {e}") })?;
    let mut header = vec![
        format!("formation redesign {} --lose {} --join {}", path.display(), ids(&lost), ids(&joined)),
        format!(
            "survivors {}; leaders {:?}; design fingerprint {}",
            ids(&r.design.ids),
            r.design.leaders,
            r.fingerprint
        ),
        format!("theta = {} rad ({})", r.design.theta, if r.theta_kept { "kept" } else { "re-chosen" }),
    ];
    header.extend(r.notes.iter().cloned());
    let text = r.file.to_yaml(&header);
    match out {
        Some(p) => {
            std::fs::write(p, &text).map_err(|e| fail(format!("{}: {e}", p.display())))?;
            eprintln!("wrote {}", p.display());
        }
        None => emit(&text),
    }
    for n in &r.notes {
        eprintln!("note: {n}");
    }
    Ok(0)
}

fn ids<'a>(v: impl IntoIterator<Item = &'a u32>) -> String {
    v.into_iter().map(|k| k.to_string()).collect::<Vec<_>>().join(",")
}

/// The sampled reference with the schedule's losses and switches (single integrators, the
/// design's control rate): trajectory.csv of every agent, summary.json with the survivors' errors
/// and the designs (segments).
pub(crate) fn cmd_simulate_reconfig(
    file: &FormationFile,
    schedule_path: &Path,
    duration: Option<f64>,
    yaw: YawModel,
    window: (f64, f64),
    out: &Path,
) -> Result<u8, Fail> {
    let text = std::fs::read_to_string(schedule_path).map_err(|e| fail(format!("{}: {e}", schedule_path.display())))?;
    let schedule = ReconfigSchedule::from_yaml(&text, &schedule_path.display().to_string())?;
    if !file.platform.is_default() {
        return Err(fail(
            "--reconfigure: platform models are not supported yet (single integrators only); remove `platform:` or --platform",
        ));
    }
    let sc = scenario_of(file)?.clone();
    let design = Design::new(file)?;
    let man = ManeuverTrajectory::from_scenario(&sc)?;
    let duration = duration.or(sc.duration).unwrap_or_else(|| man.end());
    if !(duration.is_finite() && duration > 0.0) {
        return Err(fail(format!("--duration {duration}: must be a finite positive number of seconds")));
    }
    let ticks = (duration * design.control_rate - 1e-9).ceil().max(0.0) as u64;
    let g0 = initial_states(&design, &sc, &man);
    let run = simulate_reconfig(file, &schedule, &man, &g0, ticks, yaw)?;
    std::fs::create_dir_all(out).map_err(|e| fail(format!("{}: {e}", out.display())))?;
    write_trajectory_csv(&out.join("trajectory.csv"), &run.traj.ids, &run.traj.t, &run.traj.g, &run.traj.g_star)?;
    let errs = run.survivor_max_errors();
    let segments: Vec<serde_json::Value> = run
        .segments
        .iter()
        .map(|s| {
            json!({"from_tick": s.from_tick, "epoch": s.epoch, "ids": s.ids, "leaders": s.leaders,
                   "theta": s.theta, "fingerprint": s.fingerprint, "notes": s.notes})
        })
        .collect();
    let summary = summarize(&run.traj.t, &errs, window)
        .with("mode", "sampled")
        .with("rate", design.control_rate)
        .with("law", design.law.to_string())
        .with("yaw", yaw.to_string())
        .with("duration", duration)
        .with("n", design.ids.len())
        .with("source", "centralized")
        .with("errors_of", "members (lost agents excluded from their loss on, spares until they join)")
        .with("lost_at_tick", json!(run.lost_at))
        .with("spares", json!(run.spares))
        .with("joined_at_tick", json!(run.joined_at))
        .with(
            "edges_lost_at_tick",
            json!(run.edges_lost_at.iter().map(|(e, t)| [e[0] as u64, e[1] as u64, *t]).collect::<Vec<_>>()),
        )
        .with("segments", json!(segments));
    summary.write_json(&out.join("summary.json"))?;
    let fmt = |v: Option<&f64>| v.map(|x| format!("{x:.3e}")).unwrap_or_else(|| "-".into());
    println!(
        "sampled {} with {} reconfiguration(s): members' max error over [{}, {}] = {:.3e}; end {}; wrote {}",
        design.law,
        run.segments.len() - 1,
        window.0,
        window.1,
        summary.max_error_window,
        fmt(summary.error_at.get("end")),
        out.display()
    );
    Ok(0)
}
