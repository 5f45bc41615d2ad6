//! `formation plot`: DIR/trajectory.csv into DIR/paths.png and DIR/errors.png (and headings.png).

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::summary::read_trajectory_csv_with_platform;

use super::plot_info;
use crate::error::{fail, Fail};
use crate::plot::{plot_all, plot_headings, PlotInfo};

pub(crate) fn cmd_plot(dir: &Path, formation: Option<&Path>) -> Result<u8, Fail> {
    let ((ids, t, g, gs), platform) = read_trajectory_csv_with_platform(&dir.join("trajectory.csv"))?;
    let mut info = match formation {
        Some(p) => plot_info(&FormationFile::load(p)?),
        None => PlotInfo::default(),
    };
    if info.title.is_empty() {
        info.title = dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    }
    if t.is_empty() {
        return Err(fail(format!("{}: no samples", dir.join("trajectory.csv").display())));
    }
    plot_all(dir, &ids, &t, &g, &gs, &info)?;
    if let Some(pf) = &platform {
        plot_headings(&dir.join("headings.png"), &ids, &t, pf, &info)?;
        println!("wrote {}", dir.join("headings.png").display());
    }
    println!("wrote {} and {}", dir.join("paths.png").display(), dir.join("errors.png").display());
    Ok(0)
}
