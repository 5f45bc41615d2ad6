//! Platform models (crate::platform, Section "Extension to Complex Dynamics") against closed
//! forms: the diff-drive formation point is a single integrator in continuous time, the exact
//! arc against a fine RK4, the omni body twist round-trips, saturation keeps the direction of
//! u, bad settings name agent, field and value; and the paper's example on diff-drive bases.

use std::f64::consts::PI;

use formation_core::config::{FormationFile, InitialSpec, LawKind, RandomInitial};
use formation_core::design::Design;
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::platform::*;
use formation_core::sim::{SimMode, Simulator};
use formation_core::summary::summarize;
use nalgebra::{Matrix2, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn paper_text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml")).unwrap()
}

fn paper_with(first_line: &str) -> Result<FormationFile, String> {
    FormationFile::from_yaml(&format!("{first_line}\n{}", paper_text()), "paper+platform").map_err(|e| e.to_string())
}

fn dd(offset: f64) -> Platform {
    Platform { offset, ..Platform::of_kind(PlatformKind::DiffDrivePayload) }
}

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(18)
}

fn random_state(r: &mut ChaCha8Rng) -> PlatformState {
    PlatformState {
        x: r.gen_range(-5.0..5.0),
        y: r.gen_range(-5.0..5.0),
        psi: r.gen_range(-PI..PI),
        phi: r.gen_range(-PI..PI),
    }
}

fn random_u(r: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(r.gen_range(-2.0..2.0), r.gen_range(-2.0..2.0), r.gen_range(-2.0..2.0))
}

fn add(x: &PlatformState, k: &PlatformState, c: f64) -> PlatformState {
    PlatformState { x: x.x + c * k.x, y: x.y + c * k.y, psi: x.psi + c * k.psi, phi: x.phi + c * k.phi }
}

/// Classical RK4 of ẋ = f(t, x) over [0, t_end] in `n` steps.
fn rk4(x0: PlatformState, t_end: f64, n: usize, f: &dyn Fn(f64, &PlatformState) -> PlatformState) -> PlatformState {
    let h = t_end / n as f64;
    let mut x = x0;
    for k in 0..n {
        let t = k as f64 * h;
        let k1 = f(t, &x);
        let k2 = f(t + h / 2.0, &add(&x, &k1, h / 2.0));
        let k3 = f(t + h / 2.0, &add(&x, &k2, h / 2.0));
        let k4 = f(t + h, &add(&x, &k3, h));
        let s = add(&add(&add(&k1, &k2, 2.0), &k3, 2.0), &k4, 1.0);
        x = add(&x, &s, h / 6.0);
    }
    x
}

fn dist(a: &PlatformState, b: &PlatformState) -> f64 {
    (a.x - b.x).abs().max((a.y - b.y).abs()).max((a.psi - b.psi).abs()).max((a.phi - b.phi).abs())
}

#[test]
fn diff_drive_point_is_a_single_integrator_in_continuous_time() {
    // eq. P-dd: under the near-identity map, d/dt p = (u_x, u_y) and φ̇ = ω exactly. Checked on
    // the exact flow of the held command: the one-sided difference quotient tends to u as O(dt),
    // the central one as O(dt²).
    let mut r = rng();
    for case in 0..200 {
        let p = dd([0.2, 0.05, 1.0][case % 3]);
        let x = random_state(&mut r);
        let u = random_u(&mut r);
        let c = to_command(&p, x.psi, &u);
        assert_eq!(c.linear_y, 0.0, "a unicycle has no sideways command");
        // the analytic rate of the point: ṗ = (ẋ_b − d sin ψ ψ̇, ẏ_b + d cos ψ ψ̇)
        let rate = state_rate(&p, &x, &c);
        let (s, co) = x.psi.sin_cos();
        let pdot = Vector3::new(rate.x - p.offset * s * rate.psi, rate.y + p.offset * co * rate.psi, rate.phi);
        assert!((pdot - u).norm() < 1e-13 * (1.0 + u.norm() / p.offset), "case {case}: {pdot} vs {u}");
        assert!((from_command(&p, x.psi, &c) - u).norm() < 1e-13 * (1.0 + u.norm() / p.offset));
        let g0 = formation_state(&p, &x);
        let mut last_one = f64::INFINITY;
        for dt in [1e-2, 1e-3, 1e-4] {
            let fwd = formation_state(&p, &integrate(&p, &x, &c, dt));
            let back = formation_state(&p, &integrate(&p, &x, &c, -dt));
            let one = ((fwd - g0) / dt - u).norm();
            let central = ((fwd - back) / (2.0 * dt) - u).norm();
            let scale = (u.norm() / p.offset).powi(2) + 1.0;
            assert!(one <= 2.0 * scale * dt, "case {case} dt {dt}: one-sided {one:e}");
            assert!(central <= 2.0 * scale * scale * dt * dt + 1e-9, "case {case} dt {dt}: central {central:e}");
            assert!(one <= last_one, "case {case}: not converging as dt -> 0");
            last_one = one;
        }
    }
}

