//! Checks of fields that come from the wire (any process on the network may publish anything on
//! any topic): each returns what is wrong, naming the field and the value, for the node to count
//! and log (never to panic on).

/// How far into the future (s, on the receiver's clock) a stamp may be: more than the clock
/// skew and queueing a real system has, far less than what would freeze a "newest sample" rule.
pub const MAX_AHEAD_S: f64 = 1.0;

/// What is wrong with a message from the wire, naming the topic or field and the value: every
/// node's wire checks return it (the node counts and logs it, never panics on it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("{field} has a non-finite value ({value}) in {values:?}")]
    NonFinite { field: String, value: f64, values: Vec<f64> },
    #[error("{field} {t} is not a valid time")]
    BadTime { field: String, t: f64 },
    #[error("{field} {t:.3} s is in the future (now {now:.3} s, at most {MAX_AHEAD_S} s ahead allowed)")]
    Future { field: String, t: f64, now: f64 },
    #[error("{field} {t:.3} s is old (now {now:.3} s, at most {max_age:.3} s before allowed)")]
    Old { field: String, t: f64, now: f64, max_age: f64 },
    #[error("{field} = {got} on {topic}, whose owner is {want}")]
    Owner { topic: String, field: String, got: u32, want: u32 },
    /// A check of one node's own (a neighbour it does not sense, a sweep kind on the wrong
    /// topic, another design's fingerprint, …): the sentence says which field and value.
    #[error("{0}")]
    Invalid(String),
}

/// All values finite.
pub fn finite(field: &str, v: &[f64]) -> Result<(), WireError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(&value) => Err(WireError::NonFinite { field: field.to_string(), value, values: v.to_vec() }),
        None => Ok(()),
    }
}

/// A stamp (s): finite, not negative, and not more than [`MAX_AHEAD_S`] after `now` (when the
/// receiver knows its time).
pub fn stamp(field: &str, t: f64, now: Option<f64>) -> Result<f64, WireError> {
    if !t.is_finite() || t < 0.0 {
        return Err(WireError::BadTime { field: field.to_string(), t });
    }
    if let Some(now) = now {
        if t > now + MAX_AHEAD_S {
            return Err(WireError::Future { field: field.to_string(), t, now });
        }
    }
    Ok(t)
}

/// A stamp not older than `max_age` s before `now` (when the receiver follows a clock it trusts:
/// old history, or a stray message stamped long ago).
pub fn recent(field: &str, t: f64, now: Option<f64>, max_age: f64) -> Result<f64, WireError> {
    match now {
        Some(now) if t < now - max_age => Err(WireError::Old { field: field.to_string(), t, now, max_age }),
        _ => Ok(t),
    }
}

/// An id field must name the owner of the topic the message came on (the sender is the topic's
/// owner, not whatever the body says).
pub fn owner(topic: &str, field: &str, got: u32, want: u32) -> Result<(), WireError> {
    if got != want {
        return Err(WireError::Owner { topic: topic.to_string(), field: field.to_string(), got, want });
    }
    Ok(())
}

/// Restart of the process that numbers the steps (the world): a receiver sees steps far from the
/// newest it has seen (behind: the world started again; ahead: it missed a long stretch),
/// consistently. Within `window` steps is normal reordering; [`EVIDENCE`] valid messages in a row
/// that are far from the current session and near each other mean a new session: the receiver
/// resets its step window. A lone stray message (e.g. step = u64::MAX) is just rejected.
#[derive(Debug, Clone, Default)]
pub struct SessionWatch {
    newest: Option<u64>,
    candidate: Option<u64>,
    evidence: u32,
    /// New sessions seen.
    pub restarts: u64,
}

/// Consecutive far-off, mutually consistent messages that mean a restart.
pub const EVIDENCE: u32 = 4;

impl SessionWatch {
    pub fn new() -> Self {
        Self::default()
    }

    /// The newest step of the current session.
    pub fn newest(&self) -> Option<u64> {
        self.newest
    }

    /// A valid message of step `step`. Returns true when it starts a new session.
    pub fn observe(&mut self, step: u64, window: u64) -> bool {
        let Some(n) = self.newest else {
            self.newest = Some(step);
            return false;
        };
        if step.abs_diff(n) <= window {
            self.newest = Some(n.max(step));
            self.candidate = None;
            self.evidence = 0;
            return false;
        }
        match self.candidate {
            Some(c) if step.abs_diff(c) <= window => {
                self.evidence += 1;
                self.candidate = Some(c.max(step));
            }
            _ => {
                self.candidate = Some(step);
                self.evidence = 1;
            }
        }
        if self.evidence >= EVIDENCE {
            self.newest = self.candidate.take();
            self.evidence = 0;
            self.restarts += 1;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_field_and_value() {
        assert!(finite("value", &[1.0, 2.0]).is_ok());
        let e = finite("sweep value", &[1.0, f64::INFINITY]).unwrap_err();
        assert!(e.to_string().contains("sweep value") && e.to_string().contains("inf"), "{e}");
        assert!(stamp("stamp", f64::NAN, None).is_err());
        assert!(stamp("stamp", -1.0, None).is_err());
        assert_eq!(stamp("stamp", 10.5, Some(10.0)), Ok(10.5));
        let e = stamp("header.stamp", 2e9, Some(10.0)).unwrap_err();
        assert!(e.to_string().contains("future") && e.to_string().contains("header.stamp"), "{e}");
        assert_eq!(recent("stamp", 9.5, Some(10.0), 0.64), Ok(9.5));
        assert!(recent("stamp", 0.0, Some(10.0), 0.64).unwrap_err().to_string().contains("old"));
        assert_eq!(recent("stamp", 0.0, None, 0.64), Ok(0.0));
        let e = owner("/agent_3/sweep", "sender_id", 9, 3).unwrap_err();
        assert!(
            e.to_string().contains("9")
                && e.to_string().contains("/agent_3/sweep")
                && e.to_string().contains("owner is 3"),
            "{e}"
        );
    }

    #[test]
    fn a_restart_needs_consistent_evidence() {
        let mut w = SessionWatch::new();
        for k in 0..1000 {
            assert!(!w.observe(k, 64));
        }
        // reordering inside the window, a lone old message, u64::MAX: no new session
        assert!(!w.observe(950, 64));
        assert!(!w.observe(3, 64));
        assert!(!w.observe(999, 64));
        assert!(!w.observe(u64::MAX, 64));
        // garbage interleaved with the real steps never adds up to a restart
        for k in 1000..1100 {
            assert!(!w.observe(u64::MAX, 64));
            assert!(!w.observe(0, 64));
            assert!(!w.observe(k, 64));
        }
        assert_eq!(w.newest(), Some(1099));
        // the world restarted: steps 0, 1, 2, 3 ...
        let mut w = SessionWatch::new();
        for k in 0..1000 {
            w.observe(k, 64);
        }
        let fired: Vec<bool> = (0..6).map(|k| w.observe(k, 64)).collect();
        assert_eq!(fired, vec![false, false, false, true, false, false]);
        assert_eq!(w.restarts, 1);
    }
}
