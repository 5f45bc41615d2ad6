//! `formation check`: the design report, human or JSON; exit 1 when not admissible.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::design::{check, Design, DEFAULT_HOP_S};

use super::emit;
use crate::error::{fail, Fail};

pub(crate) fn cmd_check(path: &Path, as_json: bool, rate: Option<f64>, hop_ms: Option<f64>) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    for (name, v) in [("--rate", rate), ("--hop-ms", hop_ms)] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(fail(format!("{name} {v}: must be a finite positive number")));
        }
    }
    let report = check(&file);
    // the sweep's critical path and the pipeline depth it asks for (issue 21), when admissible
    let design = if report.admissible { Design::new(&file).ok() } else { None };
    let path = design.as_ref().map(|d| d.sweep_critical_path());
    let hop_s = hop_ms.map_or(DEFAULT_HOP_S, |ms| ms * 1e-3);
    let depth =
        path.as_ref().zip(design.as_ref()).map(|(p, d)| p.pipeline_depth(rate.unwrap_or(d.control_rate), hop_s));
    // edges whose target relative attitude passes ±π (the wrapped yaw measurement flips there)
    let wraps = match &design {
        Some(d) => formation_core::attitude::attitude_wraps(&file, d)?,
        None => vec![],
    };
    if as_json {
        let mut value = serde_json::to_value(&report).map_err(|e| fail(format!("report: {e}")))?;
        if let (Some(_), Some(map)) = (&design, value.as_object_mut()) {
            map.insert(
                "attitude_wraps".into(),
                serde_json::to_value(&wraps).map_err(|e| fail(format!("report: {e}")))?,
            );
        }
        if let (Some(p), Some(q), Some(map)) = (&path, &depth, value.as_object_mut()) {
            map.insert("sweep_critical_path".into(), serde_json::json!({"hops": p.hops, "chain": p.to_string()}));
            map.insert(
                "pipeline".into(),
                serde_json::json!({"rate": 1.0 / q.period_s, "hop_s": hop_s, "needed_s": q.needed_s,
                                   "lookahead": q.lookahead, "timing": timing_name(q.lookahead), "fits": q.fits}),
            );
        }
        let text = serde_json::to_string_pretty(&value).map_err(|e| fail(format!("report: {e}")))?;
        emit(&(text + "\n"));
    } else {
        emit(&report.to_human());
        if let (Some(p), Some(q)) = (&path, &depth) {
            emit(&format!("sweep critical path: {p}\n"));
            emit(&format!(
                "pipeline at {} Hz: timing {} ({} ticks ahead): the sweep needs {:.2} ms ({} hops × {:.3} ms × 2) of {:.2} ms{}\n",
                1.0 / q.period_s,
                timing_name(q.lookahead),
                q.lookahead,
                q.needed_s * 1e3,
                p.hops,
                hop_s * 1e3,
                q.lookahead as f64 * q.period_s * 1e3,
                if q.fits { "" } else { ": does not fit even four ticks ahead, lower the rate" }
            ));
        }
        for w in &wraps {
            emit(&format!(
                "warning: agent {} senses {}: their target relative attitude reaches {:.3} rad at t = {:.2} s, past ±π: the wrapped relative-yaw measurement flips there and an agent may turn a full revolution (docs/DESIGN.md, \"Relative attitudes past ±π\")\n",
                w.observer, w.target, w.max_abs, w.at
            ));
        }
    }
    Ok(if report.admissible { 0 } else { 1 })
}

/// The agents' `timing` that computes `lookahead` ticks ahead (formation_node::timing).
fn timing_name(lookahead: u64) -> String {
    if lookahead == 2 {
        "pipelined".into()
    } else {
        format!("pipelined_{lookahead}")
    }
}
