//! An imperfect world: what real sensors, links and actuators do to the control loop, as a pure,
//! seeded model the world node applies (all off by default).
//!
//! * **noise**: zero-mean Gaussian, independent per message and coordinate, on every relative
//!   pose (x, y with σ = `noise_position` m, yaw with σ = `noise_yaw` rad, re-wrapped to (−π, π])
//!   and on every GPS fix (same σ's);
//! * **loss**: each sensor message (relative pose, GPS) is lost with probability `loss`. In
//!   realtime the world does not publish it (the agent misses that step, its previous command is
//!   held); in lockstep, where every step must complete, the receiver is given the last value it
//!   did receive again (sample-and-hold, what a receiver that keeps its last sample uses);
//! * **latency**: `latency` s between the sensor tick a command answers and the moment it acts:
//!   a command takes effect `latency` s after the world would otherwise have applied it (in
//!   lockstep: after its tick's instant, exact and deterministic; in realtime: after it arrived),
//!   the previous command acting until then (zero-order hold with a dead time, [`ActuationDelay`]);
//! * **saturation**: the actuator limits ‖(u_x, u_y)‖ ≤ `max_speed` (direction kept) and
//!   |ω| ≤ `max_turn_rate` ([`Imperfections::saturate`]).
//!
//! One `seed` makes a run reproducible (ChaCha8; the sequence of draws depends only on the seed
//! and on the order of the world's ticks, not on timing).

use std::collections::VecDeque;

use formation_core::config::AgentId;
use formation_core::geometry::wrap_angle;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

/// The parameters (world node parameters of the same names; all off by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Imperfections {
    /// σ of the position noise (m) on relative poses and GPS.
    pub noise_position: f64,
    /// σ of the yaw noise (rad) on relative poses and GPS.
    pub noise_yaw: f64,
    /// Probability that one sensor message is lost, in [0, 1].
    pub loss: f64,
    /// Added sense → act latency (s), ≥ 0.
    pub latency: f64,
    /// Linear speed limit (m/s); infinite = none.
    pub max_speed: f64,
    /// Turn-rate limit (rad/s); infinite = none.
    pub max_turn_rate: f64,
    /// Seed of the noise and loss draws.
    pub seed: u64,
}

impl Default for Imperfections {
    fn default() -> Self {
        Imperfections {
            noise_position: 0.0,
            noise_yaw: 0.0,
            loss: 0.0,
            latency: 0.0,
            max_speed: f64::INFINITY,
            max_turn_rate: f64::INFINITY,
            seed: 1,
        }
    }
}

/// A parameter out of range (its name and value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("world parameter {name}: {value} {why}")]
pub struct BadImperfection {
    pub name: &'static str,
    pub value: f64,
    pub why: &'static str,
}

impl Imperfections {
    /// Every parameter in range, or the first that is not.
    pub fn validate(&self) -> Result<(), BadImperfection> {
        let bad = |name, value, why| Err(BadImperfection { name, value, why });
        for (name, v) in
            [("noise_position", self.noise_position), ("noise_yaw", self.noise_yaw), ("latency", self.latency)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "must be a finite number >= 0");
            }
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return bad("loss", self.loss, "must be a probability in [0, 1]");
        }
        for (name, v) in [("max_speed", self.max_speed), ("max_turn_rate", self.max_turn_rate)] {
            if v.is_nan() || v <= 0.0 {
                return bad(name, v, "must be > 0 (infinite = no limit)");
            }
        }
        Ok(())
    }

    /// Nothing imperfect at all.
    pub fn is_perfect(&self) -> bool {
        *self == Imperfections { seed: self.seed, ..Default::default() }
    }

    /// The actuator: speed and turn-rate limits.
    pub fn saturate(&self, u: &Vector3<f64>) -> Vector3<f64> {
        let speed = u[0].hypot(u[1]);
        let k = if speed > self.max_speed { self.max_speed / speed } else { 1.0 };
        Vector3::new(u[0] * k, u[1] * k, u[2].clamp(-self.max_turn_rate, self.max_turn_rate))
    }

    /// For summary.json (infinite limits as null).
    pub fn to_json(&self) -> serde_json::Value {
        let lim = |v: f64| if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null };
        serde_json::json!({
            "noise_position": self.noise_position,
            "noise_yaw": self.noise_yaw,
            "loss": self.loss,
            "latency": self.latency,
            "max_speed": lim(self.max_speed),
            "max_turn_rate": lim(self.max_turn_rate),
            "seed": self.seed,
        })
    }
}

