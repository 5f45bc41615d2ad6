#!/usr/bin/env python3
"""Live monitor of a running formation (world_node + planner_node + leaders + agents).

Subscribes
  /formation/state           formation_msgs/msg/FormationState  reliable, volatile, keep-last 10
  /formation/maneuver        formation_msgs/msg/ManeuverState   latched (reliable, transient-local)
  /formation/planner_status  formation_msgs/msg/PlannerStatus   latched
and shows a refreshing table: every agent's pose, target and error, the max error, s and tau,
the planner's status and reason.

  formation_monitor.py                    # live table until Ctrl-C
  formation_monitor.py --once             # one snapshot as JSON on stdout, then exit
  formation_monitor.py --csv err.csv      # also log the max error (and each agent's) over time
  formation_monitor.py --timeout 30       # live: stop after 30 s; --once: wait at most 30 s

Backends (--backend): rclpy when `import rclpy` and `formation_msgs` work (a sourced ROS 2
workspace), else Cyclone DDS Python directly (.venv/bin/python, no ROS needed). ROS_DOMAIN_ID is
honoured by both.

Exit status: 0 ok; 1 no FormationState received (within --timeout); 2 usage / setup error.
"""

import argparse
import csv
import json
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ros_io import (QOS_DEFAULT, QOS_LATCHED_READER, BackendError, open_backend,  # noqa: E402
                    stamp_sec)

STATUS_NAMES = {0: "IDLE", 1: "ACCEPTED", 2: "EXECUTING", 3: "DONE", 4: "REJECTED"}

TOPICS = {
    "state": ("/formation/state", "formation_msgs/msg/FormationState", QOS_DEFAULT),
    "maneuver": ("/formation/maneuver", "formation_msgs/msg/ManeuverState", QOS_LATCHED_READER),
    "status": ("/formation/planner_status", "formation_msgs/msg/PlannerStatus", QOS_LATCHED_READER),
}


def _pose(p):
    return [p["x"], p["y"], p["theta"]]


def _num(x):
    """JSON has no NaN/inf: write them as strings."""
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, list):
        return [_num(v) for v in x]
    if isinstance(x, dict):
        return {k: _num(v) for k, v in x.items()}
    return x


