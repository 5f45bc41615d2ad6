//! `--ros-args` and parameter tests, with argument lists like `ros2 launch` / `ros2 run` produce.

use std::io::Write;

use formation_node::{args::LogLevel, Error, ParamSource, ParamValue, Params, RosArgs};

fn file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".yaml").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

const AGENT_YAML: &str = r#"
/**:
  ros__parameters:
    agent_id: 3
    role: follower
    law: tracking
    control_rate: 100.0
    theta: 0.0
    neighbors: [2, 4]
    w_jk: [1.0, -0.5, 2.0]
    k_f: 2
    sweep_left_is_inner: false
    empty: []
    names: [a, b]
    flags: [true, false]
    nested:
      deep:
        x: 1.5
/agent_3/agent_node:
  ros__parameters:
    k_f: 2.5
/agent_4/agent_node:
  ros__parameters:
    agent_id: 4
agent_node:
  ros__parameters:
    only_root: true
"#;

#[test]
fn launch_style_command_line() {
    let f = file(AGENT_YAML);
    let path = f.path().to_str().unwrap().to_string();
    let argv = vec![
        "/opt/ws/lib/agent_node/agent_node".to_string(),
        "--config".into(),
        "x.yaml".into(),
        "--ros-args".into(),
        "-r".into(),
        "__node:=agent_node".into(),
        "-r".into(),
        "__ns:=/agent_3".into(),
        "--params-file".into(),
        path.clone(),
        "-p".into(),
        "use_sim_time:=true".into(),
        "-r".into(),
        "cmd_vel:=/robot/cmd_vel".into(),
        "--log-level".into(),
        "debug".into(),
    ];
    let a = RosArgs::parse(argv).unwrap();
    assert_eq!(a.app_args(), &["/opt/ws/lib/agent_node/agent_node", "--config", "x.yaml"]);
    assert_eq!(a.node_name("default"), "agent_node");
    assert_eq!(a.namespace("default", "/"), "/agent_3");
    assert_eq!(a.log_level(), Some(LogLevel::Debug));
    assert_eq!(a.remaps().len(), 1);
    let p = a.params_for("/agent_3/agent_node").unwrap();
    assert_eq!(p.get_i64("agent_id").unwrap(), 3);
    assert_eq!(p.get_string("role").unwrap(), "follower");
    assert_eq!(p.get_f64("control_rate").unwrap(), 100.0);
    assert_eq!(p.get_i64_array("neighbors").unwrap(), vec![2, 4]);
    assert_eq!(p.get_f64_array("w_jk").unwrap(), vec![1.0, -0.5, 2.0]);
    assert_eq!(p.get_f64("k_f").unwrap(), 2.5, "specific section overrides /**");
    assert!(!p.get_bool("sweep_left_is_inner").unwrap());
    assert!(p.get_bool("use_sim_time").unwrap());
    assert_eq!(p.entry("use_sim_time").unwrap().source, ParamSource::CommandLine);
    assert_eq!(p.get_f64("nested.deep.x").unwrap(), 1.5);
    assert_eq!(p.get_f64_array("empty").unwrap(), Vec::<f64>::new());
    assert_eq!(p.get_i64_array("empty").unwrap(), Vec::<i64>::new());
    assert_eq!(p.get("names"), Some(&ParamValue::StrArray(vec!["a".into(), "b".into()])));
    assert_eq!(p.get("flags"), Some(&ParamValue::BoolArray(vec![true, false])));
    assert!(!p.contains("only_root"), "'agent_node:' means '/agent_node' (rclcpp rule)");
    // int accepted as double; defaults
    let p4 = a.params_for("/agent_4/agent_node").unwrap();
    assert_eq!(p4.get_i64("agent_id").unwrap(), 4);
    assert_eq!(p4.get_f64("k_f").unwrap(), 2.0);
    assert_eq!(p4.get_f64_or("missing", 7.0).unwrap(), 7.0);
    let root = a.params_for("/agent_node").unwrap();
    assert!(root.get_bool("only_root").unwrap());
}

#[test]
fn wildcards() {
    let f = file(
        r#"
/**/agent_node:
  ros__parameters: {a: 1}
/agent_*/agent_node:
  ros__parameters: {b: 2}
