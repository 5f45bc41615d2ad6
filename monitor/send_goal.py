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

The answer is always waited for and printed (the status that was latched before is not taken
for it); --wait-status is accepted for compatibility and changes nothing;
--follow: keep printing status changes until DONE or REJECTED (--timeout is the longest wait
between two changes: make it longer than the maneuver).

The action (--action, default auto): when rclpy, action_msgs and formation_msgs.action import
(and --backend is not cyclonedds), the goal or mission is sent as a goal of the planner's action
/formation/execute_maneuver (formation_msgs/action/Maneuver) if its server appears within
--action-wait seconds; else the topics above. Through the action: the planner accepts or rejects
(the reason comes from /formation/planner_status; exit 3); --follow waits for the result
(printing feedback); --cancel-after S cancels the goal S seconds after acceptance and waits for
the result (the formation holds).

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


def _action_modules():
    """(rclpy, ActionClient, Maneuver, ManeuverWaypoint) or None when the action cannot be used."""
    try:
        import rclpy
        from rclpy.action import ActionClient
        import action_msgs.msg  # noqa: F401
        from formation_msgs.action import Maneuver
        from formation_msgs.msg import ManeuverWaypoint
    except Exception:  # noqa: BLE001 - any import failure means: no action here
        return None
    return rclpy, ActionClient, Maneuver, ManeuverWaypoint


ACTION = ("/formation/execute_maneuver", "formation_msgs/action/Maneuver")
OUTCOMES = {1: "SUCCEEDED", 2: "CANCELED", 3: "PREEMPTED", 4: "ABORTED"}