#[test]
fn diff_drive_closed_loop_rk4_matches_the_single_integrator_solution() {
    // Continuous closed loop ġ = u = −k (g − g*(t)) + ġ*(t), g*(t) = a + b t, through the
    // unicycle + payload joint (fine RK4 of the platform state): the formation state follows the
    // single integrator's closed form g(t) = g*(t) + e^{−kt} (g(0) − g*(0)).
    let mut r = rng();
    for case in 0..10 {
        let p = dd([0.2, 0.5][case % 2]);
        let k = 1.5;
        let a = Vector3::new(r.gen_range(-3.0..3.0), r.gen_range(-3.0..3.0), r.gen_range(-1.0..1.0));
        let b = Vector3::new(r.gen_range(-0.5..0.5), r.gen_range(-0.5..0.5), r.gen_range(-0.5..0.5));
        let x0 = random_state(&mut r);
        let g0 = formation_state(&p, &x0);
        let f = |t: f64, x: &PlatformState| {
            let g = formation_state(&p, x);
            let u = -k * (g - (a + b * t)) + b;
            state_rate(&p, x, &to_command(&p, x.psi, &u))
        };
        let t_end = 4.0;
        let x = rk4(x0, t_end, 40_000, &f);
        let got = formation_state(&p, &x);
        let want = a + b * t_end + (-k * t_end).exp() * (g0 - a);
        assert!((got - want).norm() < 1e-9, "case {case}: {got} vs {want} ({:e})", (got - want).norm());
    }
}

#[test]
fn exact_arc_matches_a_fine_rk4_of_the_held_command() {
    let mut r = rng();
    let omni = Platform::of_kind(PlatformKind::Omni);
    for case in 0..60 {
        let x = random_state(&mut r);
        let h = [0.01, 0.1, 1.0][case % 3];
        // yaw rates: generic, tiny (the sinc series), exactly zero, large
        let w = [r.gen_range(-3.0..3.0), 1e-9, 0.0, 40.0][case % 4];
        for p in [dd(0.2), omni] {
            let c = BaseCommand {
                linear_x: r.gen_range(-2.0..2.0),
                linear_y: if p.kind == PlatformKind::Omni { r.gen_range(-2.0..2.0) } else { 0.0 },
                angular_z: w,
                payload_rate: if p.kind == PlatformKind::Omni { 0.0 } else { r.gen_range(-2.0..2.0) },
            };
            let x = if p.kind == PlatformKind::Omni { PlatformState { phi: x.psi, ..x } } else { x };
            let exact = integrate(&p, &x, &c, h);
            let fine = rk4(x, h, 20_000, &|_, s| state_rate(&p, s, &c));
            // RK4's own rounding over 20 000 steps grows with the size of the angles
            let scale = 1.0 + exact.psi.abs().max(exact.phi.abs());
            assert!(dist(&exact, &fine) < 1e-11 * scale, "case {case} {:?} w {w} h {h}: {exact:?} vs {fine:?}", p.kind);
        }
    }
    // the ω → 0 limit is continuous (no 0/0): a straight line of length v h
    let p = dd(0.2);
    let x = PlatformState { x: 1.0, y: 2.0, psi: 0.3, phi: -1.0 };
    let c = BaseCommand { linear_x: 1.5, angular_z: 0.0, ..Default::default() };
    let s = integrate(&p, &x, &c, 2.0);
    assert!((s.x - (1.0 + 3.0 * 0.3f64.cos())).abs() < 1e-15 && (s.y - (2.0 + 3.0 * 0.3f64.sin())).abs() < 1e-15);
    for w in [1e-300, 1e-12, 1e-8, 1e-5, 1e-4, 1.0001e-4, 1e-3] {
        for w in [w, -w] {
            // off the straight line by the arc's sagitta-like offset v h sin(Δ/2) ≤ v h² |ω| / 2
            let a = integrate(&p, &x, &BaseCommand { angular_z: w, ..c }, 2.0);
            let off = (a.x - s.x).hypot(a.y - s.y);
            assert!(a.x.is_finite() && off <= 0.5 * 1.5 * 4.0 * w.abs() * (1.0 + 1e-6) + 1e-15, "w {w}: {off:e}");
        }
    }
}

