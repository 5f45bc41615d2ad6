//! The design fingerprint (params::fingerprint_of): the same for every agent of one design,
//! different as soon as any agent's parameters differ, carried through the parameters YAML.

use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::params::{design_fingerprint, fingerprint_of, fingerprint_param, parse_ros_params_yaml, AgentParams};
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
