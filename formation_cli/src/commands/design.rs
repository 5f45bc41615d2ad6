//! `formation design` / `formation generate`: design the sensing graph of a shape and write the
//! formation file, re-checked as written.

use std::path::Path;

use formation_core::config::{FormationFile, ShapeFile};
use formation_core::design::check;
use formation_core::sensing_design::design_graph;
use formation_core::shapes::declare_physical_constraints;

use super::emit;
use crate::error::{fail, Fail};

/// Design the sensing graph, write the formation file, re-check what was written.
pub(crate) fn cmd_design(shape: &ShapeFile, mut header: Vec<String>, out: Option<&Path>) -> Result<u8, Fail> {
    let mut d = design_graph(shape)?;
    // r (eq:collision_constraint) and r_max (eq:range_constraint) for the planner, unless declared
    let constraint_notes = declare_physical_constraints(&mut d.file, d.stats.theta)?;
    let st = &d.stats;
    header.push(format!(
        "{} agents, {} DEPs (longest {} inner); longest sensing edge {:.4} m (lower bound {:.4}, {}); total {:.4} m (lower bound {:.4})",
        st.n, st.deps, st.longest_dep, st.longest_edge, st.lower_bound_longest, st.lower_bound_method, st.total_length, st.lower_bound_total
    ));
    header.push(format!(
        "theta = {} rad ({})",
        st.theta,
        match shape.formation.theta {
            formation_core::config::ThetaSpec::Auto => "chosen by theta: auto",
            _ => "given",
        }
    ));
    if let Some(r) = shape.formation.max_range {
        header.push(format!("max_range = {r} m (every sensing edge is within it)"));
    }
    header.extend(constraint_notes);
    let text = d.file.to_yaml(&header);
    // What is written must pass `formation check` as written.
    let back = FormationFile::from_yaml(&text, "designed formation")?;
    let report = check(&back);
    if !report.admissible {
        return Err(Fail {
            code: 1,
            message: format!("internal: the written formation is not admissible: {}", report.failures.join("; ")),
        });
    }
    match out {
        Some(p) => {
            std::fs::write(p, &text).map_err(|e| fail(format!("{}: {e}", p.display())))?;
            eprintln!("{}; wrote {}", st.to_human(), p.display());
        }
        None => {
            eprintln!("{}", st.to_human());
            emit(&text);
        }
    }
    Ok(0)
}
