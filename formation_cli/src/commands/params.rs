//! `formation params`: the ROS 2 parameter file of one agent (stdout) or of all agents.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::design::Design;

use super::emit;
use crate::error::{fail, Fail};

pub(crate) fn cmd_params(path: &Path, agent: Option<u32>, all: bool, out_dir: Option<&Path>) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let design = Design::new(&file)?;
    let fp = formation_core::params::fingerprint_of(&design)?;
    if all {
        let dir = out_dir.ok_or_else(|| fail("--all needs --out-dir DIR"))?;
        std::fs::create_dir_all(dir).map_err(|e| fail(format!("{}: {e}", dir.display())))?;
        for &k in &design.ids {
            let p = design.agent_params(k)?;
            let target = dir.join(format!("agent_{k}.yaml"));
            let text = p.to_ros_params_yaml_signed(fp)
                + &formation_core::params::platform_params_yaml(&file.platform.for_agent(k));
            std::fs::write(&target, text).map_err(|e| fail(format!("{}: {e}", target.display())))?;
        }
        println!("wrote {} parameter files to {}", design.ids.len(), dir.display());
    } else {
        let k = agent.expect("clap requires --agent or --all");
        if design.index_of(k).is_none() {
            return Err(fail(format!("agent {k}: is not an agent of this formation (agents: {:?})", design.ids)));
        }
        emit(
            &(design.agent_params(k)?.to_ros_params_yaml_signed(fp)
                + &formation_core::params::platform_params_yaml(&file.platform.for_agent(k))),
        );
    }
    Ok(0)
}
