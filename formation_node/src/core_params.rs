//! formation_core's parameter lookups over a node's parameters, so a node builds its
//! `FollowerParams` / `LeaderParams` from `--params-file` / `-p` values.

use crate::params::{ParamValue, Params};

/// A lookup closure for `FollowerParams::from_lookup` / `LeaderParams::from_lookup` (the node's
/// values are formation_core's: one [`ParamValue`] type).
pub fn core_lookup(params: &Params) -> impl Fn(&str) -> Option<ParamValue> + '_ {
    params.lookup()
}

/// An agent node's parameters read in two parts: the formation's per-agent parameters through
/// [`ParamAudit::lookup`] (formation_core's `FollowerParams` / `LeaderParams`, the platform, the
/// design fingerprint), which records every name asked for, then the node's own knobs as one
/// typed struct from the rest ([`ParamAudit::rest`], `#[serde(deny_unknown_fields)]`): a name
/// neither part knows — a misspelled `-p` — is an error naming it and where it was set.
pub struct ParamAudit<'a> {
    params: &'a Params,
    asked: std::cell::RefCell<std::collections::BTreeSet<String>>,
}

impl<'a> ParamAudit<'a> {
    pub fn new(params: &'a Params) -> Self {
        ParamAudit { params, asked: Default::default() }
    }

    /// A lookup for formation_core, recording the names it is asked for.
    pub fn lookup(&self) -> impl Fn(&str) -> Option<ParamValue> + '_ {
        move |name| {
            self.asked.borrow_mut().insert(name.to_string());
            self.params.get(name).cloned()
        }
    }

    /// Every parameter the lookups did not ask for, as the node's typed struct `T`.
    pub fn rest<T: serde::de::DeserializeOwned>(&self, node: &str) -> crate::Result<T> {
        let asked = self.asked.borrow();
        self.params.typed_except(node, &|name| asked.contains(name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize, PartialEq)]
    #[serde(deny_unknown_fields, default)]
    struct Knobs {
        timing: String,
        use_sim_time: bool,
    }

    impl Default for Knobs {
        fn default() -> Self {
            Knobs { timing: "reactive".into(), use_sim_time: false }
        }
    }

    fn params(kv: &[(&str, ParamValue)]) -> Params {
        let kv: Vec<(String, ParamValue)> = kv.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
        Params::resolve("/agent_3/agent_node", &[], &kv).unwrap()
    }

    #[test]
    fn names_the_lookups_asked_for_are_not_the_nodes_own() {
        let p = params(&[
            ("agent_id", ParamValue::Int(3)),
            ("k_f", ParamValue::Double(2.0)),
            ("timing", ParamValue::Str("pipelined".into())),
        ]);
        let audit = ParamAudit::new(&p);
        let get = audit.lookup();
        assert_eq!(get("agent_id"), Some(ParamValue::Int(3)));
        assert_eq!(get("k_f"), Some(ParamValue::Double(2.0)));
        assert_eq!(get("absent"), None);
        let k: Knobs = audit.rest("agent_node").unwrap();
        assert_eq!(k, Knobs { timing: "pipelined".into(), use_sim_time: false });
    }

    #[test]
    fn a_name_nobody_asked_for_is_an_error_naming_it() {
        let p = params(&[("agent_id", ParamValue::Int(3)), ("watchdog_timout", ParamValue::Double(0.5))]);
        let audit = ParamAudit::new(&p);
        let _ = audit.lookup()("agent_id");
        let e = audit.rest::<Knobs>("agent_node").unwrap_err().to_string();
        assert!(e.contains("watchdog_timout") && e.contains("agent_node") && e.contains("unknown field"), "{e}");
        // a formation key the lookups did not ask for (a leader's key on a follower) is unknown too
        let p = params(&[("k_l", ParamValue::Double(3.0))]);
        let e = ParamAudit::new(&p).rest::<Knobs>("agent_node").unwrap_err().to_string();
        assert!(e.contains("k_l"), "{e}");
    }
}
