#!/usr/bin/env python3
"""CDR peer of msgs/tests/cdr_python.rs: serializes sample values with Cyclone DDS's Python binding.

Usage: cdr_dump.py CASES.json   (prints a JSON report on stdout)

CASES.json (written by the Rust test):
    {"cases": [{"type": "formation_msgs/msg/ManeuverGoal", "label": "sample",
                "value": {...field values, nested dicts/lists...},
                "rust_hex": "00010000..."}, ...]}

Report:
    {"types": [every "package/msg/Name" that formation_idl defines],
     "results": [{"type", "label",
                  "python_hex": full serialized sample incl. the 4-byte encapsulation header,
                  "python_reencodes_rust": Python decoded the Rust bytes and re-encoded them identically,
                  "error": null or a message}, ...]}
"""

import json
import os
import sys
import traceback

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "monitor"))  # formation_idl

import formation_idl  # noqa: E402


def run_case(case):
    out = {"type": case["type"], "label": case.get("label", ""), "python_hex": None,
           "python_reencodes_rust": None, "error": None}
    try:
        cls = formation_idl.TYPES[case["type"]]
        obj = formation_idl.from_dict(cls, case["value"])
        # Plain XCDR1 (what Cyclone writes for ROS 2 types: final, no XTypes header).
        out["python_hex"] = obj.serialize(use_version_2=False).hex()
        rust = bytes.fromhex(case["rust_hex"])
        decoded = cls.deserialize(rust)
        out["python_reencodes_rust"] = decoded.serialize(use_version_2=False) == rust
    except Exception:  # report, do not abort the other cases
        out["error"] = traceback.format_exc()
    return out


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        cases = json.load(f)["cases"]
    report = {"types": sorted(formation_idl.TYPES), "results": [run_case(c) for c in cases]}
    json.dump(report, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
