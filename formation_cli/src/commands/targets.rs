//! `formation targets`: the targets g*_k(t) and rates of the scenario's maneuver as JSON.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::design::check;
use formation_core::geometry::{target, target_rate};
use formation_core::maneuver::ManeuverTrajectory;

use super::{emit, scenario_of};
use crate::error::{fail, Fail};

pub(crate) fn cmd_targets(path: &Path, scenario: Option<&Path>, at: &[f64]) -> Result<u8, Fail> {
    let file = FormationFile::load_with_scenario(path, scenario)?;
    let sc = scenario_of(&file)?;
    let man = ManeuverTrajectory::from_scenario(sc)?;
    // Targets are geometry only: θ from the design report (resolves `auto`), nominal from the file.
    let report = check(&file);
    let theta = report.theta;
    let mut agents: Vec<_> =
        file.formation.agents.iter().map(|a| (a.id, nalgebra::Vector3::new(a.x.0, a.y.0, a.phi.0))).collect();
    agents.sort_by_key(|a| a.0);
    #[derive(serde::Serialize)]
    struct AgentTarget {
        id: u32,
        g: [f64; 3],
        g_dot: [f64; 3],
    }
    #[derive(serde::Serialize)]
    struct Sample {
        t: f64,
        s: [f64; 3],
        tau: [f64; 3],
        s_dot: [f64; 3],
        tau_dot: [f64; 3],
        agents: Vec<AgentTarget>,
    }
    let a3 = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    let mut out = Vec::new();
    for &t in at {
        if !t.is_finite() {
            return Err(fail(format!("--at {t}: not a finite time")));
        }
        let m = man.eval(t);
        let agents = agents
            .iter()
            .map(|(id, g)| AgentTarget {
                id: *id,
                g: a3(&target(g, theta, &m.s, &m.tau)),
                g_dot: a3(&target_rate(g, theta, &m.s_dot, &m.tau_dot)),
            })
            .collect();
        out.push(Sample { t, s: a3(&m.s), tau: a3(&m.tau), s_dot: a3(&m.s_dot), tau_dot: a3(&m.tau_dot), agents });
    }
    emit(&(serde_json::to_string_pretty(&out).expect("json") + "\n"));
    Ok(0)
}
