//! Faults support in formation_core: the design fingerprint (params::fingerprint_of): the same for every agent of one design,
//! different as soon as any agent's parameters differ, carried through the parameters YAML.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::params::{
    design_fingerprint, fingerprint_of, fingerprint_param, parse_ros_params_yaml, AgentParams,
};
use formation_core::Design;

fn paper() -> FormationFile {
    FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
}

#[test]
fn one_design_one_fingerprint_any_change_another() {
    let file = paper();
    let d = Design::new(&file).unwrap();
    let fp = fingerprint_of(&d).unwrap();
    assert_ne!(fp, 0);
    assert!(fp < 1 << 63, "fits a ROS int64");
    assert_eq!(fp, fingerprint_of(&Design::new(&file).unwrap()).unwrap(), "deterministic");
    // order of the agents does not matter
    let mut all: Vec<AgentParams> = d.ids.iter().map(|&k| d.agent_params(k).unwrap()).collect();
    all.reverse();
    assert_eq!(design_fingerprint(&all), fp);
    // one follower's sweep gain changed in the last bit: another design
    if let AgentParams::Follower(p) = &mut all[0] {
        p.sweep_alpha[0] = f64::from_bits(p.sweep_alpha[0].to_bits() ^ 1);
    } else {
        panic!("expected a follower first");
    }
    assert_ne!(design_fingerprint(&all), fp);
    // another gain in the formation file: another design
    let mut other = file.clone();
    other.formation.gains.k_f *= 1.5;
    assert_ne!(fingerprint_of(&Design::new(&other).unwrap()).unwrap(), fp);
}

#[test]
fn carried_by_the_parameters_yaml() {
    let d = Design::new(&paper()).unwrap();
    let fp = fingerprint_of(&d).unwrap();
    let yaml = d.agent_params(4).unwrap().to_ros_params_yaml_signed(fp);
    let map = parse_ros_params_yaml(&yaml).unwrap();
    assert_eq!(fingerprint_param(&|k| map.get(k).cloned()).unwrap(), fp);
    // the agent's own parameters still parse (the key is extra)
    AgentParams::from_lookup(&|k| map.get(k).cloned()).unwrap();
    // absent: 0; negative: an error naming the key
    assert_eq!(fingerprint_param(&|_| None).unwrap(), 0);
    let e = fingerprint_param(&|_| Some(formation_core::ParamValue::Int(-3))).unwrap_err();
    assert!(e.to_string().contains("design_fingerprint"), "{e}");
}

/// Holding and re-joining a planner (maneuver::StampedManeuver::at_held, Rejoin): against hand
/// computation; the blend is continuous in value and rate at both ends (finite differences).
#[test]
fn hold_and_rejoin() {
    use formation_core::maneuver::{Rejoin, StampedManeuver};
    use nalgebra::Vector3;
    let m = StampedManeuver {
        stamp: 10.0,
        s: Vector3::new(1.0, 2.0, 1.0),
        tau: Vector3::new(5.0, 0.0, 0.0),
        s_dot: Vector3::new(0.1, 0.0, 0.0),
        tau_dot: Vector3::new(1.0, -1.0, 0.0),
    };
    let a = m.at_held(10.5, 1.0);
    assert!((a.tau - Vector3::new(5.5, -0.5, 0.0)).norm() < 1e-12 && a.tau_dot == m.tau_dot);
    let h = m.at_held(20.0, 1.0);
    assert!((h.tau - Vector3::new(6.0, -1.0, 0.0)).norm() < 1e-12, "held at stamp + horizon: {:?}", h.tau);
    assert_eq!(h.tau_dot, Vector3::zeros());
    assert_eq!(h.stamp, 20.0);
    // re-join a planner whose trajectory is tau = (10 + t, 0, 0) from t0 = 20 over 2 s
    let r = Rejoin { from: h, t0: 20.0, duration: 2.0 };
    let planner = |t: f64| StampedManeuver {
        stamp: t,
        s: h.s,
        tau: Vector3::new(10.0 + t, 0.0, 0.0),
        s_dot: Vector3::zeros(),
        tau_dot: Vector3::new(1.0, 0.0, 0.0),
    };
    let b0 = r.blend(&planner(20.0));
    assert!((b0.tau - h.tau).norm() < 1e-12 && b0.tau_dot.norm() < 1e-12, "starts at the held state, at rest");
    let b1 = r.blend(&planner(22.0));
    assert!(
        (b1.tau - planner(22.0).tau).norm() < 1e-12 && (b1.tau_dot - planner(22.0).tau_dot).norm() < 1e-12,
        "ends on the planner"
    );
    assert!(r.done(22.0) && !r.done(21.9));
    // the rate is the derivative of the value
    for t in [20.3, 21.0, 21.7] {
        let e = 1e-6;
        let fd = (r.blend(&planner(t + e)).tau - r.blend(&planner(t - e)).tau) / (2.0 * e);
        assert!((fd - r.blend(&planner(t)).tau_dot).norm() < 1e-6, "t = {t}: {fd:?}");
    }
}