/// What the imperfections did during a run (summary.json).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ImperfectCounters {
    /// Sensor messages lost (not published, or replaced by the previous sample in lockstep).
    pub lost: u64,
    /// Sensor messages delivered (with noise if any).
    pub delivered: u64,
    /// Commands limited by the actuator.
    pub saturated: u64,
}

/// The seeded random part: noise and loss draws.
pub struct Imperfect {
    pub p: Imperfections,
    rng: ChaCha8Rng,
    pub counters: ImperfectCounters,
}

impl Imperfect {
    pub fn new(p: Imperfections) -> Self {
        Imperfect { rng: ChaCha8Rng::seed_from_u64(p.seed), p, counters: ImperfectCounters::default() }
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        if sigma == 0.0 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut self.rng);
        sigma * z
    }

    /// A measured pose (relative or GPS): noise added, yaw re-wrapped to (−π, π].
    pub fn measure(&mut self, truth: &Vector3<f64>) -> Vector3<f64> {
        let (sp, sy) = (self.p.noise_position, self.p.noise_yaw);
        let n = Vector3::new(self.gauss(sp), self.gauss(sp), self.gauss(sy));
        let mut m = truth + n;
        if sy > 0.0 {
            m[2] = wrap_angle(m[2]);
        }
        m
    }

    /// Is this message lost? (one draw per message; no draw when `loss` is 0, so a run without
    /// loss has the same noise sequence as before)
    pub fn lost(&mut self) -> bool {
        let lost = self.p.loss > 0.0 && self.rng.gen::<f64>() < self.p.loss;
        if lost {
            self.counters.lost += 1;
        } else {
            self.counters.delivered += 1;
        }
        lost
    }

    /// The actuator limits, counted.
    pub fn saturate(&mut self, u: &Vector3<f64>) -> Vector3<f64> {
        let s = self.p.saturate(u);
        if s != *u {
            self.counters.saturated += 1;
        }
        s
    }
}

/// What the world's sensors deliver in one tick, imperfections applied: noise on every pose; a
/// lost message is left out (realtime) or replaced by the receiver's last delivered sample
/// (lockstep, `hold`). Messages are drawn in a fixed order (relatives by (observer, target), then
/// GPS by agent), so one seed gives one sequence of draws.
pub struct Sensors {
    pub model: Imperfect,
    hold: bool,
    last_rel: HoldLast<(AgentId, AgentId), crate::RelativeOut>,
    last_gps: HoldLast<AgentId, crate::GpsOut>,
}

impl Sensors {
    /// `hold`: lockstep (sample-and-hold on loss); otherwise lost messages are not published.
    pub fn new(p: Imperfections, hold: bool) -> Self {
        Sensors { model: Imperfect::new(p), hold, last_rel: HoldLast::new(), last_gps: HoldLast::new() }
    }

    pub fn relatives(&mut self, mut truth: Vec<crate::RelativeOut>) -> Vec<crate::RelativeOut> {
        truth.sort_by_key(|r| (r.observer, r.target));
        let mut out = Vec::with_capacity(truth.len());
        for r in truth {
            let measured = crate::RelativeOut { pose: self.model.measure(&r.pose), ..r };
            let lost = self.model.lost();
            if !self.hold {
                if !lost {
                    out.push(measured);
                }
                continue;
            }
            if let Some(m) = self.last_rel.pass((r.observer, r.target), measured, lost) {
                out.push(m);
            }
        }
        out
    }

