//! Design cost (check + D + every agent's parameters) on generated chains of DEPs:
//! leaders 1, 2; DEP h has ℓ = 2 or 3 inner agents (alternating 2, 3, 2, 3, ...) and enters on the
//! previous DEP's last two inner agents (the first on the leaders). Nominal poses are generic
//! (deterministic pseudo-random), so all Assumptions hold with probability one; the generator
//! checks that the design is admissible before timing.
//!
//! Second group `design_graph`: `formation design` (sensing graph, then the full check) on the
//! generated random shapes of `formation generate N --seed 1` (also grid and ring, untimed by
//! criterion), with the longest edge against its lower bound.
//!
//! `cargo bench -p formation_core --bench design` — prints criterion's estimates and, per n, one
//! line with the time per agent, so non-linear growth is visible.

use std::collections::BTreeMap;
use std::time::Instant;

use criterion::{criterion_group, BenchmarkId, Criterion};
use formation_core::config::{AgentId, AgentSpec, FormationFile, FormationSpec, Gains, LawKind, Real, ThetaSpec};
use formation_core::design::Design;

/// SplitMix64: a tiny deterministic generator for the nominal poses.
struct Mix(u64);
impl Mix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A chain of DEPs with about `n` agents (exactly n when possible).
pub fn chain(n: usize, seed: u64) -> FormationFile {
    let mut rng = Mix(seed);
    let mut sensing: BTreeMap<AgentId, Vec<AgentId>> = BTreeMap::new();
    let mut entries: (AgentId, AgentId) = (1, 2);
    let mut next: AgentId = 3;
    let mut h = 0usize;
    while (next as usize) <= n {
        let left = n + 1 - next as usize;
        let l = if left <= 3 {
            left
        } else if h.is_multiple_of(2) {
            2
        } else {
            3
        };
        let inner: Vec<AgentId> = (next..next + l as AgentId).collect();
        for (r, &a) in inner.iter().enumerate() {
            let left_n = if r == 0 { entries.0 } else { inner[r - 1] };
            let right_n = if r + 1 == l { entries.1 } else { inner[r + 1] };
            sensing.insert(a, vec![left_n, right_n]);
        }
        entries = if l >= 2 { (inner[l - 2], inner[l - 1]) } else { (entries.1, inner[0]) };
        next += l as AgentId;
        h += 1;
    }
    // Generic but well-conditioned poses: x and y increase along the chain with a small jitter
    // (θ = 0: consecutive agents differ by ≥ 0.8 in x and ≥ 0.25 in y, further ones by more),
    // and the yaw pattern repeats every 7 agents (agents that share a constraint are < 7 apart,
    // so their yaw differences are ≥ 0.3).
    let agents = (1..next)
        .map(|id| {
            let k = id as f64;
            AgentSpec {
                id,
                x: Real(1.0 * k + 0.2 * rng.next()),
                y: Real(0.8 * k + 0.2 * rng.next() + if id % 2 == 0 { 0.35 } else { 0.0 }),
                phi: Real(0.4 * ((id % 7) as f64 - 3.0) + 0.05 * rng.next()),
                gps: false,
            }
        })
        .collect();
    FormationFile {
        formation: FormationSpec {
            agents,
            leaders: vec![1, 2],
            sensing,
            deps: None,
            theta: ThetaSpec::Value(0.0),
            gains: Gains::default(),
            law: LawKind::Tracking,
            control_rate: 100.0,
            spares: vec![],
        },
        scenario: None,
        platform: Default::default(),
    }
}

/// The measured work: design (with all checks and D) and every agent's parameters.
fn design_all(file: &FormationFile) -> usize {
    let d = Design::new(file).expect("generated chain is admissible");
    let mut count = 0;
    for &k in &d.ids {
        let p = d.agent_params(k).expect("params");
        count += p.to_ros_params_yaml().len();
    }
    count
}

fn find_admissible(n: usize) -> FormationFile {
    for seed in 1..4u64 {
        let f = chain(n, seed);
        f.validate().expect("valid chain");
        match Design::new(&f) {
            Ok(_) => return f,
            Err(e) => {
                let e = e.to_string();
                eprintln!("n = {n}, seed {seed}: not admissible: {}", &e[..e.len().min(500)]);
            }
        }
    }
    let f = chain(n, 1);
    let e = Design::new(&f).err().map(|e| e.to_string()).unwrap_or_default();
    panic!("no admissible chain for n = {n}: {}", &e[..e.len().min(2000)]);
}

fn bench(c: &mut Criterion) {
    let sizes: Vec<usize> = std::env::var("DESIGN_BENCH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![100, 1_000, 10_000, 100_000]);
    let mut group = c.benchmark_group("design");
    let mut lines = Vec::new();
    for &n in &sizes {
        let file = find_admissible(n);
        let t0 = Instant::now();
        let bytes = design_all(&file);
        let once = t0.elapsed().as_secs_f64();
        lines.push(format!(
            "n = {n:>6}: one run {:>10.3} ms, {:>8.3} µs per agent ({} bytes of params)",
            once * 1e3,
            once * 1e6 / n as f64,
            bytes
        ));
        eprintln!("{}", lines.last().unwrap());
        group.sample_size(if n >= 10_000 { 10 } else { 20 });
        if n >= 10_000 {
            group.measurement_time(std::time::Duration::from_secs((once * 12.0).ceil().max(3.0) as u64));
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &file, |b, f| b.iter(|| design_all(f)));
    }
    group.finish();
    eprintln!("\nsingle-run times (first, un-warmed):");
    for l in &lines {
        eprintln!("  {l}");
    }
}

/// `formation design` (sensing graph + full check) on generated random shapes
/// (`formation generate N --seed 1`), sizes from DESIGN_GRAPH_SIZES (default 100, 1000, 10000).
fn bench_graph(c: &mut Criterion) {
    use formation_core::sensing_design::design_graph;
    use formation_core::shapes::{generate_shape, ShapeKind};
    let sizes: Vec<usize> = std::env::var("DESIGN_GRAPH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![100, 1_000, 10_000]);
    let mut group = c.benchmark_group("design_graph");
    let mut lines = Vec::new();
    for &n in &sizes {
        for kind in [ShapeKind::Random, ShapeKind::Grid, ShapeKind::Ring] {
            let shape = generate_shape(n, 1, kind).expect("shape");
            let t0 = Instant::now();
            let d = design_graph(&shape).expect("designed");
            let once = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let _ = formation_core::design::check(&d.file);
            let check_once = t1.elapsed().as_secs_f64();
            lines.push(format!(
                "n = {n:>6} {kind:?}: one run {:>9.1} ms (of which the final check {:>7.1} ms); longest edge {:.4} / lower bound {:.4} = {:.3}; {} constructions",
                once * 1e3,
                check_once * 1e3,
                d.stats.longest_edge,
                d.stats.lower_bound_longest,
                d.stats.longest_edge / d.stats.lower_bound_longest,
                d.stats.constructions
            ));
            eprintln!("{}", lines.last().unwrap());
            if kind == ShapeKind::Random {
                group.sample_size(10);
                if n >= 10_000 {
                    group.measurement_time(std::time::Duration::from_secs((once * 12.0).ceil().max(3.0) as u64));
                }
                group.bench_with_input(BenchmarkId::from_parameter(n), &shape, |b, s| {
                    b.iter(|| design_graph(s).expect("designed").stats.deps)
                });
            }
        }
    }
    group.finish();
    eprintln!("\nformation design, single-run times (first, un-warmed):");
    for l in &lines {
        eprintln!("  {l}");
    }
}

criterion_group!(benches, bench, bench_graph);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
}