#[test]
fn omni_body_twist_round_trips() {
    let mut r = rng();
    let p = Platform::of_kind(PlatformKind::Omni);
    for _ in 0..500 {
        let phi = r.gen_range(-10.0..10.0);
        let u = random_u(&mut r);
        let c = to_command(&p, phi, &u);
        // body twist = R(φ)ᵀ u_xy, ω_z = ω
        let (s, co) = f64::sin_cos(phi);
        let body = Matrix2::new(co, -s, s, co).transpose() * Vector2::new(u.x, u.y);
        assert!((c.linear_x - body.x).abs() < 1e-15 * (1.0 + u.norm()) && (c.linear_y - body.y).abs() < 1e-14);
        assert_eq!((c.angular_z, c.payload_rate), (u.z, 0.0));
        assert!((from_command(&p, phi, &c) - u).norm() < 1e-14 * (1.0 + u.norm()));
        let back = to_command(&p, phi, &from_command(&p, phi, &c));
        assert!((back.linear_x - c.linear_x).abs() < 1e-14 && (back.linear_y - c.linear_y).abs() < 1e-14);
        // state ↔ formation state
        let g = Vector3::new(r.gen_range(-5.0..5.0), r.gen_range(-5.0..5.0), phi);
        let x = platform_state(&p, &g, 123.0);
        assert_eq!((x.psi, x.phi), (phi, phi), "omni: ψ = φ whatever heading is given");
        assert_eq!(formation_state(&p, &x), g);
    }
    // the diff drive's inverse: the base behind the point
    let p = dd(0.3);
    let g = Vector3::new(1.0, -2.0, 0.7);
    let x = platform_state(&p, &g, 2.0);
    assert!((formation_state(&p, &x) - g).norm() < 1e-15);
    assert!(((x.x - g.x).hypot(x.y - g.y) - 0.3).abs() < 1e-15);
    // the single integrator's command is u itself
    let si = Platform::default();
    let u = Vector3::new(0.1, -0.2, 0.3);
    let c = to_command(&si, 5.0, &u);
    assert_eq!((c.linear_x, c.linear_y, c.angular_z), (u.x, u.y, u.z));
}

