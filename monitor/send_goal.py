#!/usr/bin/env python3
"""Send the formation planner a ManeuverGoal or a whole Mission; optionally wait for its answer.

  send_goal.py --s 1 2 1 --tau 5 0 0 --duration 4
  send_goal.py "{s: [1.0, 2.0, 1.0], tau: [5.0, 0.0, 0.0], duration: 4.0}"     # ros2 topic pub style
  send_goal.py --mission config/paper_example.yaml --interpolation pchip --wait-status
  send_goal.py --mission my_table.yaml --follow          # print status changes until DONE/REJECTED

A goal is sent as `ros2 topic pub --once /formation/maneuver_goal formation_msgs/msg/ManeuverGoal
"{...}"` sends it (reliable, volatile, keep-last 10; wait for a matching subscription, the
planner; publish) and then, unlike `ros2 topic pub --once`, made sure of: send_goal.py waits for
the planner's answer on /formation/planner_status (a status whose s_goal/tau_goal are the goal's
s/tau) and publishes the same goal again every --resend seconds until that answer comes (the
planner treats an identical repeat as a repeat, not a new plan). A sample published right after
the match can be lost between Fast DDS and RustDDS (docs/upstream/rustdds-preemptive-acknack.md);
the resend recovers it. --mission publishes a formation_msgs/msg/Mission on /formation/mission
the same way (its answer: s_goal/tau_goal = the last waypoint's s/tau). --no-confirm: publish
once and do not wait (the plain `ros2 topic pub --once` behaviour).

Mission file (YAML): a formation config file (its scenario.table and scenario.interpolation), or
  interpolation: pchip               # or natural_cubic
  table:                             # t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi  (paper order)
    - [0,  1, 0, 1, 0, 1, 0]
    - [10, 2, 5, 1, 0, 1, "pi/4"]    # angles may be "pi/4", "-3*pi/16", ...
or a list of waypoints: `waypoints: [{t: 0, s: [1, 1, 1], tau: [0, 0, 0]}, ...]`. Times are
relative to the moment the planner accepts the mission; the first must be 0.

--wait-status: after publishing, wait for the planner's reply on /formation/planner_status
(latched; the status that was there before is not taken for the reply) and print it;
--follow: keep printing status changes until DONE or REJECTED (--timeout is the longest wait
between two changes: make it longer than the maneuver).

Backends (--backend): rclpy when `import rclpy` and `formation_msgs` work, else Cyclone DDS.
ROS_DOMAIN_ID is honoured.

Exit status: 0 answered (not rejected; with --no-confirm: published); 1 no subscriber matched or
no answer within --timeout; 2 usage / bad input; 3 the planner REJECTED it.
"""

import argparse
import json
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import yaml  # noqa: E402
from ros_io import (QOS_DEFAULT, QOS_LATCHED_READER, BackendError, open_backend, parse_real,  # noqa: E402
                    stamp_sec)

STATUS_NAMES = {0: "IDLE", 1: "ACCEPTED", 2: "EXECUTING", 3: "DONE", 4: "REJECTED"}
REJECTED, DONE = 4, 3
GOAL = ("/formation/maneuver_goal", "formation_msgs/msg/ManeuverGoal")
MISSION = ("/formation/mission", "formation_msgs/msg/Mission")
STATUS = ("/formation/planner_status", "formation_msgs/msg/PlannerStatus")
INTERPOLATIONS = ("natural_cubic", "pchip")


class InputError(ValueError):
    pass


def _vec3(v, what):
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise InputError(f"{what} must be a list of 3 numbers, got {v!r}")
    try:
        return [parse_real(x) for x in v]
    except ValueError as e:
        raise InputError(f"{what}: {e}") from None


def goal_from_values(d):
    """A ManeuverGoal dict from {s: [..], tau: [..], duration: D} (ros2 topic pub style)."""
    if not isinstance(d, dict):
        raise InputError(f"expected a mapping like \"{{s: [1, 2, 1], tau: [5, 0, 0], duration: 4}}\", got {d!r}")
    unknown = set(d) - {"s", "tau", "duration"}
    if unknown:
        raise InputError(f"ManeuverGoal has no field(s) {sorted(unknown)} (fields: s, tau, duration)")
    try:
        dur = parse_real(d.get("duration", 0.0))
    except ValueError as e:
        raise InputError(f"duration: {e}") from None
    return {"s": _vec3(d.get("s", [0.0, 0.0, 0.0]), "s"), "tau": _vec3(d.get("tau", [0.0, 0.0, 0.0]), "tau"),
            "duration": dur}


