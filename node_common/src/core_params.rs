//! Bridge from ROS parameters to `formation_core`'s parameter lookups, so a node builds its
//! `FollowerParams` / `LeaderParams` from `--params-file` / `-p` values.

use formation_core::params::ParamValue as CoreValue;

use crate::params::{ParamValue, Params};

/// Convert one ROS parameter value to the core library's value type.
pub fn to_core(v: &ParamValue) -> Option<CoreValue> {
    Some(match v {
        ParamValue::Bool(b) => CoreValue::Bool(*b),
        ParamValue::Int(i) => CoreValue::Int(*i),
        ParamValue::Double(d) => CoreValue::Double(*d),
        ParamValue::Str(s) => CoreValue::Str(s.clone()),
        ParamValue::DoubleArray(a) => CoreValue::DoubleArray(a.clone()),
        ParamValue::IntArray(a) => CoreValue::IntArray(a.clone()),
        _ => return None,
    })
}

/// A lookup closure for `FollowerParams::from_lookup` / `LeaderParams::from_lookup`.
pub fn core_lookup(params: &Params) -> impl Fn(&str) -> Option<CoreValue> + '_ {
    move |name| params.get(name).and_then(to_core)
}