#[test]
fn saturation_keeps_the_direction_of_u() {
    let mut r = rng();
    for case in 0..3000 {
        let kind = PlatformKind::ALL[case % 3];
        let limit = |r: &mut ChaCha8Rng| if r.gen_bool(0.7) { Some(r.gen_range(0.05..2.0)) } else { None };
        let p = Platform {
            kind,
            offset: 0.2,
            v_max: limit(&mut r),
            omega_max: limit(&mut r),
            payload_rate_max: limit(&mut r),
            ..Default::default()
        };
        let x = random_state(&mut r);
        let x = if kind == PlatformKind::DiffDrivePayload { x } else { PlatformState { psi: x.phi, ..x } };
        let u = random_u(&mut r) * r.gen_range(0.01..10.0);
        let c = command(&p, &x, &u);
        assert!(c.scale > 0.0 && c.scale <= 1.0);
        // u_applied = c·u: same direction (parallel, same sense)
        assert!((c.u_applied - u * c.scale).norm() <= 1e-15 * u.norm());
        assert!(c.u_applied.cross(&u).norm() <= 1e-12 * u.norm_squared(), "case {case}");
        assert!(c.u_applied.dot(&u) > 0.0);
        // what the base receives realises u_applied
        assert!((from_command(&p, x.psi, &c.command) - c.u_applied).norm() < 1e-12 * (1.0 + u.norm() / 0.2));
        // within every limit; on one of them when saturated
        let speed = match kind {
            PlatformKind::DiffDrivePayload => c.command.linear_x.abs(),
            _ => c.command.linear_x.hypot(c.command.linear_y),
        };
        let payload = c.command.payload_rate.abs();
        let tight = |v: f64, l: Option<f64>| l.is_some_and(|l| (v - l).abs() <= 1e-12 * l);
        let within = |v: f64, l: Option<f64>| l.is_none_or(|l| v <= l * (1.0 + 1e-12));
        assert!(within(speed, p.v_max) && within(c.command.angular_z.abs(), p.omega_max), "case {case}: {c:?} {p:?}");
        if kind == PlatformKind::DiffDrivePayload {
            assert!(within(payload, p.payload_rate_max), "case {case}");
        }
        let on_a_limit = tight(speed, p.v_max)
            || tight(c.command.angular_z.abs(), p.omega_max)
            || (kind == PlatformKind::DiffDrivePayload && tight(payload, p.payload_rate_max));
        assert_eq!(c.saturated, c.scale < 1.0);
        if c.saturated {
            assert!(on_a_limit, "case {case}: saturated but on no limit: {c:?}");
        } else {
            assert_eq!(c.command, to_command(&p, x.psi, &u), "unsaturated commands are untouched");
            assert_eq!(c.u_applied, u);
        }
    }
}

#[test]
fn the_one_line_and_the_mapping_forms() {
    let f = paper_with("platform: diff_drive_payload").expect("one line makes a complete, valid file");
    let ids = f.agent_ids();
    let ps = f.platform.resolve(&ids).unwrap();
    assert!(ps.iter().all(|p| *p == Platform::of_kind(PlatformKind::DiffDrivePayload)));
    assert_eq!(ps[0].offset, DEFAULT_OFFSET);
    assert_eq!((ps[0].v_max, ps[0].omega_max, ps[0].payload_rate_max), (None, None, None), "no limits unless set");
    let f = paper_with(
        "platform: { kind: diff_drive_payload, offset: 0.3, v_max: 1.0, agents: { 1: omni, 4: { offset: 0.25, omega_max: 2 } } }",
    )
    .unwrap();
    let p1 = f.platform.for_agent(1);
    let p4 = f.platform.for_agent(4);
    let p5 = f.platform.for_agent(5);
    assert_eq!((p1.kind, p1.offset, p1.v_max), (PlatformKind::Omni, 0.3, Some(1.0)), "overrides inherit");
    assert_eq!((p4.kind, p4.offset, p4.omega_max), (PlatformKind::DiffDrivePayload, 0.25, Some(2.0)));
    assert_eq!((p5.kind, p5.offset, p5.v_max, p5.omega_max), (PlatformKind::DiffDrivePayload, 0.3, Some(1.0), None));
    // written and read back equal
    let back = FormationFile::from_yaml(&f.to_yaml(&[]), "written").unwrap();
    assert_eq!(back, f);
    // block form, and the default writes nothing
    let f =
        paper_with("platform:\n  kind: omni\n  footprint_radius: 0.4\n  agents:\n    3: diff_drive_payload").unwrap();
    assert_eq!(f.platform.for_agent(3).kind, PlatformKind::DiffDrivePayload);
    assert_eq!(f.platform.footprint_radius(&ids), 0.4);
    let plain = paper_with("").unwrap();
    assert!(plain.platform.is_default() && !plain.to_yaml(&[]).contains("platform"));
}