def send_action(a, mods, type_name, msg, report):
    """Send ``msg`` as an action goal. Returns the exit status, or None when the server did not
    appear within --action-wait (then the caller uses the topics)."""
    rclpy, ActionClient, Maneuver, ManeuverWaypoint = mods
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from formation_msgs.msg import PlannerStatus
    rclpy.init()
    node = rclpy.create_node("send_goal")
    try:
        watch = StatusWatch(key=answer_key(type_name, msg))
        watch.published = True
        sent = {"at": None}

        def on_status(m):
            # the planner's answer to this request: it carries the request's s, tau (a rejected
            # mission: the plan that goes on, and says "mission rejected")
            if sent["at"] is None:
                return
            ours = _close(list(m.s_goal), watch.key[0]) and _close(list(m.tau_goal), watch.key[1])
            if type_name == MISSION[1] and m.status == REJECTED:
                ours = m.reason.startswith("mission rejected")
            if ours:
                watch.replies.append({"stamp": m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                                      "status": m.status, "status_name": STATUS_NAMES.get(m.status, str(m.status)),
                                      "reason": m.reason, "s_goal": list(m.s_goal), "tau_goal": list(m.tau_goal),
                                      "t_end": m.t_end})
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(PlannerStatus, STATUS[0], on_status, qos)
        client = ActionClient(node, Maneuver, ACTION[0])
        report("waiting", f"waiting for the action server {ACTION[0]} ...", action=ACTION[0])
        if not client.wait_for_server(timeout_sec=a.action_wait):
            report("no_action", f"no action server {ACTION[0]} within {a.action_wait} s: using the topics",
                   action=ACTION[0])
            return None
        goal = Maneuver.Goal()
        if type_name == MISSION[1]:
            goal.interpolation = msg["interpolation"]
            for w in msg["waypoints"]:
                goal.waypoints.append(ManeuverWaypoint(t=float(w["t"]), s=[float(x) for x in w["s"]],
                                                       tau=[float(x) for x in w["tau"]]))
        else:
            goal.s = [float(x) for x in msg["s"]]
            goal.tau = [float(x) for x in msg["tau"]]
            goal.duration = float(msg["duration"])
        feedback = {"n": 0, "last": None}

        def on_feedback(fb):
            f = fb.feedback
            feedback["n"] += 1
            feedback["last"] = {"progress": f.progress, "s": list(f.s), "tau": list(f.tau), "max_error": f.max_error}
            if feedback["n"] == 1 or a.follow:
                if a.json or feedback["n"] == 1:
                    report("feedback", f"feedback: progress {f.progress:.3f}, s = {list(f.s)}, tau = {list(f.tau)}, "
                                       f"max_error {f.max_error:.4g}", n=feedback["n"], **feedback["last"])
        report("sending", f"sending the goal to {ACTION[0]}: {json.dumps(msg)}", action=ACTION[0], msg=msg)
        sent["at"] = time.monotonic()
        fut = client.send_goal_async(goal, feedback_callback=on_feedback)
        deadline = time.monotonic() + a.timeout
        while not fut.done():
            if time.monotonic() > deadline:
                report("error", f"send_goal: no goal response from {ACTION[0]} within {a.timeout} s",
                       error="no goal response")
                return 1
            rclpy.spin_once(node, timeout_sec=0.05)
        handle = fut.result()
        # the planner's status for this request (the reason of a rejection), as the topic path
        # reports it
        end = time.monotonic() + 2.0
        while not watch.replies and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        if watch.replies:
            m = watch.replies[0]
            report("status", f"planner: {m['status_name']}: {m['reason']}", status=m, sends=1)
        if not handle.accepted:
            rej = [m for m in watch.replies if m["status"] == REJECTED]
            reason = rej[-1]["reason"] if rej else "(reason not received)"
            report("rejected", f"planner: REJECTED: {reason}", reason=reason)
            return 3
        report("accepted", "accepted by the planner", accepted=True)
        if not (a.follow or a.cancel_after is not None):
            return 0
        res_fut = handle.get_result_async()
        cancel_at = None if a.cancel_after is None else time.monotonic() + a.cancel_after
        cancel_fut = None
        deadline = time.monotonic() + a.timeout
        while not res_fut.done():
            if cancel_at is not None and cancel_fut is None and time.monotonic() >= cancel_at:
                cancel_fut = handle.cancel_goal_async()
                last = feedback["last"] or {}
                report("cancel", "cancel requested", at_s=last.get("s"), at_tau=last.get("tau"))
            if time.monotonic() > deadline:
                report("error", f"send_goal: no result within {a.timeout} s", error="no result")
                return 1
            rclpy.spin_once(node, timeout_sec=0.05)
        r = res_fut.result()
        res = r.result
        report("result", f"result: {OUTCOMES.get(res.outcome, res.outcome)}: {res.reason} "
                         f"(final error {res.final_error:.4g}, {feedback['n']} feedback messages)",
               outcome=OUTCOMES.get(res.outcome, res.outcome), status=r.status, reason=res.reason,
               final_error=res.final_error, s=list(res.s), tau=list(res.tau), feedback=feedback["n"])
        return 0
    finally:
        node.destroy_node()
        rclpy.shutdown()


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
    ap.add_argument("--wait-status", action="store_true",
                    help="wait for and print the planner's reply (the default; kept for compatibility)")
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
    ap.add_argument("--action", choices=["auto", "on", "off"], default="auto",
                    help="use the action /formation/execute_maneuver (auto: when rclpy has it and the server is up)")
    ap.add_argument("--action-wait", type=float, default=2.0, metavar="S",
                    help="how long to wait for the action server (default 2)")
    ap.add_argument("--cancel-after", type=float, default=None, metavar="S",
                    help="action: cancel the goal S s after acceptance and wait for the result")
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
    if a.action != "off" and a.backend != "cyclonedds" and not a.no_confirm:
        mods = _action_modules()
        if mods is None and a.action == "on":
            print("send_goal: --action on: rclpy, action_msgs or formation_msgs.action does not import",
                  file=sys.stderr)
            return 2
        if mods is not None:
            try:
                rc = send_action(a, mods, type_name, msg, report)
            except KeyboardInterrupt:
                return 130
            if rc is not None:
                return rc
            if a.action == "on":
                return 1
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