def row_to_waypoint(row, where):
    """A paper-order table row (t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi) to a ManeuverWaypoint dict."""
    if not isinstance(row, (list, tuple)) or len(row) != 7:
        raise InputError(f"{where}: a table row must be [t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi], got {row!r}")
    try:
        t, sx, tx, sy, ty, sp, tp = (parse_real(x) for x in row)
    except ValueError as e:
        raise InputError(f"{where}: {e}") from None
    return {"t": t, "s": [sx, sy, sp], "tau": [tx, ty, tp]}


def mission_from_doc(doc, interpolation=None, name="mission file"):
    """A Mission dict from a parsed YAML document (see the module doc)."""
    if not isinstance(doc, dict):
        raise InputError(f"{name}: expected a mapping at the top level")
    body = doc.get("scenario", doc) if isinstance(doc.get("scenario"), dict) else doc
    if "table" in body and "waypoints" in body:
        raise InputError(f"{name}: give either 'table' or 'waypoints', not both")
    if "table" in body:
        rows = body["table"]
        if not isinstance(rows, list):
            raise InputError(f"{name}: 'table' must be a list of rows")
        wps = [row_to_waypoint(r, f"{name}: table[{i}]") for i, r in enumerate(rows)]
    elif "waypoints" in body:
        items = body["waypoints"]
        if not isinstance(items, list):
            raise InputError(f"{name}: 'waypoints' must be a list")
        wps = []
        for i, w in enumerate(items):
            if not isinstance(w, dict) or set(w) - {"t", "s", "tau"} or "t" not in w:
                raise InputError(f"{name}: waypoints[{i}] must be {{t: .., s: [..], tau: [..]}}, got {w!r}")
            try:
                t = parse_real(w["t"])
            except ValueError as e:
                raise InputError(f"{name}: waypoints[{i}].t: {e}") from None
            wps.append({"t": t, "s": _vec3(w.get("s", [1.0, 1.0, 1.0]), f"{name}: waypoints[{i}].s"),
                        "tau": _vec3(w.get("tau", [0.0, 0.0, 0.0]), f"{name}: waypoints[{i}].tau")})
    else:
        raise InputError(f"{name}: no 'table' or 'waypoints' (nor scenario.table)")
    if not wps:
        raise InputError(f"{name}: the mission has no waypoints")
    interp = interpolation if interpolation is not None else body.get("interpolation", "") or ""
    if interp not in ("",) + INTERPOLATIONS:
        raise InputError(f"{name}: interpolation {interp!r} is not one of {', '.join(INTERPOLATIONS)}")
    # Checks of times etc. are the planner's job (it answers REJECTED with a reason), but catch
    # the obvious locally.
    if wps[0]["t"] != 0.0:
        print(f"send_goal: warning: the first waypoint has t = {wps[0]['t']}, the planner expects 0",
              file=sys.stderr)
    return {"interpolation": interp, "waypoints": wps}


def load_yaml_text(text, name):
    """PyYAML's safe_load, with a clear error naming the input."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise InputError(f"{name}: not valid YAML: {e}") from None


def load_yaml_file(path):
    try:
        with open(path, encoding="utf-8") as f:
            return load_yaml_text(f.read(), path)
    except OSError as e:
        raise InputError(f"cannot read {path}: {e.strerror}") from None


def answer_key(type_name, msg):
    """(s, tau) that the planner's answer to ``msg`` carries in s_goal/tau_goal."""
    if type_name == MISSION[1]:
        last = msg["waypoints"][-1]
        return last["s"], last["tau"]
    return msg["s"], msg["tau"]


def _close(a, b, tol=1e-9):
    return all(math.isclose(x, y, rel_tol=tol, abs_tol=tol) for x, y in zip(a, b))