#[test]
fn bad_platform_settings_name_agent_field_and_value() {
    for (line, want) in [
        ("platform: tank", vec!["platform", "kind", "`tank`", "every agent"]),
        ("platform: { kind: hovercraft }", vec!["platform", "kind", "`hovercraft`"]),
        ("platform: { agents: { 3: tank } }", vec!["platform.agents.3", "kind", "`tank`"]),
        ("platform: { agents: { 3: { kind: tank } } }", vec!["platform.agents.3", "kind", "`tank`"]),
        ("platform: { kind: diff_drive_payload, offset: -0.3 }", vec!["every agent", "offset", "-0.3"]),
        ("platform: { kind: diff_drive_payload, offset: .nan }", vec!["every agent", "offset", "NaN"]),
        ("platform: { kind: diff_drive_payload, offset: 0 }", vec!["every agent", "offset", "= 0"]),
        ("platform: { agents: { 3: { offset: .inf } } }", vec!["agent 3", "offset", "inf"]),
        ("platform: { agents: { 4: { v_max: -1 } } }", vec!["agent 4", "v_max", "-1"]),
        ("platform: { agents: { 5: { omega_max: .nan } } }", vec!["agent 5", "omega_max", "NaN"]),
        ("platform: { payload_rate_max: -2.5 }", vec!["every agent", "payload_rate_max", "-2.5"]),
        ("platform: { footprint_radius: -1 }", vec!["every agent", "footprint_radius", "-1"]),
        ("platform: { agents: { 12: omni } }", vec!["platform.agents.12", "agent 12", "not an agent"]),
        ("platform: { kind: omni, wheels: 3 }", vec!["platform", "unknown field `wheels`"]),
        ("platform: { offset: abc }", vec!["platform.offset", "abc"]),
    ] {
        let e = paper_with(line).expect_err(line);
        for w in want {
            assert!(e.contains(w), "{line}: `{w}` not in: {e}");
        }
    }
    // the typed error
    let spec = PlatformSpec {
        agents: [(7, PlatformFields { v_max: Some(f64::NAN), ..Default::default() })].into_iter().collect(),
        ..Default::default()
    };
    match spec.resolve(&[1, 7]) {
        Err(PlatformError::Invalid { agent: Some(7), field: "v_max", value, .. }) => assert!(value.is_nan()),
        other => panic!("{other:?}"),
    }
    assert!(matches!("tank".parse::<PlatformKind>(), Err(PlatformError::UnknownKind { .. })));
    // initial headings must be finite and of listed agents
    let e = FormationFile::from_yaml(
        &paper_text().replace("  duration: 45\n", "  duration: 45\n  initial_headings: { 3: .nan }\n"),
        "h",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("initial_headings agent 3") && e.contains("NaN"), "{e}");
}

#[test]
fn initial_headings_from_the_seed_leave_the_states_alone() {
    let f = paper_with("platform: diff_drive_payload").unwrap();
    let design = Design::new(&f).unwrap();
    let sc = f.scenario.clone().unwrap();
    let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
    let g0 = initial_states(&design, &sc, &man);
    assert_eq!(g0, initial_states(&Design::new(&paper_with("").unwrap()).unwrap(), &sc, &man));
    let (ps, x0) = initial_platforms(&f.platform, &design.ids, &g0, &sc).unwrap();
    let psi: Vec<f64> = x0.iter().map(|x| x.psi).collect();
    // stream 1 of the scenario's seed, one draw per agent in id order
    let InitialSpec::Random(RandomInitial { seed, .. }) = sc.initial else { panic!("random start") };
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(1);
    for (k, &p) in psi.iter().enumerate() {
        assert_eq!(p, PI * (2.0 * r.gen::<f64>() - 1.0), "agent {}", design.ids[k]);
        assert!((-PI..PI).contains(&p));
    }
    for ((p, x), g) in ps.iter().zip(&x0).zip(&g0) {
        assert!((formation_state(p, x) - g).norm() < 1e-14, "the formation point starts where it would");
    }
    // given headings win
    let mut sc2 = sc.clone();
    sc2.initial_headings.insert(3, formation_core::config::Real(0.5));
    let h = initial_headings(&design.ids, &g0, &sc2.initial, &sc2.initial_headings);
    assert_eq!(h[2], 0.5);
    assert_eq!(h[3], psi[3]);
}