class FormationView:
    """The latest of each topic, and what the table/JSON/CSV show of them."""

    def __init__(self):
        self.state = self.maneuver = self.status = None
        self.counts = {"state": 0, "maneuver": 0, "status": 0}
        self.last_wall = {"state": None, "maneuver": None, "status": None}
        self.status_history = []  # (status, reason) transitions seen, for the table
        self.stale_maneuvers = 0
        self.on_state_hooks = []

    def on_state(self, m):
        self.state = m
        self._seen("state")
        for h in self.on_state_hooks:
            h(m)

    def on_maneuver(self, m):
        # Keep the newest by stamp: a late-joining reader of the planner's latched writer may be
        # sent a replay of older samples first (seen with the RustDDS planner), not just the last.
        self._seen("maneuver")
        if self.maneuver is not None and (stamp_sec(m) or 0.0) < (stamp_sec(self.maneuver) or 0.0):
            self.stale_maneuvers += 1
            return
        self.maneuver = m

    def maneuver_caught_up(self, tol=0.5):
        """The maneuver is about as recent as the state (or there is no state to compare)."""
        if self.maneuver is None:
            return False
        if self.state is None:
            return True
        return (stamp_sec(self.maneuver) or 0.0) >= (stamp_sec(self.state) or 0.0) - tol

    def on_status(self, m):
        self.status = m
        self._seen("status")
        self.status_history.append((m["status"], m["reason"]))
        del self.status_history[:-5]

    def _seen(self, key):
        self.counts[key] += 1
        self.last_wall[key] = time.monotonic()

    def snapshot(self) -> dict:
        out = {"state": None, "maneuver": None, "planner_status": None,
               "received": dict(self.counts, stale_maneuver=self.stale_maneuvers)}
        st = self.state
        if st is not None:
            agents = []
            for a in st["agents"]:
                agents.append({
                    "id": a["id"],
                    "is_leader": a["is_leader"],
                    "pose": _pose(a["pose"]),
                    "target": _pose(a["target"]),
                    "command": list(a["command"]),
                    "error": a["error"],
                })
            worst = max(agents, key=lambda a: a["error"] if math.isfinite(a["error"]) else math.inf, default=None)
            out["state"] = {
                "stamp": stamp_sec(st),
                "frame_id": st["header"]["frame_id"],
                "step": st["step"],
                "s": list(st["s"]),
                "tau": list(st["tau"]),
                "max_error": st["max_error"],
                "worst_agent": worst["id"] if worst else None,
                "missed_commands": st["missed_commands"],
                "agents": agents,
            }
        m = self.maneuver
        if m is not None:
            out["maneuver"] = {"stamp": stamp_sec(m), "s": list(m["s"]), "tau": list(m["tau"]),
                               "s_dot": list(m["s_dot"]), "tau_dot": list(m["tau_dot"])}
        p = self.status
        if p is not None:
            out["planner_status"] = {
                "stamp": stamp_sec(p),
                "status": p["status"],
                "status_name": STATUS_NAMES.get(p["status"], f"UNKNOWN({p['status']})"),
                "reason": p["reason"],
                "s_goal": list(p["s_goal"]),
                "tau_goal": list(p["tau_goal"]),
                "t_end": p["t_end"],
            }
        return _num(out)

    # ------------------------------------------------------------- the table

    def table(self, backend_name="", width=100) -> str:
        f3 = lambda v: " ".join(f"{x:8.3f}" for x in v)  # noqa: E731
        now = time.monotonic()
        lines = []
        snap = self.snapshot()
        st, man, ps = snap["state"], snap["maneuver"], snap["planner_status"]
        age = lambda k: "never" if self.last_wall[k] is None else f"{now - self.last_wall[k]:.1f} s ago"  # noqa: E731
        head = f"formation monitor [{backend_name}]"
        if st is None:
            lines.append(f"{head}   waiting for /formation/state ...")
        else:
            stale = "  STALE" if now - self.last_wall["state"] > 2.0 else ""
            lines.append(f"{head}   t = {st['stamp']:.3f} s   step {st['step']}   "
                         f"missed commands {st['missed_commands']}   (state {age('state')}){stale}")
        if man is not None:
            lines.append(f"maneuver  s = [{f3(man['s'])} ]  tau = [{f3(man['tau'])} ]  at t = {man['stamp']:.3f}")
        elif st is not None:
            lines.append(f"state     s = [{f3(st['s'])} ]  tau = [{f3(st['tau'])} ]  (no /formation/maneuver yet)")
        else:
            lines.append("maneuver  (none yet)")
        if ps is not None:
            reason = ps["reason"]
            room = max(20, width - 22)
            if len(reason) > room:
                reason = reason[:room - 3] + "..."
            lines.append(f"planner   {ps['status_name']:<9} {reason}")
            lines.append(f"          goal s = [{f3(ps['s_goal'])} ]  tau = [{f3(ps['tau_goal'])} ]  t_end = {ps['t_end']:.3f}")
        else:
            lines.append("planner   (no /formation/planner_status yet)")
        if st is not None:
            lines.append("")
            lines.append(f"{'id':>3} {'role':<9}|{'x':>9}{'y':>9}{'phi':>9} |{'x*':>9}{'y*':>9}{'phi*':>9} |{'error':>11}")
            lines.append("-" * 3 + " " + "-" * 9 + "+" + "-" * 27 + "-+" + "-" * 27 + "-+" + "-" * 11)
            for a in st["agents"]:
                role = "leader" if a["is_leader"] else "follower"
                mark = " <" if a["id"] == st["worst_agent"] and len(st["agents"]) > 1 else ""
                lines.append(f"{a['id']:>3} {role:<9}|{f3(a['pose']):>27} |{f3(a['target']):>27} |{_fmt_err(a['error'])}{mark}")
            lines.append("")
            lines.append(f"max error {_fmt_err(st['max_error']).strip()}  (agent {st['worst_agent']})")
        return "\n".join(lines)


def _fmt_err(e):
    if isinstance(e, str):
        return f"{e:>11}"
    return f"{e:11.3e}" if e != 0 and (abs(e) < 1e-3 or abs(e) >= 1e4) else f"{e:11.5f}"


