//! One module per subcommand, and what several of them share.

pub(crate) mod check;
pub(crate) mod collect;
pub(crate) mod design;
pub(crate) mod enclaves;
pub(crate) mod params;
pub(crate) mod plot;
pub(crate) mod reconfig;
pub(crate) mod simulate;
pub(crate) mod targets;

use formation_core::config::{FormationFile, ScenarioSpec};

use crate::error::{fail, Fail};
use crate::plot::PlotInfo;

pub(crate) fn scenario_of(file: &FormationFile) -> Result<&ScenarioSpec, Fail> {
    file.scenario
        .as_ref()
        .ok_or_else(|| fail("scenario: the file has no `scenario:` section (give one with --scenario FILE)"))
}

/// Write to stdout; a closed pipe (`| head`) ends the program quietly instead of panicking.
pub(crate) fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if out.write_all(text.as_bytes()).and_then(|_| out.flush()).is_err() {
        std::process::exit(0);
    }
}

pub(crate) fn plot_info(file: &FormationFile) -> PlotInfo {
    let f = &file.formation;
    PlotInfo {
        leaders: f.leaders.clone(),
        edges: f.sensing.iter().flat_map(|(&k, s)| s.iter().map(move |&i| (i, k))).collect(),
        title: String::new(),
        obstacles: file.scenario.iter().flat_map(|s| s.obstacles.iter().map(|o| o.vertices.clone())).collect(),
    }
}
