//! The report of [`super::check`]: every condition, its offending items, the spectra.

use super::*;

/// One offending item of an assumption: agents (a pair, a DEP...), θ-frame coordinate, value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Offending {
    pub agents: Vec<AgentId>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coord: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    pub note: String,
}

/// Outcome of one named condition.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct AssumptionReport {
    pub ok: bool,
    pub offending: Vec<Offending>,
}

/// A DEP in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DepReport {
    pub entries: [AgentId; 2],
    pub inner: Vec<AgentId>,
}

/// Spectrum of D·M̂_ff^{h,q} for one DEP h and coordinate q.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DepSpectrum {
    pub dep: usize,
    pub coord: String,
    /// How D was found: "closed_form_l1", "closed_form_l2", "closed_form_l2+improved", "fisher_fuller", "fisher_fuller_fallback".
    pub method: String,
    /// Eigenvalues [re, im] of D·M̂_ff^{h,q} before scaling.
    pub eigenvalues_unscaled: Vec<[f64; 2]>,
    /// The scale applied to D (slowest continuous rate ≈ k_f, sampled law stable).
    pub scale: f64,
    /// Eigenvalues [re, im] of the final D·M̂_ff^{h,q}.
    pub eigenvalues: Vec<[f64; 2]>,
    /// Spectral radius of I − h·D·M̂_ff^{h,q}, h = 1 / control_rate.
    pub sampled_spectral_radius: f64,
}

/// The result of [`check`]: serialisable, every failure named.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct CheckReport {
    pub n: usize,
    pub leaders: Vec<AgentId>,
    /// The θ used (chosen when `theta: auto`).
    pub theta: f64,
    pub theta_auto: bool,
    /// `formation.spares`: not in this design (they join later, issue 19).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub spares: Vec<AgentId>,
    pub admissible: bool,
    pub deps: Vec<DepReport>,
    /// rank M (dense SVD for n < DENSE_LIMIT, else from the per-DEP determinants).
    pub rank_m: Option<usize>,
    pub rank_method: String,
    pub assumptions: BTreeMap<String, AssumptionReport>,
    /// Diagonal of D, 3 per follower in agent-id order (θ-frame coordinates).
    pub d: Vec<f64>,
    pub d_spectra: Vec<DepSpectrum>,
    /// 3n × 3n M (n ≤ 200), agents in id order, coordinates (x, y, φ).
    pub laplacian: Option<Vec<Vec<f64>>>,
    pub failures: Vec<String>,
}

impl CheckReport {
    /// A human-readable summary.
    pub fn to_human(&self) -> String {
        let mut s = String::new();
        s += &format!(
            "{} agents, leaders {:?}, theta = {:.6} rad{}\n",
            self.n,
            self.leaders,
            self.theta,
            if self.theta_auto { " (auto)" } else { "" }
        );
        if !self.spares.is_empty() {
            s += &format!("spares {:?}: not in this design (`formation redesign --join`)\n", self.spares);
        }
        for (h, d) in self.deps.iter().enumerate() {
            s += &format!("DEP {}: entries {:?}, inner {:?}\n", h + 1, d.entries, d.inner);
        }
        if let Some(r) = self.rank_m {
            s += &format!("rank M = {r} (3n-6 = {}, {})\n", (3 * self.n).saturating_sub(6), self.rank_method);
        }
        for (name, a) in &self.assumptions {
            s += &format!("  [{}] {name}\n", if a.ok { "ok" } else { "FAIL" });
        }
        for sp in &self.d_spectra {
            let eig: Vec<String> = sp.eigenvalues.iter().map(fmt_c).collect();
            s += &format!(
                "  D DEP {} {} ({}): eig(D M_ff) = [{}], rho(I - hDM) = {:.4}\n",
                sp.dep + 1,
                sp.coord,
                sp.method,
                eig.join(", "),
                sp.sampled_spectral_radius
            );
        }
        for f in &self.failures {
            s += &format!("FAILURE: {f}\n");
        }
        s += if self.admissible { "admissible\n" } else { "NOT admissible\n" };
        s
    }
}

pub(super) fn fmt_c(e: &[f64; 2]) -> String {
    if e[1].abs() < 1e-12 {
        format!("{:.4}", e[0])
    } else {
        format!("{:.4}{:+.4}i", e[0], e[1])
    }
}
