//! The ROS package files agree with the .msg files:
//! * CMakeLists.txt lists exactly `msg/*.msg` and the dependencies;
//! * every package that a .msg file uses is a `<depend>` and a rosidl DEPENDENCY;
//! * package.xml is a valid format-3 manifest (tests/python/check_package_xml.py: catkin_pkg,
//!   REP 149 element order, rosidl interface package requirements; XSD too if
//!   FORMATION_PACKAGE_XSD names a local package_format3.xsd).
//!
//! The Python half needs `tools/setup_python.sh`; `FORMATION_SKIP_PYTHON=1` skips it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn msgs_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn msg_files() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(msgs_dir().join("msg"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".msg"))
        .collect();
    v.sort();
    v
}

/// Packages referenced as `pkg/Type` in our .msg files.
fn used_packages() -> BTreeSet<String> {
    let mut pkgs = BTreeSet::new();
    for f in msg_files() {
        let text = std::fs::read_to_string(msgs_dir().join("msg").join(&f)).unwrap();
        for line in text.lines() {
            let code = line.split('#').next().unwrap().trim();
            if let Some(ty) = code.split_whitespace().next() {
                if let Some((pkg, _)) = ty.split_once('/') {
                    pkgs.insert(pkg.to_string());
                }
            }
        }
    }
    pkgs
}

#[test]
fn cmakelists_lists_every_msg_and_dependency() {
    let cmake = std::fs::read_to_string(msgs_dir().join("CMakeLists.txt")).unwrap();
    let listed: Vec<String> = cmake
        .split('"')
        .filter(|s| s.starts_with("msg/") && s.ends_with(".msg"))
        .map(|s| s.trim_start_matches("msg/").to_string())
        .collect();
    let mut sorted = listed.clone();
    sorted.sort();
    assert_eq!(sorted, msg_files(), "rosidl_generate_interfaces must list exactly msg/*.msg");
    let deps_line = cmake.lines().find(|l| l.trim_start().starts_with("DEPENDENCIES")).expect("DEPENDENCIES line");
    let deps: BTreeSet<&str> = deps_line.split_whitespace().skip(1).collect();
    for p in used_packages().iter().map(String::as_str).chain(["builtin_interfaces"]) {
        assert!(deps.contains(p), "DEPENDENCIES lacks {p}");
        assert!(cmake.contains(&format!("find_package({p} REQUIRED)")), "find_package({p}) missing");
    }
    assert!(cmake.contains("ament_export_dependencies(rosidl_default_runtime)"));
    assert!(cmake.contains("project(formation_msgs)"));
}

#[test]
fn package_xml_depends_on_used_packages() {
    let xml = std::fs::read_to_string(msgs_dir().join("package.xml")).unwrap();
    for p in used_packages() {
        assert!(xml.contains(&format!("<depend>{p}</depend>")), "package.xml lacks <depend>{p}</depend>");
    }
}

#[test]
fn package_xml_is_valid_format3() {
    if std::env::var("FORMATION_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("FORMATION_SKIP_PYTHON=1: package.xml validation skipped");
        return;
    }
    let root = msgs_dir().parent().unwrap().to_path_buf();
    let python = root.join(".venv/bin/python");
    assert!(
        Path::new(&python).exists(),
        "no Python venv at {}: create it with `tools/setup_python.sh` (in {}), \
         or set FORMATION_SKIP_PYTHON=1 to skip this test",
        python.display(),
        root.display()
    );
    let out = Command::new(&python)
        .arg(root.join("tests/python/check_package_xml.py"))
        .arg(msgs_dir().join("package.xml"))
        .output()
        .expect("run python");
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// rosidl_adapter copies .msg comments into IDL string literals through Python's
/// `unicode_escape`; a line ending in a backslash makes `colcon build` fail
/// ("\ at end of string"). The colcon build in tools/test.sh is the real check; this one names
/// the file and line without a ROS toolchain.
#[test]
fn no_msg_line_ends_in_a_backslash() {
    let mut bad = Vec::new();
    for name in msg_files() {
        let path = msgs_dir().join("msg").join(&name);
        let text = std::fs::read_to_string(&path).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.trim_end().ends_with('\\') {
                bad.push(format!("{}:{}: {line}", path.display(), i + 1));
            }
        }
    }
    assert!(bad.is_empty(), "lines ending in a backslash break rosidl:\n{}", bad.join("\n"));
}