    pub fn gps(&mut self, mut truth: Vec<crate::GpsOut>) -> Vec<crate::GpsOut> {
        truth.sort_by_key(|g| g.agent);
        let mut out = Vec::with_capacity(truth.len());
        for g in truth {
            let mut measured = crate::GpsOut { pose: self.model.measure(&g.pose), ..g };
            measured.pose[2] = wrap_angle(measured.pose[2]);
            let lost = self.model.lost();
            if !self.hold {
                if !lost {
                    out.push(measured);
                }
                continue;
            }
            if let Some(m) = self.last_gps.pass(g.agent, measured, lost) {
                out.push(m);
            }
        }
        out
    }
}

/// The last value each receiver got, for sample-and-hold on loss (lockstep).
#[derive(Debug, Default, Clone)]
pub struct HoldLast<K: Ord, V: Clone> {
    last: std::collections::BTreeMap<K, V>,
}

impl<K: Ord, V: Clone> HoldLast<K, V> {
    pub fn new() -> Self {
        HoldLast { last: Default::default() }
    }

    /// `fresh` when delivered (remembered), else the last delivered value; a receiver that never
    /// got one gets `fresh` (in lockstep every step must complete: there is nothing to hold).
    pub fn pass(&mut self, key: K, fresh: V, lost: bool) -> Option<V> {
        if lost && self.last.contains_key(&key) {
            self.last.get(&key).cloned()
        } else {
            self.last.insert(key, fresh.clone());
            Some(fresh)
        }
    }
}

/// Commands that take effect at a given time, per agent: a dead time between the instant a
/// command would have acted and the instant it does (the previous command acts until then).
#[derive(Debug, Default, Clone)]
pub struct ActuationDelay {
    /// (effective time, agent, command answering `stamp`, stamp), in order of effective time
    pending: VecDeque<(f64, AgentId, Vector3<f64>, f64)>,
}

impl ActuationDelay {
    pub fn new() -> Self {
        ActuationDelay { pending: VecDeque::new() }
    }

    /// A command for `id` (answering sensor stamp `stamp`) that acts from time `at` on.
    pub fn push(&mut self, at: f64, id: AgentId, u: Vector3<f64>, stamp: f64) {
        let pos = self.pending.iter().position(|p| p.0 > at).unwrap_or(self.pending.len());
        self.pending.insert(pos, (at, id, u, stamp));
    }