/*/leader_node:
  ros__parameters: {c: 3}
/agent_3:
  agent_node:
    ros__parameters: {d: 4}
"#,
    );
    let mut p = Params::new();
    p.load_file(f.path(), "/agent_3/agent_node").unwrap();
    assert_eq!(p.get_i64("a").unwrap(), 1);
    assert_eq!(p.get_i64("b").unwrap(), 2);
    assert!(!p.contains("c"));
    assert_eq!(p.get_i64("d").unwrap(), 4, "nested node-name keys");
    let mut q = Params::new();
    q.load_file(f.path(), "/agent_node").unwrap();
    assert_eq!(q.get_i64("a").unwrap(), 1, "/** matches zero tokens");
    assert!(!q.contains("b"));
    let mut r = Params::new();
    r.load_file(f.path(), "/x/y/leader_node").unwrap();
    assert!(!r.contains("c"), "* is exactly one token");
    for (pat, fqn, m) in [
        ("/**", "/a/b/c", true),
        ("/**", "/n", true),
        ("/ns/node", "/ns/node", true),
        ("/ns/node", "/ns/other", false),
        ("node", "/node", true),
        ("node", "/ns/node", false),
        ("/**/n*", "/a/b/node", true),
    ] {
        assert_eq!(formation_node::params::node_pattern_matches(pat, fqn), m, "{pat} vs {fqn}");
    }
}

#[test]
fn later_files_override_and_p_overrides_files() {
    let f1 = file("/**:\n  ros__parameters:\n    x: 1\n    y: 1\n    z: 1\n");
    let f2 = file("/**:\n  ros__parameters:\n    y: 2\n    z: 2\n");
    let a = RosArgs::parse([
        "--ros-args",
        "--params-file",
        f1.path().to_str().unwrap(),
        "--params-file",
        f2.path().to_str().unwrap(),
        "-p",
        "z:=3",
    ])
    .unwrap();
    let p = a.params_for("/n").unwrap();
    assert_eq!(p.get_i64("x").unwrap(), 1);
    assert_eq!(p.get_i64("y").unwrap(), 2);
    assert_eq!(p.get_i64("z").unwrap(), 3);
    assert_eq!(p.entry("y").unwrap().source, ParamSource::File(f2.path().to_path_buf()));
}

#[test]
fn all_cli_value_types() {
    let a = RosArgs::parse([
        "--ros-args",
        "-p",
        "i:=42",
        "--param",
        "d:=1.5",
        "-p",
        "e:=1e3",
        "-p",
        "b:=false",
        "-p",
        "s:=hello world",
        "-p",
        "q:='7'",
        "-p",
        "da:=[1.0, 2.0]",
        "-p",
        "ia:=[1, 2, 3]",
        "-p",
        "mix:=[1, 2.5]",
        "-p",
        "neg:=-3",
        "-p",
        "empty:=",
    ])
    .unwrap();
    let p = a.params_for("/n").unwrap();
    assert_eq!(p.get("i"), Some(&ParamValue::Int(42)));
    assert_eq!(p.get("d"), Some(&ParamValue::Double(1.5)));
    assert_eq!(p.get_f64("e").unwrap(), 1000.0);
    assert_eq!(p.get("b"), Some(&ParamValue::Bool(false)));
    assert_eq!(p.get_string("s").unwrap(), "hello world");
    assert_eq!(p.get("q"), Some(&ParamValue::Str("7".into())), "quoted number is a string");
    assert_eq!(p.get("da"), Some(&ParamValue::DoubleArray(vec![1.0, 2.0])));
    assert_eq!(p.get("ia"), Some(&ParamValue::IntArray(vec![1, 2, 3])));
    assert_eq!(p.get("mix"), Some(&ParamValue::DoubleArray(vec![1.0, 2.5])));
    assert_eq!(p.get_i64("neg").unwrap(), -3);
    assert_eq!(p.get_string("empty").unwrap(), "");
}

#[test]
fn node_specific_rules_and_sections() {
    let a = RosArgs::parse([
        "--ros-args",
        "-r",
        "other:__node:=nope",
        "-r",
        "talker:__node:=renamed",
        "-r",
        "talker:__ns:=/t",
        "-p",
        "talker:k:=1",
        "-p",
        "other:k:=2",
        "--",
        "app_after",
        "--ros-args",
        "-r",
        "chatter:=/x",
        "--enclave",
        "/e",
        "--disable-rosout-logs",
        "--log-level",
        "t.renamed:=warn",
    ])
    .unwrap();
    assert_eq!(a.node_name("talker"), "renamed");
    assert_eq!(a.namespace("talker", "/"), "/t");
    assert_eq!(a.node_name("listener"), "listener");
    assert_eq!(a.app_args(), &["app_after"]);
    assert_eq!(a.ignored(), ["--disable-rosout-logs"]);
    assert_eq!(a.enclave(), Some("/e"));
    assert_eq!(a.log_level_for("t.renamed"), Some(LogLevel::Warn));
    assert_eq!(a.log_level_for("other"), None);
    let p = a.params_for("/talker").unwrap();
    assert_eq!(p.get_i64("k").unwrap(), 1);
}