class StatusWatch:
    """Collects PlannerStatus samples; tells the planner's reply apart from the latched status
    that was there before we published, and (with ``key``) keeps only the replies whose
    s_goal/tau_goal are the request's."""

    def __init__(self, key=None):
        self.before = None       # the last status seen before publishing
        self.last_before_wall = None
        self.published = False
        self.replies = []
        self.others = 0          # newer statuses about other requests
        self.key = key

    def on_status(self, m):
        if not self.published:
            if self.before is None or (stamp_sec(m) or 0.0) >= (stamp_sec(self.before) or 0.0):
                self.before = m
            self.last_before_wall = time.monotonic()
            return
        if self.before is not None and m == self.before:
            return  # the stale latched sample delivered late
        if self.before is not None and (stamp_sec(m) or 0.0) < (stamp_sec(self.before) or 0.0):
            return
        # A REJECTED newer than what was there counts as the answer whatever it carries: a
        # rejected mission reports the plan that goes on, not the request.
        if self.key is not None and m["status"] != REJECTED and not (
                _close(m["s_goal"], self.key[0]) and _close(m["tau_goal"], self.key[1])):
            self.others += 1
            return
        self.replies.append(m)


def status_json(m):
    return {"stamp": stamp_sec(m), "status": m["status"],
            "status_name": STATUS_NAMES.get(m["status"], f"UNKNOWN({m['status']})"), "reason": m["reason"],
            "s_goal": list(m["s_goal"]), "tau_goal": list(m["tau_goal"]), "t_end": m["t_end"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("values", nargs="?", help='the goal as YAML, like ros2 topic pub: "{s: [1, 2, 1], tau: [5, 0, 0], duration: 4}"')
    ap.add_argument("--s", type=str, nargs=3, metavar=("S_X", "S_Y", "S_PHI"), help="goal s (default 1 1 1)")
    ap.add_argument("--tau", type=str, nargs=3, metavar=("TAU_X", "TAU_Y", "TAU_PHI"),
                    help='goal tau (default 0 0 0; angles may be "pi/4")')
    ap.add_argument("--duration", type=str, default=None, metavar="D",
                    help="seconds (default 0 = as fast as the planner's limits allow)")
    ap.add_argument("--mission", metavar="FILE", help="send the Mission of this YAML file instead of a goal")
    ap.add_argument("--interpolation", choices=INTERPOLATIONS, help="override the mission's interpolation")
    ap.add_argument("--wait-status", action="store_true", help="wait for and print the planner's reply")
    ap.add_argument("--follow", action="store_true", help="print status changes until DONE or REJECTED")
    ap.add_argument("--timeout", type=float, default=10.0, metavar="S",
                    help="how long to wait for a subscriber, and for each status reply (default 10)")
    ap.add_argument("--linger", type=float, default=0.2, metavar="S",
                    help="keep the publisher alive this long after the ack (default 0.2)")
    ap.add_argument("--resend", type=float, default=1.0, metavar="S",
                    help="publish the same request again every S s until the planner answered (default 1)")
    ap.add_argument("--settle", type=float, default=0.3, metavar="S",
                    help="before publishing, wait until the status stream was quiet S s (at most 3 s; default 0.3); "
                         "0: publish right after the match")
    ap.add_argument("--no-confirm", action="store_true",
                    help="publish once and exit, without waiting for the answer (like ros2 topic pub --once)")
    ap.add_argument("--dry-run", action="store_true", help="print the message as JSON, send nothing")
    ap.add_argument("--json", action="store_true", help="report on stdout as JSON lines")
    ap.add_argument("--backend", choices=["auto", "rclpy", "cyclonedds"], default="auto")
    a = ap.parse_args(argv)

    def report(event, text, **kw):
        if a.json:
            print(json.dumps({"event": event, **kw}), flush=True)
        else:
            print(text, flush=True)

    # ---------------------------------------------------------- the message
    try:
        if a.mission:
            if a.values or a.s or a.tau or a.duration is not None:
                raise InputError("--mission excludes a goal (VALUES, --s, --tau, --duration)")
            doc = load_yaml_file(a.mission)
            (topic, type_name), msg = MISSION, mission_from_doc(doc, a.interpolation, a.mission)
        else:
            if a.interpolation:
                raise InputError("--interpolation is for --mission")
            d = {}
            if a.values:
                d = load_yaml_text(a.values, "VALUES")
                if d is None:
                    d = {}
                if not isinstance(d, dict):
                    raise InputError(f"VALUES must be a mapping like \"{{s: [1, 2, 1], tau: [5, 0, 0], duration: 4}}\"")
                d = dict(d)
            if a.s:
                d["s"] = a.s
            if a.tau:
                d["tau"] = a.tau
            if a.duration is not None:
                d["duration"] = a.duration
            d.setdefault("s", [1.0, 1.0, 1.0])
            (topic, type_name), msg = GOAL, goal_from_values(d)
    except InputError as e:
        print(f"send_goal: {e}", file=sys.stderr)
        return 2

    if a.dry_run:
        print(json.dumps({"topic": topic, "type": type_name, "msg": msg}))
        return 0

    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    try:
        io = open_backend(a.backend, node_name="send_goal")
    except (BackendError, ImportError) as e:
        print(f"send_goal: {e}", file=sys.stderr)
        return 2

    if a.no_confirm and (a.wait_status or a.follow):
        print("send_goal: --no-confirm excludes --wait-status / --follow", file=sys.stderr)
        return 2
    want_status = not a.no_confirm
    watch = StatusWatch(key=answer_key(type_name, msg))
    try:
        if want_status:
            io.subscribe(*STATUS, QOS_LATCHED_READER, watch.on_status)
        pub = io.publisher(topic, type_name, QOS_DEFAULT)

        # ------------------------------------------------------ wait for the planner
        report("waiting", f"waiting for a subscriber on {topic} ...", topic=topic)
        deadline = time.monotonic() + a.timeout
        while pub.matched_count() == 0:
            if time.monotonic() > deadline:
                report("error", f"send_goal: no subscription on {topic} matched within {a.timeout} s "
                                f"(is planner_node running, on the same network / ROS_DOMAIN_ID?)",
                       error=f"no subscription on {topic} matched within {a.timeout} s")
                return 1
            io.spin_once(0.02)
        report("matched", f"matched {pub.matched_count()} subscriber(s)", subscribers=pub.matched_count())
        if want_status and a.settle > 0:
            # Let the latched status that is already there arrive first, so it is not taken for
            # the reply (it is delivered when the reader matches the planner's writer, which is
            # discovered together with its subscription).
            # A late joiner may also be sent a replay of older statuses: wait until the status
            # stream has been quiet for 0.3 s (at most 3 s).
            t_start = time.monotonic()
            while True:
                now = time.monotonic()
                last = watch.last_before_wall or t_start
                if now - last >= a.settle or now - t_start >= 3.0:
                    break
                io.spin_once(0.02)
            if watch.before is not None:
                report("previous_status", f"planner status before: {STATUS_NAMES.get(watch.before['status'])} "
                                          f"{watch.before['reason']}", status=status_json(watch.before))

        # ------------------------------------------------------ publish (once with --no-confirm)
        watch.published = True
        pub.publish(msg)
        sends = 1
        if not want_status:
            acked = pub.wait_for_acks(a.timeout)
            report("published", f"published on {topic}: {json.dumps(msg)}" + ("" if acked else "  (NOT acknowledged)"),
                   topic=topic, acked=acked, msg=msg)
            linger_end = time.monotonic() + a.linger
            while time.monotonic() < linger_end:
                io.spin_once(0.02)
            return 0
        report("published", f"published on {topic}: {json.dumps(msg)}", topic=topic, msg=msg)

        # ------------------------------------------------------ the planner's answer (resend until it comes)
        rc = None
        shown = 0
        deadline = time.monotonic() + a.timeout
        next_send = time.monotonic() + a.resend
        while rc is None:
            if not shown and not watch.replies and time.monotonic() >= next_send and a.resend > 0:
                pub.publish(msg)
                sends += 1
                next_send = time.monotonic() + a.resend
                report("resent", f"no answer yet: published again (#{sends})", sends=sends)
            while shown < len(watch.replies):
                m = watch.replies[shown]
                shown += 1
                if a.wait_status or a.follow or a.json:
                    report("status", f"planner: {STATUS_NAMES.get(m['status'], m['status'])}: {m['reason']}",
                           status=status_json(m), sends=sends)
                deadline = time.monotonic() + a.timeout
                if m["status"] == REJECTED:
                    rc = 3
                elif not a.follow or m["status"] == DONE:
                    rc = 0
                if rc is not None:
                    break
            if rc is not None:
                break
            if time.monotonic() > deadline:
                what = "further status change" if shown else f"answer (sent {sends} times)"
                report("error", f"send_goal: no {what} on {STATUS[0]} within {a.timeout} s",
                       error=f"no {what} on {STATUS[0]} within {a.timeout} s")
                return 1
            io.spin_once(0.05)
        return rc
    except KeyboardInterrupt:
        return 130
    finally:
        io.close()


if __name__ == "__main__":
    sys.exit(main())