    pub fn len(&self) -> usize {
        self.pending.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    /// The commands due at or before `t` (in order): (agent, command, stamp).
    pub fn due(&mut self, t: f64) -> Vec<(AgentId, Vector3<f64>, f64)> {
        let mut out = Vec::new();
        while self.pending.front().is_some_and(|p| p.0 <= t + 1e-12) {
            let (_, id, u, s) = self.pending.pop_front().expect("non-empty");
            out.push((id, u, s));
        }
        out
    }

    /// The next effective time strictly after `t`, if before `until`.
    pub fn next_between(&self, t: f64, until: f64) -> Option<f64> {
        self.pending.iter().map(|p| p.0).find(|&a| a > t + 1e-12 && a < until - 1e-12)
    }
}

impl crate::World {
    /// Integrate over `dt` applying the delayed commands at their effective times (each applied
    /// through `apply`, e.g. [`crate::World::set_command`] after saturation): piecewise constant
    /// commands, exact for the single integrator.
    pub fn integrate_with_delay(
        &mut self,
        dt: f64,
        delay: &mut ActuationDelay,
        mut apply: impl FnMut(&mut crate::World, AgentId, Vector3<f64>, f64),
    ) {
        let end = self.t + dt;
        loop {
            for (id, u, s) in delay.due(self.t) {
                apply(self, id, u, s);
            }
            match delay.next_between(self.t, end) {
                Some(next) => {
                    let piece = next - self.t;
                    self.integrate(piece);
                    self.t = next;
                }
                None => {
                    let piece = end - self.t;
                    if piece > 0.0 {
                        self.integrate(piece);
                    }
                    self.t = end;
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_by_default_and_validated() {
        let p = Imperfections::default();
        assert!(p.is_perfect());
        assert!(p.validate().is_ok());
        let mut m = Imperfect::new(p);
        let g = Vector3::new(1.0, -2.0, 3.0);
        assert_eq!(m.measure(&g), g, "no noise by default");
        assert!(!(0..1000).any(|_| m.lost()), "no loss by default");
        assert_eq!(m.saturate(&Vector3::new(1e6, 1e6, 1e6)), Vector3::new(1e6, 1e6, 1e6));
        let e = Imperfections { loss: 1.5, ..p }.validate().unwrap_err();
        assert_eq!(e.name, "loss");
        assert!(e.to_string().contains("loss") && e.to_string().contains("1.5"), "{e}");
        assert_eq!(Imperfections { latency: -1.0, ..p }.validate().unwrap_err().name, "latency");
        assert_eq!(Imperfections { max_speed: 0.0, ..p }.validate().unwrap_err().name, "max_speed");
        assert_eq!(Imperfections { noise_yaw: f64::NAN, ..p }.validate().unwrap_err().name, "noise_yaw");
        assert!(p.to_json()["max_speed"].is_null());
    }

    /// Sample mean and standard deviation of the noise match σ (independent computation: the
    /// moments of 20 000 draws, tolerance ~4 standard errors).
    #[test]
    fn noise_has_the_requested_sigma_and_is_reproducible() {
        let p = Imperfections { noise_position: 0.01, noise_yaw: 0.5f64.to_radians(), seed: 42, ..Default::default() };
        let mut a = Imperfect::new(p);
        let mut b = Imperfect::new(p);
        let n = 20_000;
        let (mut sx, mut sxx, mut sy, mut syy) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let m = a.measure(&Vector3::new(5.0, 0.0, 0.0));
            assert_eq!(m, b.measure(&Vector3::new(5.0, 0.0, 0.0)), "same seed, same draws");
            let dx = m[0] - 5.0;
            sx += dx;
            sxx += dx * dx;
            sy += m[2];
            syy += m[2] * m[2];
        }
        let nf = n as f64;
        let (mx, my) = (sx / nf, sy / nf);
        let sdx = (sxx / nf - mx * mx).sqrt();
        let sdy = (syy / nf - my * my).sqrt();
        assert!(mx.abs() < 4.0 * 0.01 / nf.sqrt(), "mean {mx}");
        assert!((sdx / 0.01 - 1.0).abs() < 0.03, "sd {sdx}");
        assert!((sdy / p.noise_yaw - 1.0).abs() < 0.03, "yaw sd {sdy}");
        let mut c = Imperfect::new(Imperfections { seed: 43, ..p });
        assert_ne!(
            c.measure(&Vector3::zeros()),
            Imperfect::new(p).measure(&Vector3::zeros()),
            "another seed, other draws"
        );
    }

    #[test]
    fn noisy_yaw_is_rewrapped() {
        let mut m = Imperfect::new(Imperfections { noise_yaw: 0.3, seed: 3, ..Default::default() });
        for _ in 0..1000 {
            let y = m.measure(&Vector3::new(0.0, 0.0, std::f64::consts::PI - 1e-3))[2];
            assert!(y > -std::f64::consts::PI && y <= std::f64::consts::PI, "{y}");
        }
    }

    /// The loss rate is the requested probability (binomial, 4 standard deviations).
    #[test]
    fn loss_rate() {
        let mut m = Imperfect::new(Imperfections { loss: 0.1, seed: 9, ..Default::default() });
        let n = 50_000u64;
        let lost = (0..n).filter(|_| m.lost()).count() as f64;
        let sd = (n as f64 * 0.1 * 0.9).sqrt();
        assert!((lost - 0.1 * n as f64).abs() < 4.0 * sd, "lost {lost} of {n}");
        assert_eq!(m.counters.lost + m.counters.delivered, n);
        let mut h: HoldLast<(u32, u32), f64> = HoldLast::new();
        assert_eq!(h.pass((3, 2), 1.0, true), Some(1.0), "nothing to hold yet: the fresh value");
        assert_eq!(h.pass((3, 2), 2.0, false), Some(2.0));
        assert_eq!(h.pass((3, 2), 3.0, true), Some(2.0), "lost: the last delivered value");
        assert_eq!(h.pass((3, 2), 4.0, true), Some(2.0), "still the last delivered");
        assert_eq!(h.pass((3, 4), 5.0, true), Some(5.0), "per receiver");
    }

    #[test]
    fn saturation_keeps_direction() {
        let p = Imperfections { max_speed: 1.0, max_turn_rate: 0.5, ..Default::default() };
        let s = p.saturate(&Vector3::new(3.0, 4.0, -2.0));
        assert!((s - Vector3::new(0.6, 0.8, -0.5)).norm() < 1e-15, "{s}");
        assert_eq!(p.saturate(&Vector3::new(0.3, 0.4, 0.1)), Vector3::new(0.3, 0.4, 0.1));
    }

    #[test]
    fn sensors_drop_or_hold() {
        let rel = |k: u32, x: f64| crate::RelativeOut {
            observer: k,
            target: 1,
            pose: Vector3::new(x, 0.0, 0.0),
            velocity: Vector3::zeros(),
        };
        let p = Imperfections { loss: 1.0, ..Default::default() };
        // realtime: everything lost is not published
        let mut s = Sensors::new(p, false);
        assert!(s.relatives(vec![rel(3, 1.0), rel(4, 2.0)]).is_empty());
        assert_eq!(s.model.counters.lost, 2);
        // lockstep: the last delivered sample is given again
        let mut s = Sensors::new(Imperfections { loss: 0.0, ..Default::default() }, true);
        assert_eq!(s.relatives(vec![rel(3, 1.0)]).len(), 1);
        s.model.p.loss = 1.0;
        let held = s.relatives(vec![rel(3, 5.0), rel(4, 2.0)]);
        assert_eq!(held.len(), 2, "agent 4 never got a sample: it gets this one");
        assert_eq!(held[0].pose[0], 1.0, "the held sample, not the new truth");
        assert_eq!(held[1].pose[0], 2.0);
        // no imperfections: exactly the truth
        let mut s = Sensors::new(Imperfections::default(), true);
        let g = vec![crate::GpsOut { agent: 1, pose: Vector3::new(1.0, 2.0, 0.5) }];
        assert_eq!(s.gps(g.clone()), g);
    }

    /// A dead time L: over one tick h the agent moves L with the old command and h − L with the
    /// new one (closed form), also when L spans several ticks.
    #[test]
    fn actuation_delay_is_a_dead_time() {
        use formation_core::config::FormationFile;
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
        let file = FormationFile::load(&path).unwrap();
        let design = formation_core::Design::new(&file).unwrap();
        let sensing = file.formation.sensing.iter().map(|(&k, v)| (k, [v[0], v[1]])).collect();
        let g0 = vec![Vector3::zeros(); design.ids.len()];
        let mut w = crate::World::new(&design, sensing, g0);
        let h = 0.01;
        for (latency, ticks) in [(0.004, 1), (0.025, 4)] {
            w.t = 0.0;
            for id in design.ids.clone() {
                w.set_command(id, 0.0, Vector3::zeros()).unwrap();
            }
            let start = w.state(3).unwrap();
            let mut d = ActuationDelay::new();
            for k in 0..ticks {
                let t = k as f64 * h;
                // command of tick k: (k + 1, 0, 0)
                d.push(t + latency, 3, Vector3::new((k + 1) as f64, 0.0, 0.0), t);
                w.integrate_with_delay(h, &mut d, |w, id, u, s| w.set_command(id, s, u).unwrap());
            }
            // closed form: command c_k = k + 1 acts on [k h + L, (k + 1) h + L) ∩ [0, ticks h)
            let end = ticks as f64 * h;
            let want: f64 = (0..ticks)
                .map(|k| {
                    let a = (k as f64 * h + latency).min(end);
                    let b = ((k + 1) as f64 * h + latency).min(end);
                    (k + 1) as f64 * (b - a)
                })
                .sum();
            let got = w.state(3).unwrap()[0] - start[0];
            assert!((got - want).abs() < 1e-12, "latency {latency}: moved {got}, closed form {want}");
            assert!((w.t - end).abs() < 1e-12);
        }
    }
}