class CsvLog:
    """One row per FormationState: wall time, sim stamp, step, max error, missed commands, and
    each agent's error (columns fixed by the first sample)."""

    def __init__(self, path):
        self._f = open(path, "w", newline="")
        self._w = csv.writer(self._f)
        self._ids = None
        self._t0 = time.time()

    def row(self, st):
        if self._ids is None:
            self._ids = [a["id"] for a in st["agents"]]
            self._w.writerow(["wall_time", "stamp", "step", "max_error", "missed_commands"]
                             + [f"error_{i}" for i in self._ids])
        errs = {a["id"]: a["error"] for a in st["agents"]}
        self._w.writerow([f"{time.time() - self._t0:.3f}", f"{stamp_sec(st):.6f}", st["step"],
                          repr(st["max_error"]), st["missed_commands"]]
                         + [repr(errs[i]) if i in errs else "" for i in self._ids])
        self._f.flush()

    def close(self):
        self._f.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--once", action="store_true", help="print one snapshot as JSON and exit")
    ap.add_argument("--csv", metavar="FILE", help="log max error (and per-agent errors) over time to FILE")
    ap.add_argument("--timeout", type=float, default=None, metavar="S",
                    help="--once: wait at most S s for data (default 10); live: stop after S s (default: never)")
    ap.add_argument("--latched-wait", type=float, default=3.0, metavar="S",
                    help="--once: after the first FormationState, wait up to S s more for the latched "
                         "maneuver and planner status (default 3)")
    ap.add_argument("--rate", type=float, default=2.0, metavar="HZ", help="table refresh rate (default 2)")
    ap.add_argument("--no-clear", action="store_true", help="print each table below the last (default when not a tty)")
    ap.add_argument("--backend", choices=["auto", "rclpy", "cyclonedds"], default="auto")
    a = ap.parse_args(argv)
    if a.rate <= 0:
        ap.error("--rate must be > 0")
    timeout = a.timeout if a.timeout is not None else (10.0 if a.once else 0.0)

    # SIGTERM (e.g. from a launcher) ends the monitor like Ctrl-C does.
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))

    try:
        io = open_backend(a.backend, node_name="formation_monitor")
    except (BackendError, ImportError) as e:
        print(f"formation_monitor: {e}", file=sys.stderr)
        return 2

    view = FormationView()
    log = None
    if a.csv:
        log = CsvLog(a.csv)
        view.on_state_hooks.append(log.row)
    for key, cb in (("state", view.on_state), ("maneuver", view.on_maneuver), ("status", view.on_status)):
        topic, type_name, qos = TOPICS[key]
        io.subscribe(topic, type_name, qos, cb)

    start = time.monotonic()
    rc = 0
    try:
        if a.once:
            deadline = start + timeout
            state_at = None
            while time.monotonic() < deadline:
                io.spin_once(0.05)
                now = time.monotonic()
                if view.state is not None:
                    if state_at is None:
                        state_at = now
                    # Done when the latched topics are there and the maneuver is current (or its
                    # stream has gone quiet: the planner may publish only while it changes).
                    quiet = view.last_wall["maneuver"] is not None and now - view.last_wall["maneuver"] > 0.3
                    if (view.status is not None and view.maneuver is not None
                            and (view.maneuver_caught_up() or quiet)) or now - state_at >= a.latched_wait:
                        break
            snap = view.snapshot()
            snap["backend"] = io.name
            print(json.dumps(snap), flush=True)
            if view.state is None:
                print(f"formation_monitor: no FormationState on /formation/state within {timeout} s",
                      file=sys.stderr)
                rc = 1
        else:
            clear = sys.stdout.isatty() and not a.no_clear
            period = 1.0 / a.rate
            next_draw = start
            while timeout <= 0 or time.monotonic() - start < timeout:
                now = time.monotonic()
                if now >= next_draw:
                    text = view.table(io.name, width=_width())
                    if clear:
                        sys.stdout.write("\x1b[H\x1b[2J" + text + "\n")
                    else:
                        sys.stdout.write(text + "\n\n")
                    sys.stdout.flush()
                    next_draw = now + period
                io.spin_once(min(0.05, max(0.0, next_draw - time.monotonic())))
            if view.state is None:
                print("formation_monitor: no FormationState received", file=sys.stderr)
                rc = 1
    except KeyboardInterrupt:
        pass
    finally:
        if log:
            log.close()
        io.close()
    return rc


def _width():
    try:
        return os.get_terminal_size().columns
    except OSError:
        return 100


if __name__ == "__main__":
    sys.exit(main())