#[test]
fn type_errors_name_parameter_type_value_and_file() {
    let f = file("/**:\n  ros__parameters:\n    control_rate: fast\n    n: [1, 2]\n");
    let a = RosArgs::parse(["--ros-args", "--params-file", f.path().to_str().unwrap(), "-p", "k:=true"]).unwrap();
    let p = a.params_for("/n").unwrap();
    let e = p.get_f64("control_rate").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::ParamType { .. }));
    assert!(msg.contains("control_rate") && msg.contains("double") && msg.contains("\"fast\""), "{msg}");
    assert!(msg.contains(f.path().to_str().unwrap()), "{msg}");
    let msg = p.get_f64_or("k", 1.0).unwrap_err().to_string();
    assert!(msg.contains("'k'") && msg.contains("bool true") && msg.contains("command line"), "{msg}");
    let msg = p.get_f64("n").unwrap_err().to_string();
    assert!(msg.contains("integer array [1, 2]"), "{msg}");
    let msg = p.get_i64("absent").unwrap_err().to_string();
    assert!(msg.contains("missing parameter 'absent'") && msg.contains("integer"), "{msg}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let e = |argv: &[&str]| RosArgs::parse(argv.iter().copied()).unwrap_err().to_string();
    assert!(e(&["--ros-args", "-p"]).contains("'-p' needs a value"));
    assert!(e(&["--ros-args", "-p", "novalue"]).contains("name:=value"));
    assert!(e(&["--ros-args", "-p", "x:=[1, [2]]"]).contains("nested"));
    assert!(e(&["--ros-args", "-p", "x:=[1, a]"]).contains("mix"));
    assert!(e(&["--ros-args", "-p", "x:={a: 1}"]).contains("mapping"));
    assert!(e(&["--ros-args", "-p", "x:=99999999999999999999"]).contains("64-bit"));
    assert!(e(&["--ros-args", "-r", "__ns:=relative"]).contains("absolute"));
    assert!(e(&["--ros-args", "-r", "__node:=bad/name"]).contains("'/'"));
    assert!(e(&["--ros-args", "-r", "__node:=9lives"]).contains("digit"));
    assert!(e(&["--ros-args", "-r", "nothing"]).contains("from:=to"));
    assert!(e(&["--ros-args", "--bogus"]).contains("unknown ROS argument '--bogus'"));
    assert!(e(&["--ros-args", "--log-level", "loud"]).contains("--log-level"));
    assert!(e(&["--ros-args", "--params-file"]).contains("needs a value"));

    // unknown file
    let a = RosArgs::parse(["--ros-args", "--params-file", "/nonexistent/p.yaml"]).unwrap();
    let msg = a.params_for("/n").unwrap_err().to_string();
    assert!(msg.contains("/nonexistent/p.yaml") && msg.contains("cannot read"), "{msg}");

    // malformed files
    for (text, want) in [
        ("/**: [1, 2", "not valid YAML"),
        ("- a\n- b\n", "top level"),
        ("ros__parameters: {a: 1}\n", "under a node name"),
        ("/**:\n  ros__parameters: 5\n", "must be a mapping"),
        ("/**:\n  ros__parameters:\n    x: ~\n", "null"),
        ("/**:\n  ros__parameters:\n    x: [[1]]\n", "nested"),
        ("/**: 3\n", "ros__parameters"),
    ] {
        let f = file(text);
        let mut p = Params::new();
        let msg = p.load_file(f.path(), "/n").unwrap_err().to_string();
        assert!(msg.contains(want), "{text:?}: {msg}");
        assert!(msg.contains(f.path().to_str().unwrap()), "{msg}");
    }
    // empty file is fine
    let f = file("");
    Params::new().load_file(f.path(), "/n").unwrap();
}

#[test]
fn lookup_adapter() {
    let mut p = Params::new();
    p.set("a", ParamValue::Double(1.0));
    p.set("s", ParamValue::StrArray(vec![]));
    #[derive(Debug, PartialEq)]
    enum Core {
        D(f64),
    }
    let l = p.as_lookup(|v| match v {
        ParamValue::Double(x) => Some(Core::D(*x)),
        _ => None,
    });
    assert_eq!(l("a"), Some(Core::D(1.0)));
    assert_eq!(l("s"), None);
    assert_eq!(l("zz"), None);
    assert_eq!((p.lookup())("a"), Some(ParamValue::Double(1.0)));
}

#[test]
fn domain_id() {
    use formation_node::context::parse_domain_id;
    assert_eq!(parse_domain_id(None).unwrap(), 0);
    assert_eq!(parse_domain_id(Some("")).unwrap(), 0);
    assert_eq!(parse_domain_id(Some(" 42 ")).unwrap(), 42);
    assert_eq!(parse_domain_id(Some("232")).unwrap(), 232);
    let m = parse_domain_id(Some("abc")).unwrap_err().to_string();
    assert!(m.contains("ROS_DOMAIN_ID 'abc'"), "{m}");
    assert!(parse_domain_id(Some("233")).unwrap_err().to_string().contains("out of range"));
    assert!(parse_domain_id(Some("-1")).is_err());
}
