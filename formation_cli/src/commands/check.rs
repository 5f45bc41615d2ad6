//! `formation check`: the design report, human or JSON; exit 1 when not admissible.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::design::check;

use super::emit;
use crate::error::{fail, Fail};

pub(crate) fn cmd_check(path: &Path, as_json: bool) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let report = check(&file);
    if as_json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| fail(format!("report: {e}")))?;
        emit(&(text + "\n"));
    } else {
        emit(&report.to_human());
    }
    Ok(if report.admissible { 0 } else { 1 })
}
