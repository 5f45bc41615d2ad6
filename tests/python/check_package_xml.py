#!/usr/bin/env python3
"""Validates a ROS 2 package.xml (format 3) of a rosidl interface package.

Usage: check_package_xml.py PATH/package.xml

* catkin_pkg (the parser colcon/bloom use): parse with no warnings, Package.validate();
* the element order and cardinality of REP 149 (package format 3);
* what a rosidl interface package needs (ament_cmake, rosidl generators/runtime, the group);
* if FORMATION_PACKAGE_XSD names a local copy of package_format3.xsd (with package_common.xsd
  beside it), also XSD validation with lxml (the schema cannot be fetched here: no internet).

Exits 0 if valid, 1 with the problems on stderr otherwise.
"""

import os
import sys

from catkin_pkg.package import parse_package
from lxml import etree

# REP 149 <package> content model: (tag, min, max), then the dependency choice group.
HEAD = [("name", 1, 1), ("version", 1, 1), ("description", 1, 1), ("maintainer", 1, None),
        ("license", 1, None), ("url", 0, None), ("author", 0, None)]
DEPS = {"build_depend", "build_export_depend", "buildtool_depend", "buildtool_export_depend",
        "exec_depend", "depend", "doc_depend", "test_depend", "conflict", "replace"}
TAIL = [("group_depend", 0, None), ("member_of_group", 0, None), ("export", 0, 1)]


def check_order(root, problems):
    tags = [el.tag for el in root if isinstance(el.tag, str)]
    i = 0

    def run(tag, lo, hi):
        nonlocal i
        n = 0
        while i < len(tags) and tags[i] == tag:
            n, i = n + 1, i + 1
        if n < lo or (hi is not None and n > hi):
            problems.append(f"<{tag}> appears {n} times at its place (allowed {lo}..{hi or 'n'})")

    for spec in HEAD:
        run(*spec)
    while i < len(tags) and tags[i] in DEPS:
        i += 1
    for spec in TAIL:
        run(*spec)
    if i != len(tags):
        problems.append(f"unexpected <{tags[i]}> (element order of REP 149 / package format 3)")
    if root.get("format") != "3":
        problems.append('<package format="3"> required')


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = sys.argv[1]
    problems = []

    doc = etree.parse(path)
    check_order(doc.getroot(), problems)

    xsd = os.environ.get("FORMATION_PACKAGE_XSD")
    if xsd:
        schema = etree.XMLSchema(etree.parse(xsd))
        if not schema.validate(doc):
            problems += [f"XSD: {e}" for e in schema.error_log]
        else:
            print(f"XSD {xsd}: valid")
    else:
        print("XSD check skipped (set FORMATION_PACKAGE_XSD to a local package_format3.xsd)")

    warnings = []
    try:
        pkg = parse_package(path, warnings=warnings)  # also runs Package.validate()
    except Exception as e:  # catkin_pkg.package.InvalidPackage
        problems.append(f"catkin_pkg: {e}")
        pkg = None
    problems += [f"catkin_pkg warning: {w}" for w in warnings]
    if pkg is None:
        return report(path, problems, None)

    names = lambda deps: {d.name for d in deps}  # noqa: E731
    need = [
        ("buildtool ament_cmake", "ament_cmake" in names(pkg.buildtool_depends)),
        ("build rosidl_default_generators",
         "rosidl_default_generators" in names(pkg.buildtool_depends) | names(pkg.build_depends)),
        ("exec rosidl_default_runtime", "rosidl_default_runtime" in names(pkg.exec_depends)),
        ("member_of_group rosidl_interface_packages",
         "rosidl_interface_packages" in {g.name for g in pkg.member_of_groups}),
        ("export build_type ament_cmake",
         any(e.tagname == "build_type" and e.content == "ament_cmake" for e in pkg.exports)),
    ]
    for dep in ("builtin_interfaces", "std_msgs", "geometry_msgs"):
        need.append((f"depend {dep}",
                     dep in names(pkg.build_depends) and dep in names(pkg.exec_depends)))
    problems += [f"missing: {what}" for what, ok in need if not ok]
    return report(path, problems, pkg)


def report(path, problems, pkg):
    if problems:
        print(f"{path}: INVALID", file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        return 1
    print(f"{path}: valid ({pkg.name} {pkg.version}, format {pkg.package_format})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
