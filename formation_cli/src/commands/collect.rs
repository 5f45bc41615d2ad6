//! `formation collect DIR`: the agents' closing counters (their `<who>: stopping; …` lines in
//! DIR/logs) into DIR/summary.json, next to the world's figures: what each agent shed (issue 21:
//! inputs older than its `max_input_age`, skipped unprocessed) and its inbox's drops and rejections.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{json, Value};

use crate::error::{fail, Fail};

/// The closing counters of one agent's log.
#[derive(Debug, Default, PartialEq)]
pub(crate) struct Closing {
    /// followers: `Counters { …, shed: N }`
    pub shed: Option<u64>,
    pub inbox_dropped: u64,
    pub inbox_rejected: u64,
}

/// The number after `key` (e.g. "shed: ") in `line`.
fn number_after(line: &str, key: &str) -> Option<u64> {
    let rest = &line[line.find(key)? + key.len()..];
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse().ok()
}

/// The last closing line of a log, parsed (None: the agent never said it, e.g. killed).
pub(crate) fn closing_of(log: &str) -> Option<Closing> {
    let line = log.lines().rev().find(|l| l.contains(": stopping; "))?;
    let inbox = &line[line.find("inbox dropped ")?..];
    Some(Closing {
        shed: number_after(line, "shed: "),
        inbox_dropped: number_after(inbox, "inbox dropped ")?,
        inbox_rejected: number_after(inbox, "rejected ")?,
    })
}

pub(crate) fn cmd_collect(dir: &Path) -> Result<u8, Fail> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| fail(format!("{}: {e}", path.display())))?;
    let mut summary: Value =
        serde_json::from_str(&text).map_err(|e| fail(format!("{}: not JSON: {e}", path.display())))?;
    let logs = dir.join("logs");
    let entries = std::fs::read_dir(&logs).map_err(|e| fail(format!("{}: {e}", logs.display())))?;
    let mut agents = BTreeMap::new();
    let mut silent = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(id) = name
            .strip_suffix(".log")
            .and_then(|n| n.strip_prefix("agent_").or_else(|| n.strip_prefix("leader_")))
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        let log = std::fs::read_to_string(e.path()).map_err(|err| fail(format!("{}: {err}", e.path().display())))?;
        match closing_of(&log) {
            Some(c) => {
                agents.insert(id, c);
            }
            None => silent.push(id),
        }
    }
    silent.sort_unstable();
    let shed_total: u64 = agents.values().filter_map(|c| c.shed).sum();
    let by_agent: serde_json::Map<String, Value> = agents
        .iter()
        .map(|(id, c)| {
            let mut v = json!({"inbox_dropped": c.inbox_dropped, "inbox_rejected": c.inbox_rejected});
            if let Some(s) = c.shed {
                v["shed"] = json!(s);
            }
            (id.to_string(), v)
        })
        .collect();
    let obj = summary.as_object_mut().ok_or_else(|| fail(format!("{}: not a JSON object", path.display())))?;
    obj.insert(
        "agents_closing".into(),
        json!({"shed_total": shed_total, "by_agent": by_agent, "no_closing_line": silent}),
    );
    let out = serde_json::to_string_pretty(&summary).map_err(|e| fail(e.to_string()))?;
    std::fs::write(&path, out + "\n").map_err(|e| fail(format!("{}: {e}", path.display())))?;
    println!("{}: {} agents' closing counters, {shed_total} inputs shed", path.display(), agents.len());
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_followers_and_a_leaders_closing_lines_are_read() {
        let follower = "[INFO] [1.0] [agent_10.agent_node]: resumed\n[INFO] [2.0] [agent_10.agent_node]: follower 10: stopping; Counters { commands: 3658, rejected: 1948, superseded: 0, predicted: 2775, sessions: 0, held_dropped: 0, shed: 1947 }; watchdog stops 148 (1.240 s); messages received 11820, published 11124 (the inbox's samples, not /clock), inbox dropped 3, rejected 12, read errors 0, /clock rejected 0\n";
        assert_eq!(closing_of(follower), Some(Closing { shed: Some(1947), inbox_dropped: 3, inbox_rejected: 12 }));
        let leader = "[INFO] [2.0] [agent_1.leader_node]: leader 1: stopping; LeaderCounters { fixes: 10 }; watchdog stops 0 (0.000 s); messages received 9, published 9 (the inbox's samples, not /clock), inbox dropped 0, rejected 7, read errors 0, /clock rejected 0";
        assert_eq!(closing_of(leader), Some(Closing { shed: None, inbox_dropped: 0, inbox_rejected: 7 }));
        assert_eq!(closing_of("[INFO] killed before its end\n"), None);
    }
}
