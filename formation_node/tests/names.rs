use formation_node::{names::*, RemapRule, RosArgs};

fn resolver(ns: &str, node: &str, argv: &[&str]) -> NameResolver {
    let a = RosArgs::parse(argv.iter().copied()).unwrap();
    NameResolver::new(ns, node, node, a.remaps()).unwrap()
}

#[test]
fn expansion() {
    let r = resolver("/agent_3", "agent_node", &[]);
    assert_eq!(r.expand("cmd_vel").unwrap(), "/agent_3/cmd_vel");
    assert_eq!(r.expand("relative/agent_2").unwrap(), "/agent_3/relative/agent_2");
    assert_eq!(r.expand("/formation/maneuver").unwrap(), "/formation/maneuver");
    assert_eq!(r.expand("~").unwrap(), "/agent_3/agent_node");
    assert_eq!(r.expand("~/debug").unwrap(), "/agent_3/agent_node/debug");
    assert_eq!(r.expand("{node}/x").unwrap(), "/agent_3/agent_node/x");
    assert_eq!(r.expand("/{ns}/y").unwrap(), "/agent_3/y");
    let root = resolver("/", "world_node", &[]);
    assert_eq!(root.expand("clock").unwrap(), "/clock");
    assert_eq!(root.expand("~/x").unwrap(), "/world_node/x");
    assert_eq!(root.node_fqn(), "/world_node");
}

#[test]
fn invalid_names() {
    let r = resolver("/agent_3", "agent_node", &[]);
    for bad in ["", "a//b", "a/", "9a", "a b", "~x", "a__b", "{foo}/x", "/"] {
        assert!(r.expand(bad).is_err(), "{bad:?} should be rejected");
    }
    assert!(NameResolver::new("agent", "n", "n", &[]).is_err());
    assert!(NameResolver::new("/a/", "n", "n", &[]).is_err());
    assert!(NameResolver::new("/a", "n-1", "n", &[]).is_err());
    assert!(validate_namespace("/a/b_c").is_ok());
}

#[test]
fn remapping() {
    let r = resolver(
        "/agent_3",
        "agent_node",
        &[
            "--ros-args",
            "-r",
            "cmd_vel:=/robot/cmd_vel",
            "-r",
            "/formation/maneuver:=maneuver_local",
            "-r",
            "other_node:gps:=/nope",
            "-r",
            "agent_node:sweep:=~/sweep",
            "-r",
            "gps:=first",
            "-r",
            "gps:=second",
        ],
    );
    assert_eq!(r.resolve("cmd_vel").unwrap(), "/robot/cmd_vel");
    assert_eq!(r.resolve("/agent_3/cmd_vel").unwrap(), "/robot/cmd_vel", "from is matched after expansion");
    assert_eq!(r.resolve("/formation/maneuver").unwrap(), "/agent_3/maneuver_local");
    assert_eq!(
        r.resolve("gps").unwrap(),
        "/agent_3/first",
        "node-specific rule for another node is skipped, first match wins"
    );
    assert_eq!(r.resolve("sweep").unwrap(), "/agent_3/agent_node/sweep");
    assert_eq!(r.resolve("relative/agent_2").unwrap(), "/agent_3/relative/agent_2");
    let n = r.resolve_name("cmd_vel").unwrap();
    assert!(n.is_absolute());
    assert_eq!(n.to_string(), "/robot/cmd_vel");
    let nn = ros2_client::NodeName::new("/agent_3", "agent_node").unwrap();
    assert_eq!(n.to_dds_name("rt", &nn, ""), "rt/robot/cmd_vel");
    assert_eq!(r.resolve_name("sweep").unwrap().to_dds_name("rt", &nn, ""), "rt/agent_3/agent_node/sweep");
    // a bad remap target is reported when used
    let bad =
        NameResolver::new("/a", "n", "n", &[RemapRule { node: None, from: "x".into(), to: "9bad".into() }]).unwrap();
    assert!(bad.resolve("x").unwrap_err().to_string().contains("9bad"));
}
