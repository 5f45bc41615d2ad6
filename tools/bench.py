#!/usr/bin/env python3
"""The benchmark behind tools/bench.sh (runs inside the private network namespace).

Every run is `launch_scripts/run_example.sh --no-build --release` (`--debug` for a --bin of a debug
build) with its summary.json; while it
runs, a sampler reads /proc for every process started from the binary folder (CPU seconds, RSS).
CPU % of a process = its CPU seconds over the run's steady window / the window's length (100 % =
one core); the window is the world's simulated run minus its first 5 s and last 1 s (realtime:
the `duration` seconds of wall before the world exits), so startup, discovery and shutdown are
not counted (they were, over the process's life, before).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HZ = os.sysconf("SC_CLK_TCK")


def cpu_stat():
    """The aggregate `cpu` line of /proc/stat (user nice system idle iowait irq softirq steal ...)."""
    with open("/proc/stat") as f:
        return [int(x) for x in f.readline().split()[1:]]


def uptime():
    with open("/proc/uptime") as f:
        return float(f.read().split()[0])


class Sampler(threading.Thread):
    """Last /proc sample of every process whose executable lies in `bindir`."""

    def __init__(self, bindir):
        super().__init__(daemon=True)
        self.bindir = os.path.realpath(bindir)
        self.procs = {}
        self.stop_ev = threading.Event()

    def name_of(self, pid):
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = f.read().split(b"\0")
        argv = [a.decode(errors="replace") for a in argv if a]
        exe = os.path.basename(argv[0])
        ns = next((a.split(":=", 1)[1] for a in argv if a.startswith("__ns:=")), "")
        if exe in ("agent_node", "leader_node") and ns:
            return ("leader" if exe == "leader_node" else "agent") + ns.replace("/agent", "")
        return exe.replace("_node", "")

    def sample(self):
        now = uptime()
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                exe = os.path.realpath(f"/proc/{pid}/exe")
                if not exe.startswith(self.bindir + "/"):
                    continue
                with open(f"/proc/{pid}/stat") as f:
                    st = f.read()
                rest = st[st.rfind(")") + 2:].split()
                cpu = (int(rest[11]) + int(rest[12])) / HZ
                start = int(rest[19]) / HZ
                rss = hwm = 0
                with open(f"/proc/{pid}/status") as f:
                    for line in f:
                        if line.startswith("VmRSS:"):
                            rss = int(line.split()[1])
                        elif line.startswith("VmHWM:"):
                            hwm = int(line.split()[1])
                name = self.procs.get(pid, {}).get("name") or self.name_of(pid)
                prev = self.procs.get(pid, {})
                series = prev.get("series", [])
                series.append((now, cpu))
                self.procs[pid] = {"name": name, "cpu_s": cpu, "life_s": max(now - start, 1e-3), "rss_kb": rss, "hwm_kb": hwm,
                                   "series": series, "last_seen": now}
            except (OSError, ValueError, IndexError):
                continue

    def run(self):
        while not self.stop_ev.is_set():
            self.sample()
            self.stop_ev.wait(0.5)

    def result(self, active_s=None):
        """CPU % per process over the steady window: the `active_s` seconds before the world's
        last sample, minus the first 5 s and the last 1 s (whole life when unknown)."""
        world_end = max((p["last_seen"] for p in self.procs.values() if p["name"] == "world"), default=None)
        out = {}
        for p in self.procs.values():
            pct = 100.0 * p["cpu_s"] / p["life_s"]
            if active_s and world_end and active_s > 8:
                a, b = world_end - active_s + 5.0, world_end - 1.0
                inside = [(t, c) for t, c in p["series"] if a <= t <= b]
                if len(inside) >= 2 and inside[-1][0] - inside[0][0] > 1.0:
                    pct = 100.0 * (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0])
            out[p["name"]] = {"cpu_pct": pct, "rss_mb": p["rss_kb"] / 1024.0, "hwm_mb": p["hwm_kb"] / 1024.0}
        return out


def run_example(args, bindir, out, formation, mode, rate, timing, duration=None, extra=(), target_dir=None, env_extra=None):
    profile = ["--release"] if os.path.basename(bindir.rstrip("/")) == "release" else ["--debug"]
    cmd = ["bash", os.path.join(ROOT, "launch_scripts/run_example.sh"), "--no-build", *profile, "--quiet",
           "--formation", formation, "--mode", mode, "--rate", str(rate), "--out", out, "--seed", "7"]
    if timing:
        cmd += ["--timing", timing]
    if duration:
        cmd += ["--duration", str(duration)]
    cmd += list(extra)
    env = dict(os.environ)
    env["CARGO_TARGET_DIR"] = target_dir or os.path.dirname(bindir)
    env["ROS_DOMAIN_ID"] = str(args.domain)
    env.update(env_extra or {})
    sampler = Sampler(bindir)
    sampler.start()
    t0 = time.time()
    r = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sampler.stop_ev.set()
    sampler.join()
    if r.returncode != 0:
        print(f"bench: run failed: {' '.join(cmd)}\n{r.stdout[-3000:]}", file=sys.stderr)
        return None
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    # realtime: the world's loop runs `duration` s of wall (rtf 1) before it exits
    s["_procs"] = sampler.result(float(s.get("duration", 45.0)) if mode == "realtime" else None)
    s["_msgs"] = follower_messages(out)
    s["_wall"] = time.time() - t0
    return s


def follower_messages(out):
    """Mean DDS samples a follower received and published over its run, from the closing lines
    (`messages received R, published P`; /clock not counted): None for builds without them."""
    got = []
    logs = os.path.join(out, "logs")
    for name in sorted(os.listdir(logs)) if os.path.isdir(logs) else []:
        if not name.startswith("agent_"):
            continue
        with open(os.path.join(logs, name), errors="replace") as f:
            for line in f:
                if "stopping;" in line and "messages received " in line:
                    part = line.split("messages received ", 1)[1]
                    r, rest = part.split(",", 1)
                    p = rest.split("published ", 1)[1].split(" ", 1)[0]
                    got.append((int(r), int(p)))
    if not got:
        return None
    return (statistics.mean(r for r, _ in got), statistics.mean(p for _, p in got))


def reference(bindir, formation, rate, out):
    sj = os.path.join(out, "summary.json")
    if not os.path.exists(sj):
        subprocess.run([os.path.join(bindir, "formation"), "simulate", formation, "--rate", str(rate), "--seed", "7", "--no-plots", "--out", out],
                       check=True, stdout=subprocess.DEVNULL)
    with open(sj) as f:
        j = json.load(f)
    # the max error over the window, and at the end (a reference whose own window error is large,
    # as the gen_chain chain's attitude wrap at 39.2 s, is compared at the end: docs/DESIGN.md)
    return {"window": j["max_error_window"], "end": (j.get("error_at") or {}).get("end")}


def agents_of(formation):
    with open(formation) as f:
        return sum(1 for line in f if line.strip().startswith("- { id:"))


def row(label, s, n, ref, rate):
    if s is None:
        return {"run": label, "failed": True}
    procs = s["_procs"]
    agent = [v for k, v in procs.items() if k.startswith("agent_") or k.startswith("leader_")]
    steps = max(s.get("steps_recorded", 1), 1)
    lat = s.get("latency_ms") or {}
    err = s.get("max_error_window")
    end = (s.get("error_at") or {}).get("end")
    ref, ref_end = ref["window"], ref["end"]
    return {
        "run": label,
        "agents": n,
        "rate": rate,
        "timing": s.get("timing", "reactive (baseline)"),
        "err": err,
        "ref": ref,
        "ratio": (err / ref) if (err is not None and ref) else None,
        "err_end": end,
        "ratio_end": (end / ref_end) if (end is not None and ref_end) else None,
        "missed": s.get("missed_deadlines", 0),
        "missed_pct": 100.0 * s.get("missed_deadlines", 0) / (steps * n),
        "p50": lat.get("p50"),
        "p99": lat.get("p99"),
        "cpu_agent": statistics.mean(a["cpu_pct"] for a in agent) if agent else None,
        "cpu_world": procs.get("world", {}).get("cpu_pct"),
        "cpu_total": sum(v["cpu_pct"] for v in procs.values()),
        "rss_agent": max((a["hwm_mb"] for a in agent), default=None),
        "msgs_in": s["_msgs"][0] / steps if s.get("_msgs") else None,
        "msgs_out": s["_msgs"][1] / steps if s.get("_msgs") else None,
        "rss_world": procs.get("world", {}).get("hwm_mb"),
        "ticks_per_s": steps / s["wall_time_s"] if s.get("wall_time_s") else None,
        "noise": (s.get("noise_pos", 0), s.get("noise_yaw", 0)),
    }


def steal_pct(a, b):
    """The hypervisor's steal between two /proc/stat samples, % of all CPU time."""
    d = [y - x for x, y in zip(a, b)]
    return 100.0 * d[7] / max(sum(d[:8]), 1) if len(d) > 7 else 0.0


