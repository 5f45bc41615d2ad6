//! `formation check`: the design report, human or JSON; exit 1 when not admissible.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::design::{check, Design};

use super::emit;
use crate::error::{fail, Fail};

pub(crate) fn cmd_check(path: &Path, as_json: bool) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let report = check(&file);
    // the sweep's critical path (issue 21), for an admissible design
    let path = if report.admissible { Design::new(&file).ok().map(|d| d.sweep_critical_path()) } else { None };
    if as_json {
        let mut value = serde_json::to_value(&report).map_err(|e| fail(format!("report: {e}")))?;
        if let (Some(p), Some(map)) = (&path, value.as_object_mut()) {
            map.insert("sweep_critical_path".into(), serde_json::json!({"hops": p.hops, "chain": p.to_string()}));
        }
        let text = serde_json::to_string_pretty(&value).map_err(|e| fail(format!("report: {e}")))?;
        emit(&(text + "\n"));
    } else {
        emit(&report.to_human());
        if let Some(p) = &path {
            emit(&format!("sweep critical path: {p}\n"));
        }
    }
    Ok(if report.admissible { 0 } else { 1 })
}