/// The paper's example with `platforms` (None: the single integrator through `Simulator::run`).
fn paper_run(
    first_line: &str,
    mode: SimMode,
) -> (formation_core::sim::Trajectory, Option<formation_core::sim::PlatformRun>) {
    let f = paper_with(first_line).unwrap();
    let design = Design::new(&f).unwrap();
    let sc = f.scenario.clone().unwrap();
    let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
    let g0 = initial_states(&design, &sc, &man);
    let sim = Simulator::new(&design, LawKind::Tracking).unwrap();
    let plain = sim.run(&man, &g0, mode, 45.0).unwrap();
    if first_line.is_empty() {
        return (plain, None);
    }
    let (ps, x0) = initial_platforms(&f.platform, &design.ids, &g0, &sc).unwrap();
    let run = sim.run_platforms(&man, &ps, &x0, mode, 45.0).unwrap();
    (plain, Some(run))
}

#[test]
fn single_integrator_platforms_are_bit_for_bit_the_plain_run() {
    for mode in [SimMode::Sampled { rate: 100.0 }, SimMode::Sampled { rate: 20.0 }] {
        let (plain, run) = paper_run("platform: single_integrator", mode);
        let run = run.unwrap();
        assert_eq!(run.traj, plain, "{mode:?}");
        assert_eq!(run.saturated_ticks, 0);
    }
    let f = paper_with("").unwrap();
    let design = Design::new(&f).unwrap();
    let sc = f.scenario.clone().unwrap();
    let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
    let g0 = initial_states(&design, &sc, &man);
    let sim = Simulator::new(&design, LawKind::Tracking).unwrap();
    let (ps, x0) = initial_platforms(&f.platform, &design.ids, &g0, &sc).unwrap();
    let mode = SimMode::Continuous { step: 1e-3 };
    assert_eq!(sim.run_platforms(&man, &ps, &x0, mode, 3.0).unwrap().traj, sim.run(&man, &g0, mode, 3.0).unwrap());
}

#[test]
fn paper_example_on_diff_drive_bases_converges() {
    let window = (40.0, 45.0);
    let (plain, run) = paper_run("platform: diff_drive_payload", SimMode::Sampled { rate: 100.0 });
    let run = run.unwrap();
    let si = summarize(&plain.t, &plain.max_errors(), window).max_error_window;
    let ddr = summarize(&run.traj.t, &run.traj.max_errors(), window).max_error_window;
    eprintln!("paper example, 100 Hz, max error over [40, 45] s: single integrator {si:.4e}, diff_drive_payload (d = {DEFAULT_OFFSET} m) {ddr:.4e} (ratio {:.3})", ddr / si);
    // the single integrator is what it was (sim_paper.rs: below 2e-3 at 100 Hz)
    assert!(si > 0.0 && si < 2e-3, "{si:e}");
    assert!(ddr.is_finite() && ddr < 5e-2, "diff drive: {ddr:e}");
    assert_eq!(run.saturated_ticks, 0, "no limits, no saturation");
    // the base headings are not the payload yaws (the joint turns), and the bases stay d behind
    let last = run.states.last().unwrap();
    assert!(last.iter().any(|x| (x.psi - x.phi).abs() > 1e-3));
    for (x, g) in last.iter().zip(run.traj.g.last().unwrap()) {
        assert!(((g.x - x.x).hypot(g.y - x.y) - DEFAULT_OFFSET).abs() < 1e-12);
    }
    // slower rates: printed, not asserted (at 20 Hz a base turns by |u_⊥| h / d ≈ 1 rad per tick
    // on the fast parts of the maneuver: the sampled map is far from its continuous limit)
    for rate in [50.0, 20.0] {
        let (plain, run) = paper_run("platform: diff_drive_payload", SimMode::Sampled { rate });
        let run = run.unwrap();
        let si = summarize(&plain.t, &plain.max_errors(), window).max_error_window;
        let ddr = summarize(&run.traj.t, &run.traj.max_errors(), window).max_error_window;
        eprintln!("  {rate} Hz: single integrator {si:.4e}, diff_drive_payload {ddr:.4e}");
    }
    let (_, run) = paper_run("platform: omni", SimMode::Sampled { rate: 100.0 });
    let run = run.unwrap();
    let om = summarize(&run.traj.t, &run.traj.max_errors(), window).max_error_window;
    eprintln!("  100 Hz: omni {om:.4e}");
    assert!(om.is_finite() && om < 5e-2);
}