# the figures of a repeated row that are reported as median and worst (the largest)
SPREAD = ("missed_pct", "ratio", "p99", "err", "ratio_end")


def combine(runs):
    """One row of a repeated run: the first run's fields, the medians of every number, and for
    `SPREAD` the worst run too (`<key>_worst`); a failed run counts and is named."""
    ok = [r for r in runs if not r.get("failed")]
    if not ok:
        return dict(runs[0], runs=len(runs), failed_runs=len(runs))
    out = dict(ok[0])
    for k, v in ok[0].items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            vals = [r[k] for r in ok if r.get(k) is not None]
            if vals:
                out[k] = statistics.median(vals)
                if k in SPREAD:
                    out[k + "_worst"] = max(vals)
    out["runs"] = len(runs)
    out["failed_runs"] = len(runs) - len(ok)
    out["steal_max"] = max(r.get("steal", 0.0) for r in runs)
    out["per_run"] = [{k: r.get(k) for k in SPREAD + ("missed", "steal", "timing", "err_end")} for r in runs]
    return out


def fmt(v, f="{:.3g}"):
    return "–" if v is None else f.format(v)


def pingpong(bindir, args, best_effort):
    exe = os.path.join(bindir, "pingpong")
    if not os.path.exists(exe):
        return None
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain + 1))
    pong = subprocess.Popen([exe, "pong"] + (["best_effort"] if best_effort else []), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        r = subprocess.run([exe, "ping", "100", "2000"] + (["best_effort"] if best_effort else []), env=env, capture_output=True, text=True, timeout=120)
        line = [l for l in r.stdout.splitlines() if l.startswith("{")]
        return json.loads(line[-1]) if line else None
    except subprocess.TimeoutExpired:
        return None
    finally:
        pong.terminate()
        pong.wait()


def ddsperf():
    """Cyclone DDS ddsperf round trip at 100 Hz (Debian cyclonedds-tools), µs: (median, p99)."""
    exe = "/usr/bin/ddsperf"
    if not os.path.exists(exe):
        return None
    pong = subprocess.Popen([exe, "-D", "14", "pong"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        r = subprocess.run([exe, "-D", "12", "ping", "100Hz"], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        return None
    finally:
        pong.terminate()
        pong.wait()
    # lines like: "... ping 10s  rtt mean 101us min 60us 50% 95us 90% ... 99% 180us max ..."
    meds, p99s = [], []
    for line in r.stdout.splitlines():
        if "50%" in line and "99%" in line:
            toks = line.replace("us", "").split()
            try:
                meds.append(float(toks[toks.index("50%") + 1]))
                p99s.append(float(toks[toks.index("99%") + 1]))
            except (ValueError, IndexError):
                pass
    if not meds:
        return {"raw": r.stdout[-500:]}
    return {"rtt_p50_us": statistics.median(meds), "rtt_p99_us": max(p99s), "one_way_p50_us": statistics.median(meds) / 2}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", default=os.path.join(ROOT, "out/bench"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-doc", action="store_true")
    ap.add_argument("--baseline-bin")
    ap.add_argument("--baseline-rev")
    ap.add_argument("--baseline-timing", default="reactive", help="timing of the baseline rows (reactive: what every revision has)")
    ap.add_argument("--domain", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of every realtime row (their median and worst are reported; lockstep rows run once)")
    ap.add_argument("--sweep", action="store_true", help="run the rate sweep even with --only")
    ap.add_argument("--no-floors", action="store_true", help="skip the ping-pong and ddsperf floors")
    ap.add_argument("--secure-bin", help="the nodes built with the cargo feature security (e.g. target/secure/debug, "
                    "with --bin target/debug for the open rows of the same profile): adds the secured rows (--secure)")
    ap.add_argument("--only", help="'|'-separated row labels: run only those rows (no rate sweep)")
    args = ap.parse_args()
    out = os.path.abspath(args.out)
    os.makedirs(os.path.join(out, "formations"), exist_ok=True)
    load0 = os.getloadavg()
    stat0 = cpu_stat()
    paper = os.path.join(ROOT, "config/paper_example.yaml")
    forms = {"paper": paper}
    if not args.quick:
        for n in (21, 51):
            f = os.path.join(out, "formations", f"chain{n}.yaml")
            gen = subprocess.run([os.path.join(args.bin, "formation"), "generate", str(n), "--seed", "1", "--out", f], capture_output=True)
            if gen.returncode != 0:  # until `formation generate` exists
                subprocess.run([sys.executable, os.path.join(ROOT, "tools/gen_chain.py"), str(n), "--seed", "1", "--out", f], check=True)
            forms[f"chain{n}"] = f
        # long dual-entry paths (issue 21): the sweep's critical path is 29 hops; nominal yaws 0.1 rad
        # apart, so no edge's target relative attitude passes +-pi (with the default 0.4 three do,
        # and the wrapped measurement spins agents at random times: docs/DESIGN.md)
        f = os.path.join(out, "formations", "gen_chain21.yaml")
        subprocess.run([sys.executable, os.path.join(ROOT, "tools/gen_chain.py"), "21", "--seed", "1", "--yaw-step", "0.1",
                        "--out", f], check=True)
        forms["gen_chain21"] = f
    rows = []
    results = {}

    def go(label, form, mode, rate, timing, duration=None, extra=(), bindir=None, target_dir=None, env_extra=None):
        if args.only and label not in args.only.split("|"):
            return None
        bindir = bindir or args.bin
        ref = reference(args.bin, forms[form], rate, os.path.join(out, "ref", f"{form}-{rate}"))
        runs = []
        for i in range(args.repeat if mode == "realtime" else 1):
            # (no '#' in the folder name: a ROS parameter value is YAML, where " #" starts a comment)
            d = os.path.join(out, label if i == 0 else f"{label} run {i + 1}")
            print(f"== {label}" + (f" (run {i + 1} of {args.repeat})" if mode == "realtime" and args.repeat > 1 else ""), flush=True)
            st0 = cpu_stat()
            s = run_example(args, bindir, d, forms[form], mode, rate, timing, duration, extra, target_dir, env_extra)
            r = row(label, s, agents_of(forms[form]), ref, rate)
            r["steal"] = steal_pct(st0, cpu_stat())
            runs.append(r)
        r = combine(runs)
        rows.append(r)
        results[label] = r
        return r

    noise = ("--noise-pos", "0.01", "--noise-yaw", str(0.5 * 3.141592653589793 / 180))
    rel = ("--loop-qos", "reliable")
    be = ("--loop-qos", "best_effort")
    # pipelined: the realtime default of run_example.sh (two ticks ahead); predictive: one tick ahead
    go("paper rt 100 Hz pipelined (default)", "paper", "realtime", 100, "pipelined")
    go("paper rt 100 Hz predictive", "paper", "realtime", 100, "predictive")
    go("paper rt 100 Hz pipelined, best-effort readers", "paper", "realtime", 100, "pipelined", extra=be)
    go("paper rt 100 Hz reactive, reliable (as before)", "paper", "realtime", 100, "reactive", extra=rel)
    go("paper rt 100 Hz pipelined, pinned (FORMATION_PIN=1)", "paper", "realtime", 100, "pipelined", env_extra={"FORMATION_PIN": "1"})
    go("paper rt 200 Hz pipelined", "paper", "realtime", 200, "pipelined")
    go("paper rt 200 Hz predictive", "paper", "realtime", 200, "predictive")
    go("paper rt 100 Hz pipelined, noise", "paper", "realtime", 100, "pipelined", extra=noise)
    go("paper rt 100 Hz predictive, noise", "paper", "realtime", 100, "predictive", extra=noise)
    go("paper rt 100 Hz reactive, noise", "paper", "realtime", 100, "reactive", extra=noise)
    if args.secure_bin:  # DDS Security (issue 20): the cost of authentication and encryption
        go("paper rt 100 Hz pipelined, secured (--secure)", "paper", "realtime", 100, "pipelined", extra=("--secure",),
           bindir=args.secure_bin, target_dir=os.path.dirname(os.path.abspath(args.secure_bin)))
    go("paper lockstep pipelined", "paper", "lockstep", 100, "pipelined")
    go("paper lockstep predictive", "paper", "lockstep", 100, "predictive")
    go("paper lockstep reactive", "paper", "lockstep", 100, "reactive")
    if args.baseline_bin:
        go(f"paper rt 100 Hz, before ({args.baseline_rev})", "paper", "realtime", 100, args.baseline_timing,
           bindir=args.baseline_bin, target_dir=os.path.dirname(args.baseline_bin))
    if not args.quick:
        go("21 agents rt 100 Hz pipelined", "chain21", "realtime", 100, "pipelined")
        go("21 agents rt 100 Hz predictive", "chain21", "realtime", 100, "predictive")
        go("21 agents rt 100 Hz reactive, reliable (as before)", "chain21", "realtime", 100, "reactive", extra=rel)
        if args.baseline_bin:
            go(f"21 agents rt 100 Hz, before ({args.baseline_rev})", "chain21", "realtime", 100, args.baseline_timing,
               bindir=args.baseline_bin, target_dir=os.path.dirname(args.baseline_bin))
        go("21 agents (gen_chain) rt 100 Hz auto", "gen_chain21", "realtime", 100, "auto")
        go("51 agents rt 100 Hz pipelined", "chain51", "realtime", 100, "pipelined")
        go("21 agents lockstep pipelined", "chain21", "lockstep", 100, "pipelined", duration=20)
        go("51 agents lockstep pipelined", "chain51", "lockstep", 100, "pipelined", duration=20)
    # the highest rate with < 1 % missed ticks (pipelined, the realtime default; 10 s runs)
    sweep = {}
    if not args.quick and (args.sweep or not args.only):
        plan = {"paper": [100, 200, 400, 800], "chain21": [50, 100, 200, 400], "chain51": [25, 50, 100, 200]}
        for form, rates in plan.items():
            best = None
            for rate in rates:
                label = f"sweep {form} {rate} Hz"
                print(f"== {label}", flush=True)
                s = run_example(args, args.bin, os.path.join(out, label.replace(" ", "_")), forms[form], "realtime", rate, "pipelined", 10)
                r = row(label, s, agents_of(forms[form]), None, rate)
                sweep.setdefault(form, []).append((rate, r.get("missed_pct")))
                if r.get("failed") or r["missed_pct"] >= 1.0:
                    break
                best = rate
            sweep[form + "_max"] = best
    pp = {} if args.no_floors else {"reliable": pingpong(args.bin, args, False), "best_effort": pingpong(args.bin, args, True)}
    dp = None if args.no_floors else ddsperf()
    # per-hop: the loop's sense->act chain has about `hops` sequential messages
    
    load1 = os.getloadavg()
    stat1 = cpu_stat()
    steal = steal_pct(stat0, stat1)

    head = ("| run | agents | Hz | timing | runs | max err 40–45 s | centralized ref | ratio | missed ticks | "
            "sense→act p50 / p99 ms | CPU/agent % | CPU world % | CPU all % | peak RSS/agent MB | "
            "msgs in / out per follower tick | lockstep ticks/s | steal % (max) |")
    lines = [head, "|" + "---|" * 17]

    def worst(r, k, f):
        w = r.get(k + "_worst")
        return f" (worst {fmt(w, f)})" if r.get("runs", 1) > 1 and w is not None else ""

    for r in rows:
        if r.get("failed"):
            lines.append(f"| {r['run']} | failed |" + " |" * 15)
            continue
        failed = f", {r['failed_runs']} failed" if r.get("failed_runs") else ""
        lines.append(
            f"| {r['run']} | {r['agents']} | {r['rate']} | {r['timing']} | {r.get('runs', 1)}{failed} | {fmt(r['err'])} | {fmt(r['ref'])} | "
            f"{fmt(r['ratio'], '{:.3f}')}{worst(r, 'ratio', '{:.3f}')}; at the end {fmt(r.get('ratio_end'), '{:.3f}')}{worst(r, 'ratio_end', '{:.3f}')} | "
            f"{r['missed']:.0f} ({r['missed_pct']:.2f} %){worst(r, 'missed_pct', '{:.2f} %')} | "
            f"{fmt(r['p50'], '{:.2f}')} / {fmt(r['p99'], '{:.2f}')}{worst(r, 'p99', '{:.2f}')} | {fmt(r['cpu_agent'], '{:.1f}')} | "
            f"{fmt(r['cpu_world'], '{:.1f}')} | {fmt(r['cpu_total'], '{:.0f}')} | {fmt(r['rss_agent'], '{:.1f}')} | "
            f"{fmt(r.get('msgs_in'), '{:.2f}')} / {fmt(r.get('msgs_out'), '{:.2f}')} | "
            f"{fmt(r['ticks_per_s'], '{:.0f}') if 'lockstep' in r['run'] else '–'} | "
            f"{fmt(r.get('steal'), '{:.2f}')} ({fmt(r.get('steal_max'), '{:.2f}')}) |")
    table = "\n".join(lines)
    extra = []
    for form in ("paper", "chain21", "chain51"):
        if form in sweep:
            pts = ", ".join(f"{rate} Hz: {fmt(m, '{:.2f}')} %" for rate, m in sweep[form])
            extra.append(f"- {form}: highest rate with < 1 % missed ticks (10 s, pipelined): **{sweep.get(form + '_max')} Hz** ({pts})")
    for k, v in pp.items():
        if v:
            extra.append(f"- raw ros2-client ping-pong ({k}, 100 Hz, SweepMessage): one way p50 {v['one_way_us']['p50']:.0f} µs, p99 {v['one_way_us']['p99']:.0f} µs, {v['lost']} lost of {v['samples'] + v['lost']}")
    if dp and "one_way_p50_us" in dp:
        extra.append(f"- Cyclone DDS ddsperf (ping 100Hz / pong): round trip p50 {dp['rtt_p50_us']:.0f} µs (one way ≈ {dp['one_way_p50_us']:.0f} µs), p99 ≤ {dp['rtt_p99_us']:.0f} µs")
    elif dp:
        extra.append(f"- ddsperf output not parsed: {dp.get('raw', '')!r}")
    env = (f"{os.cpu_count()} CPUs; load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end; "
           f"CPU steal (time the hypervisor gave to other guests, /proc/stat) {steal:.1f} % of the run")
    print()
    print(table)
    print()
    print("\n".join(extra))
    print(f"\n({env})")
    with open(os.path.join(out, "bench.json"), "w") as f:
        json.dump({"rows": rows, "sweep": sweep, "pingpong": pp, "ddsperf": dp, "load": [load0, load1]}, f, indent=1, default=str)
    if not args.no_doc:
        doc = os.path.join(ROOT, "docs/BENCHMARKS.md")
        with open(doc, "w") as f:
            f.write(DOC_HEAD)
            f.write(f"Machine: {env}.\n\n")
            f.write(table + "\n\n" + "\n".join(extra) + "\n\n" + DOC_TAIL)
        print(f"wrote {doc}")


DOC_HEAD = """# Benchmarks

Written by `bash tools/bench.sh` (release build; every run `launch_scripts/run_example.sh
--mode realtime|lockstep --release`, seed 7, inside a private network namespace). Every realtime
row is run `--repeat` times (default 3): its figures are the medians, with the worst run in
parentheses (missed ticks, error ratio, p99), and the hypervisor's steal over each run (median and
max) in the last column; lockstep rows run once (they are deterministic). Columns: max
error over 40–45 s against the centralized sampled reference at the same rate (`formation simulate
--rate R`, exact M_ff solve, zero-order hold); missed ticks = agent-ticks whose command was not in
by its deadline (of ticks × agents); sense→act = the world's sensor publication to the arrival of
the command computed from it; CPU % of one core over the steady part of the run (5 s after the start to 1 s before the end;
lockstep: the process's life), mean over the agent
(leader and follower) processes; peak RSS = VmHWM. Generated formations: chained DEPs
(`formation generate N --seed 1`, or `tools/gen_chain.py` until it exists) with the paper's
maneuver. Noise: Gaussian, 1 cm on x, y and 0.5° on the yaw of every relative measurement
(world_node `noise_pos`, `noise_yaw`).

"""

DOC_TAIL = """Per hop: the sense→act chain of the paper example is about ten sequential messages (world →
leader 2 → 3 → 4 → 5 (β) → 4 → 3 (velocity) → 8 → 9 (β) → 8 → world), so the p50 above divided by
ten is the loop's per-hop latency, to set beside the ping-pong and ddsperf floors.

Where the CPU goes (measured by hand on this machine, paper example, realtime 100 Hz):
- `perf record -F 2000 -g -p PID` on agent 4 for 10 s: 62 % of the samples are in the kernel,
  39 % in `finish_task_switch` alone (context switches: epoll waits in RustDDS's participant
  thread, eventfd wake-ups between it and the node's tokio thread, wake-up preemption on
  `sendto`); no user-space symbol above 1.3 % (malloc); the control law is under 1 %.
- Context switches (`voluntary_ctxt_switches` of `/proc/PID/task/*/status` over 5 s): agent 4's
  tokio thread 586/s, its RustDDS participant thread 891/s (+403 involuntary): about 19 a tick.
  The world's four threads: about 59 a tick.
- The raw ros2-client floor: the `pingpong` pong process spends 0.20 s of CPU on 1,000 echoes
  (one receive + one publish each): ≈ 100 µs of CPU a message on this VM. Before issue 7's
  interface changes a follower handled ten DDS samples a tick (in: `/clock`, two relative
  measurements, four sweep messages; out: two sweep messages and `cmd_vel_stamped`). Now: one
  `RelativeStates` message with both measurements (`/agent_k/relative`), and one sweep topic per
  kind (`sweep/velocity`, `sweep/beta`), to which a follower subscribes only where it uses the
  kind (`FollowerStep::sweep_inputs`): three or four samples in besides `/clock`, three out — the
  "msgs in / out per follower tick" column counts them from each follower's closing line.
- What one sample fewer saved (A/B, realtime 50 Hz, 20 s, three runs each alternating, medians of
  `tools/bench.py`'s CPU sampling): the bundled measurements, follower 5.5 → 5.2 % CPU, world
  16.0 → 14.9 %. About 5 % per sample removed: the cost is not proportional to the samples.
- RustDDS 0.15.1 piggybacks a HEARTBEAT with the final flag clear on every reliable DATA
  (`src/rtps/writer.rs`, `FragmentationIter`) and its reader answers each such HEARTBEAT with an
  ACKNACK at once (`src/rtps/reader.rs`, `handle_heartbeat_msg`): one ACKNACK datagram back per
  sample per reliable reader. Built once with the final flag set on the piggybacked heartbeats (a
  reader then answers only a gap or the periodic heartbeat) — an experiment, not shipped: agent
  4's RustDDS thread had 2245 voluntary context switches in 5 s against 2282, and four A/B pairs
  at 50 Hz gave follower CPU 5.7 against 5.3 % (within the noise). Best-effort in-loop readers
  (no ACKNACK at all, `--loop-qos best_effort`): 5.4 against 5.2 % in three pairs. The ACKNACK
  traffic is not the wall.
- Whole-run CPU (earlier stop): the watchdog sleeping until its deadline instead of polling at
  four times per timeout (80 Hz at 100 Hz control): 0.92× (kept).
- Startup: before `startup_settle` most missed ticks of a realtime run fell in its first 5 s
  (272, 159, 88, 26, 3 agent-ticks in seconds 0–4 of one run; `missed_per_second` in
  summary.json) while the participants were still discovering each other's parameter services,
  rosout and sweep endpoints. The world now waits 2 s (`startup_settle`) after its sensors matched
  before tick 0; the next run had no miss in its first 5 s.

Missed ticks, predictive against pipelined: with `predictive` each step's sweep (about ten
sequential messages, p99 5–8 ms) must finish within the one period between the measurement of
t_k and t_{k+1}; the misses came in bursts for all agents at once (a scheduling hiccup of a shared
process). `pipelined` starts the step-(k+2) sweep from the measurement of t_k, so a sweep has two
periods. Same runs of this table: paper 100 Hz 0.28 % → 0.00 %, 200 Hz 3.37 % → 0.27 %,
21 agents 4.59 % → 0.18 %; the noise-free error is the reference's, and with noise it is the
same as predictive's (a two-step predictor: the correction of a measurement acts a tick later).
A planner publishing two ticks ahead alone does not help (A/B, 200 Hz, three runs each:
935/886/1105 against 1018/782/1052 missed): the planner was not on the critical path.

Beyond the samples removed, the way past the wall: `/clock` at a lower rate with the
measurement as the tick (−1 sample a tick, an interface change not made: a use_sim_time node's
time would be coarse between clock messages); a DDS whose writer sends from the caller's thread
(the Cyclone `ddsperf` floor above); or several agents per process (DDS only at the edges), which
gives up "every agent its own process".

Timings depend on the machine's load: compare rows of one run of the benchmark only. On a VM the
hypervisor's steal time (in the "Machine" line) takes CPU from the run: realtime rows miss ticks
that an idle host would not.
"""

if __name__ == "__main__":
    main()