#[test]
fn limits_saturate_during_the_maneuver_and_the_run_stays_bounded() {
    let (plain, run) = paper_run(
        "platform: { kind: diff_drive_payload, v_max: 6.0, omega_max: 8.0 }",
        SimMode::Sampled { rate: 100.0 },
    );
    let run = run.unwrap();
    let e = run.traj.max_errors();
    let si = summarize(&plain.t, &plain.max_errors(), (40.0, 45.0)).max_error_window;
    let w = summarize(&run.traj.t, &e, (40.0, 45.0)).max_error_window;
    eprintln!(
        "limits v_max 6, omega_max 8: {} of {} ticks saturated (per agent {:?}); max error over [40, 45] {w:.4e} (single integrator, no limits {si:.4e}); max error {:.3}",
        run.saturated_ticks,
        run.ticks,
        run.saturated_by_agent,
        e.iter().cloned().fold(0.0, f64::max)
    );
    assert!(run.saturated_ticks > 0, "the limits bind");
    assert!(e.iter().all(|v| v.is_finite() && *v < 100.0), "bounded");
    for x in run.states.iter().flatten() {
        assert!(x.x.is_finite() && x.psi.is_finite());
    }
}

/// The platform parameters `formation params` appends round-trip through the nodes' reader
/// (`platform_from_lookup`), and bad values are refused naming the key, the agent and the value.
#[test]
fn platform_parameters_round_trip_and_refuse_bad_values() {
    use formation_core::params::{parse_ros_params_yaml, platform_from_lookup, platform_params_yaml, ParamValue};
    let p = Platform { v_max: Some(1.5), omega_max: Some(2.25), offset: 0.3, ..dd(0.3) };
    let text = format!("/**:\n  ros__parameters:\n{}", platform_params_yaml(&p));
    let map = parse_ros_params_yaml(&text).unwrap();
    assert_eq!(
        platform_from_lookup(&|k: &str| map.get(k).cloned(), 4).unwrap(),
        Platform { footprint_radius: p.footprint_radius, ..p }
    );
    // the plain single integrator writes nothing, and nothing reads back as it
    assert_eq!(platform_params_yaml(&Platform::default()), "");
    assert_eq!(platform_from_lookup(&|_: &str| None, 4).unwrap(), Platform::default());
    let one = |k: &'static str, v: ParamValue| move |key: &str| if key == k { Some(v.clone()) } else { None };
    let e = platform_from_lookup(&one("platform", ParamValue::Str("tank".into())), 4).unwrap_err().to_string();
    assert!(e.contains("agent 4") && e.contains("tank"), "{e}");
    let e = platform_from_lookup(&one("platform_v_max", ParamValue::Double(-1.0)), 4).unwrap_err().to_string();
    assert!(e.contains("platform_v_max") && e.contains("-1"), "{e}");
    let e = platform_from_lookup(&one("platform_offset", ParamValue::Double(f64::NAN)), 4).unwrap_err().to_string();
    assert!(e.contains("platform_offset") && e.contains("NaN"), "{e}");
}
