#!/usr/bin/env python3
"""harrier_scenarios: flies the online customization scenarios on the real multi-process
stack (harrier_launch) and writes, per scenario, PNG plots (gnuplot) and a summary, plus
summary.json / summary.csv over all of them.

  forward_flight     the paper's Figures 5 and 6: a 60 s stick profile in forward flight
  damage             F_Xb^max 9 N -> 4 N in forward flight
  forward_failover   the primary planner killed, restarted and made to fail in forward flight
  keep_out           a keep-out circle appearing across the path of the 6 m maneuver
  payload            +15 % mass in hover, not told to any process
  payload_announced  the same payload, told to every process as it is picked up
  cost_change        the x weight / 10, then the horizon halved, during the 6 m maneuver
  bad_changes        each kind of bad change, refused

Only the Python standard library and gnuplot. Everything comes from structured outputs,
never from log text: harrier_launch's traces (truth.csv, command.csv with the reference
tracked, trajectory.csv, planner_status.csv), its summary (launch_summary.json: the owner
changes, owner switches and trajectory mode exits the traces show, from the launcher's trace
analysis) and the console's version summary (versions.json).
"""
import argparse
import csv
import json
import math
import os
import shutil
import statistics
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# name: (launch file, kind of analysis, duration of the short run used by the system test)
SCENARIOS = {
    "forward_flight": ("scenarios/forward_flight/launch.pbtxt", "forward", 25),
    "damage": ("scenarios/forward_damage/launch.pbtxt", "forward", 30),
    "forward_failover": ("scenarios/forward_failover/launch.pbtxt", "forward", 30),
    "keep_out": ("scenarios/keep_out/launch.pbtxt", "hover", 12),
    "payload": ("scenarios/mpc_payload/launch.pbtxt", "hover", 20),
    "payload_announced": ("scenarios/payload_announced/launch.pbtxt", "hover", 20),
    "cost_change": ("scenarios/cost_change/launch.pbtxt", "hover", 12),
    "bad_changes": ("scenarios/bad_changes/launch.pbtxt", "hover", 12),
}
PLANNERS = ("planner_a", "planner_b")
KEEP_OUT = (-2.5, 0.0, 0.3)  # deploy/scenarios/keep_out/console.profile: circle (x, z, r)
PAYLOAD_AT_S = 8.0            # deploy/scenarios/mpc_payload/launch.pbtxt
FXB_BOUNDS = (0.0, 9.0)       # deploy/planner.pbtxt
FZB_BOUNDS = (-3.0, 3.0)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def percentile(values, p):
    if not values:
        return float("nan")
    s = sorted(values)
    k = min(len(s) - 1, max(0, int(math.ceil(p / 100.0 * len(s))) - 1))
    return s[k]


def finite(v):
    return v is not None and isinstance(v, float) and math.isfinite(v)


def clean(v):
    """JSON has no NaN: a number that is not finite becomes null."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [clean(x) for x in v]
    return v


def fly(name, args):
    launch, _, short_s = SCENARIOS[name]
    out = os.path.join(args.out, name)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    cmd = [os.path.join(args.bin, "harrier_launch"), "--config", os.path.join(args.deploy, launch),
           "--trace", out + "/", "--summary-json", os.path.join(out, "launch_summary.json")]
    if args.short:
        cmd += ["--duration", str(short_s)]
    if args.domain is not None:
        cmd += ["--domain", str(args.domain)]
    print(f"== {name}: {' '.join(cmd)}", flush=True)
    with open(os.path.join(out, "launch.log"), "w") as log:
        rc = subprocess.call(cmd, cwd=out, stdout=log, stderr=subprocess.STDOUT)
    return out, rc


class Flight:
    """The traces of one run, aligned: each live truth sample with the newest command."""

    def __init__(self, out):
        self.out = out
        self.summary = json.load(open(os.path.join(out, "launch_summary.json")))
        self.epoch_ns = self.summary.get("trace_epoch_ns", 0)
        truth = [r for r in read_csv(os.path.join(out, "truth.csv")) if r["armed"] == "1"]
        commands = read_csv(os.path.join(out, "command.csv"))
        self.rows = []
        k = 0
        for r in truth:
            t = float(r["t_s"])
            while k + 1 < len(commands) and float(commands[k + 1]["t_rx_s"]) <= t:
                k += 1
            c = commands[k] if commands and float(commands[k]["t_rx_s"]) <= t else None
            row = {key: float(r[key]) for key in ("t_s", "x_m", "z_m", "theta_rad", "x_dot_m_s",
                                                  "z_dot_m_s", "f_xb_n", "f_zb_n")}
            for key in ("x_d_m", "z_d_m", "theta_d_rad", "x_dot_d_mps", "f_xb_d_n", "f_zb_d_n"):
                row[key] = float(c[key]) if c is not None and c.get(key) not in (None, "") else float("nan")
            row["mode"] = int(c["mode"]) if c is not None else -1
            self.rows.append(row)
        self.t0 = self.rows[0]["t_s"] if self.rows else 0.0
        versions = os.path.join(out, "versions.json")
        answers = json.load(open(versions)) if os.path.exists(versions) else {}
        self.versions = answers.get("versions", [])
        self.missions = answers.get("missions", [])  # the console's missions, with each planner's answer
        # What the launcher's trace analysis found (harrier_launch --trace: the summary's traces).
        self.traces = self.summary["traces"]

    def t(self, row):
        return row["t_s"] - self.t0

    def trace_time(self, wall_ns):
        return 1e-9 * (wall_ns - self.epoch_ns) - self.t0

    def owner_changes(self, since_s=-math.inf):
        """The trajectory owner's changes in the commands flown, from since_s on (flight time)."""
        return [c for c in self.traces["owner_changes"] if c["t_s"] - self.t0 >= since_s]

    def owner_switch_gaps_ms(self):
        """Per owner change in the trajectories received: the time since the old owner's last sample."""
        return [s["gap_ms"] for s in self.traces["owner_switches"]]

    def left_trajectory(self):
        """How often the tracker left the planners' trajectory (for hover or the watchdog)."""
        return len(self.traces["trajectory_mode_exits"])

    def forward_solves(self):
        """The planners' solves from the first forward flight plan received on, and the
        horizons of the forward flight plans received.

        Solves: each planner status sample (10 Hz) whose solve count went up, with its last
        solve's status and time. A planner replans forward flight every replan period, so
        each forward solve is one sample; solves the status merged into a later sample are
        counted in `unseen` (their outcome and kind are not on any topic: at the start, the
        last hover solves). Horizons: the owner's plans only (the launcher reads the
        trajectories with exclusive ownership)."""
        plans, seen = [], set()
        for r in read_csv(os.path.join(self.out, "trajectory.csv")):
            if r.get("kind") == "1" and (r["source"], r["t_start_s"]) not in seen:  # keep-alives repeat a plan
                seen.add((r["source"], r["t_start_s"]))
                plans.append(r)
        if not plans:
            return [], [], 0
        since = float(plans[0]["t_rx_s"])
        solves, last, unseen = [], {}, 0
        for st in read_csv(os.path.join(self.out, "planner_status.csv")):
            planner, n = st["planner_id"], int(st["solves"])
            prev = last.get(planner)
            if prev is not None and n < prev:
                prev = 0  # restarted: its count starts again
            if prev is not None and n > prev and float(st["t_rx_s"]) >= since:
                solves.append({"planner": planner, "converged": st["last_status"] == "1",
                               "ms": 1e3 * float(st["last_solve_time_s"])})
                unseen += n - prev - 1
            last[planner] = n
        return solves, [float(r["horizon_s"]) for r in plans], unseen

    def version_latencies(self):
        """Per version: each planner's answer and the time it was sent (trace time)."""
        out = []
        for v in self.versions:
            answers = v.get("answers", {})
            out.append({
                "version": v["version"], "command": v["command"],
                "sent_s": self.trace_time(v["published_ns"]) if "published_ns" in v else float("nan"),
                "answers": {p: answers.get(p) for p in PLANNERS},
            })
        return out


def rms(values):
    values = [v for v in values if math.isfinite(v)]
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")


def wrap(a):
    return math.remainder(a, 2.0 * math.pi)


# ---------------------------------------------------------------------------------------
# Analyses


def analyse_common(f, result):
    result["flight_s"] = f.t(f.rows[-1]) if f.rows else 0.0
    versions = f.version_latencies()
    first_change = min((v["sent_s"] for v in versions if finite(v["sent_s"])), default=math.inf)
    result["owner_changes"] = len(f.owner_changes())
    result["owner_changes_after_first_change"] = len(f.owner_changes(first_change)) if versions else None
    result["tracker_left_trajectory"] = f.left_trajectory()
    result["owner_switch_gaps_ms"] = f.owner_switch_gaps_ms()
    result["versions"] = versions
    result["missions"] = [{"mission_id": m["mission_id"], "command": m["command"],
                           "answers": {p: m["answers"].get(p) for p in PLANNERS}} for m in f.missions]
    # What each process said it had in force (the launcher's summary): states, commands and
    # planner statuses carry the version.
    result["customization_in_force"] = f.summary.get("customization_in_force", {})
    applied = [a["after_ms"] for v in versions for a in v["answers"].values() if a and not a["refused"]]
    refused = [a["after_ms"] for v in versions for a in v["answers"].values() if a and a["refused"]]
    result["applied_latency_ms"] = {"n": len(applied), "p50": statistics.median(applied) if applied else None,
                                    "max": max(applied) if applied else None}
    result["refusal_latency_ms"] = {"n": len(refused), "p50": statistics.median(refused) if refused else None,
                                    "max": max(refused) if refused else None}
    result["unanswered"] = [v["version"] for v in versions for p, a in v["answers"].items() if a is None]


def analyse_forward(f, result, fxb_max_after=None):
    tracking = [r for r in f.rows if r["mode"] == 1 and math.isfinite(r["theta_d_rad"])]
    result["rms_theta_deg"] = math.degrees(rms([wrap(r["theta_rad"] - r["theta_d_rad"]) for r in tracking]))
    result["rms_x_dot_mps"] = rms([r["x_dot_m_s"] - r["x_dot_d_mps"] for r in tracking])
    result["rms_z_m"] = rms([r["z_m"] - r["z_d_m"] for r in tracking])
    result["max_speed_mps"] = max((abs(r["x_dot_m_s"]) for r in f.rows), default=0.0)
    solves, horizons, unseen = f.forward_solves()
    ms = [s["ms"] for s in solves]
    result["forward_solves"] = {"n": len(solves), "converged": sum(s["converged"] for s in solves),
                                "unseen": unseen,
                                "p50_ms": percentile(ms, 50), "p99_ms": percentile(ms, 99),
                                "max_ms": max(ms) if ms else float("nan"),
                                "per_planner": {p: sum(s["planner"] == p for s in solves) for p in PLANNERS},
                                "plans_received": len(horizons),
                                "horizon_s_range": [min(horizons, default=float("nan")),
                                                    max(horizons, default=float("nan"))]}
    if fxb_max_after is not None:
        since_s, limit = fxb_max_after
        after = [r["f_xb_d_n"] for r in f.rows if f.t(r) >= since_s and math.isfinite(r["f_xb_d_n"])]
        result["planned_fxb_max_after_change_n"] = max(after) if after else float("nan")
        result["fxb_limit_after_change_n"] = limit


def analyse_hover(f, result, name):
    rows = f.rows
    if name == "keep_out":
        cx, cz, r = KEEP_OUT
        since = min((v["sent_s"] for v in result["versions"]), default=0.0)
        clear = [math.hypot(row["x_m"] - cx, row["z_m"] - cz) - r for row in rows if f.t(row) >= since]
        result["min_truth_clearance_m"] = min(clear) if clear else float("nan")
        result["entered_region"] = bool(clear) and min(clear) < 0.0
    if name.startswith("payload"):
        late = [row["z_m"] for row in rows if f.t(row) >= PAYLOAD_AT_S + 7.0]
        result["steady_z_offset_mm"] = 1e3 * statistics.mean(late) if late else float("nan")
        peak = max((row["z_m"] for row in rows if f.t(row) >= PAYLOAD_AT_S), default=float("nan"))
        result["sag_cm"] = 1e2 * peak
        out = [f.t(row) for row in rows if f.t(row) >= PAYLOAD_AT_S and abs(row["z_m"]) > 0.01]
        result["within_1cm_after_s"] = (max(out) - PAYLOAD_AT_S) if out else 0.0
    late = [row for row in rows if f.t(row) >= max(0.0, f.t(rows[-1]) - 3.0)] if rows else []
    result["final_x_error_m"] = max((abs(row["x_m"]) for row in late), default=float("nan"))
    result["final_z_error_mm"] = 1e3 * max((abs(row["z_m"]) for row in late), default=float("nan"))


# ---------------------------------------------------------------------------------------
# Plots


GNUPLOT_HEAD = """set terminal pngcairo size 1200,{height} font 'DejaVu Sans,10'
set output '{png}'
set datafile separator ','
set datafile missing 'nan'
set key top right box opaque
set grid
set offsets 0, 0, graph 0.06, graph 0.06
set multiplot layout {rows},1
"""


def write_series(f, path):
    with open(path, "w") as out:
        out.write("t_s,x_m,z_m,theta_deg,x_dot,z_dot,f_xb,f_zb,x_d,z_d,theta_d_deg,x_dot_d,f_xb_d,f_zb_d\n")
        nan = float("nan")
        for r in f.rows:
            # The desired trajectory only where it is tracked (not the hover fallback).
            d = r if r["mode"] == 1 else {k: nan for k in r}
            out.write(",".join(f"{v:.6g}" for v in (
                f.t(r), r["x_m"], r["z_m"], math.degrees(r["theta_rad"]), r["x_dot_m_s"], r["z_dot_m_s"],
                r["f_xb_n"], r["f_zb_n"], d["x_d_m"], d["z_d_m"], math.degrees(d["theta_d_rad"]),
                d["x_dot_d_mps"], d["f_xb_d_n"], d["f_zb_d_n"])) + "\n")


def write_glyphs(f, path, every_s=1.0, length_px=28.0, panel_px=(1100.0, 260.0)):
    """The paper's airfoil glyphs along the path: the body X axis at the pitch, every 1 s,
    scaled so that on the (x, altitude) panel its drawn angle is the pitch itself."""
    xs = [r["x_m"] for r in f.rows] or [0.0]
    zs = [r["z_m"] for r in f.rows] or [0.0]
    span_x = max(max(xs) - min(xs), 1.0)
    span_z = max(max(zs) - min(zs), 0.2)
    m_per_px_x, m_per_px_z = span_x / panel_px[0], span_z / panel_px[1]
    with open(path, "w") as out:
        out.write("x,z,dx,dz\n")
        next_t = 0.0
        for r in f.rows:
            if f.t(r) < next_t:
                continue
            next_t += every_s
            # body X in (x, z down), in pixels then back to metres per axis
            dx = length_px * math.cos(r["theta_rad"]) * m_per_px_x
            dz = -length_px * math.sin(r["theta_rad"]) * m_per_px_z
            out.write(f"{r['x_m'] - 0.5 * dx:.4f},{r['z_m'] - 0.5 * dz:.4f},{dx:.4f},{dz:.4f}\n")


def plot(out, scenario, kind, fxb_limit_change=None):
    if shutil.which("gnuplot") is None:
        print("gnuplot not installed: no PNG plots", file=sys.stderr)
        return []
    data = "series.csv"
    name = scenario.replace("_", " ")  # gnuplot's enhanced text: '_' is a subscript
    pngs = []
    scripts = []
    if kind == "forward":
        change = ""
        fxb_hi = f"{FXB_BOUNDS[1]}"
        if fxb_limit_change is not None:
            t_c, limit = fxb_limit_change
            # In a `using` expression the abscissa is $1 (x is only the plot variable).
            fxb_hi = f"($1 < {t_c:.3f} ? {FXB_BOUNDS[1]} : {limit})"
            change = f"set arrow from {t_c:.3f}, graph 0 to {t_c:.3f}, graph 1 nohead dt 2 lc rgb 'gray40'\n"
        scripts.append(("fig5a", 2, 700, change + f"""
set title '{name}: pitch (Fig. 5a)'
set ylabel 'theta [deg]'
plot '{data}' using 1:11 skip 1 with lines lw 2 lc rgb '#1f77b4' title 'theta desired', \\
     '' using 1:4 skip 1 with lines lc rgb '#d62728' title 'theta actual'
set title 'forward velocity'
set ylabel "x' [m/s]"
set xlabel 't [s]'
plot '{data}' using 1:12 skip 1 with lines lw 2 lc rgb '#1f77b4' title "x' desired", \\
     '' using 1:5 skip 1 with lines lc rgb '#d62728' title "x' actual"
"""))
        scripts.append(("fig5b", 2, 700, change + f"""
set title '{name}: commanded forces (Fig. 5b)'
set ylabel 'F_{{Xb}} [N]'
plot '{data}' using 1:13 skip 1 with lines lw 2 lc rgb '#1f77b4' title 'F_{{Xb}} desired', \\
     '' using 1:7 skip 1 with lines lc rgb '#d62728' title 'F_{{Xb}} applied', \\
     '' using 1:({fxb_hi}) skip 1 with lines dt 2 lc rgb 'black' title 'bounds', \\
     {FXB_BOUNDS[0]} with lines dt 2 lc rgb 'black' notitle
set title 'thrust vectoring force'
set ylabel 'F_{{Zb}} [N]'
set xlabel 't [s]'
plot '{data}' using 1:14 skip 1 with lines lw 2 lc rgb '#1f77b4' title 'F_{{Zb}} desired', \\
     '' using 1:8 skip 1 with lines lc rgb '#d62728' title 'F_{{Zb}} applied', \\
     {FZB_BOUNDS[0]} with lines dt 2 lc rgb 'black' title 'bounds', {FZB_BOUNDS[1]} with lines dt 2 lc rgb 'black' notitle
"""))
        scripts.append(("fig6", 2, 700, f"""
set title '{name}: altitude and x position, pitch drawn along the path (Fig. 6)'
set ylabel 'altitude -z [m]'
set xlabel 'x [m]'
plot '{data}' using 2:(-$3) skip 1 with lines lc rgb '#d62728' title 'actual', \\
     '' using 9:(-$10) skip 1 with lines dt 2 lc rgb '#1f77b4' title 'desired', \\
     'glyphs.csv' using 1:(-$2):3:(-$4) skip 1 with vectors nohead lw 2 lc rgb 'black' title 'airfoil (pitch)'
set title 'altitude'
set ylabel 'altitude -z [m]'
set xlabel 't [s]'
plot '{data}' using 1:(-$10) skip 1 with lines lw 2 lc rgb '#1f77b4' title 'desired', \\
     '' using 1:(-$3) skip 1 with lines lc rgb '#d62728' title 'actual'
"""))
    else:
        region = ""
        if scenario == "keep_out":
            cx, cz, r = KEEP_OUT
            region = (f"set object 1 circle at {cx},{-cz} size {r} fc rgb '#ff9896' fs solid 0.5 border lc rgb 'red'\n"
                      "set size ratio -1\n")
            scripts.append(("path", 1, 500, region + f"""
set title '{name}: path in the (x, altitude) plane, keep-out region shaded'
set xlabel 'x [m]'
set ylabel 'altitude -z [m]'
plot '{data}' using 2:(-$3) skip 1 with lines lw 2 lc rgb '#d62728' title 'actual', \\
     '' using 9:(-$10) skip 1 with lines dt 2 lc rgb '#1f77b4' title 'desired'
"""))
        scripts.append(("response", 3, 900, f"""
set title '{name}: x'
set ylabel 'x [m]'
plot '{data}' using 1:9 skip 1 with lines dt 2 lc rgb '#1f77b4' title 'desired', '' using 1:2 skip 1 with lines lc rgb '#d62728' title 'actual'
set title 'altitude'
set ylabel 'z [mm] (down)'
plot '{data}' using 1:($10*1000) skip 1 with lines dt 2 lc rgb '#1f77b4' title 'desired', '' using 1:($3*1000) skip 1 with lines lc rgb '#d62728' title 'actual'
set title 'inputs'
set ylabel 'force [N]'
set xlabel 't [s]'
plot '{data}' using 1:7 skip 1 with lines lc rgb '#d62728' title 'F_{{Xb}}', '' using 1:8 skip 1 with lines lc rgb '#2ca02c' title 'F_{{Zb}}', \\
     {FXB_BOUNDS[1]} with lines dt 2 lc rgb 'black' title 'F_{{Xb}}^{{max}}', {FZB_BOUNDS[0]} with lines dt 3 lc rgb 'gray30' title 'F_{{Zb}} bounds', {FZB_BOUNDS[1]} with lines dt 3 lc rgb 'gray30' notitle
"""))
    for stem, rows, height, body in scripts:
        png = f"{stem}.png"
        gp = os.path.join(out, f"{stem}.gp")
        with open(gp, "w") as g:
            g.write(GNUPLOT_HEAD.format(height=height, png=png, rows=rows) + body + "unset multiplot\n")
        if subprocess.call(["gnuplot", gp], cwd=out) == 0:
            pngs.append(os.path.join(out, png))
        else:
            print(f"gnuplot failed: {gp}", file=sys.stderr)
    return pngs


# ---------------------------------------------------------------------------------------


def run(name, args):
    if args.analyse_only:
        out = os.path.join(args.out, name)
        rc = json.load(open(os.path.join(out, "launch_summary.json"))).get("exit_code", -1)
    else:
        out, rc = fly(name, args)
    kind = SCENARIOS[name][1]
    result = {"scenario": name, "launch_exit": rc}
    try:
        f = Flight(out)
    except (OSError, ValueError, KeyError, IndexError) as e:
        result["error"] = f"traces unreadable: {e}"
        return result
    if not f.rows:
        result["error"] = "the plant never went live"
        return result
    analyse_common(f, result)
    fxb_change = None
    if name == "damage":
        applied = [v for v in result["versions"] if "fxb_bounds" in v["command"]]
        if applied and finite(applied[0]["sent_s"]):
            answers = [a["after_ms"] for a in applied[0]["answers"].values() if a and not a["refused"]]
            t_c = applied[0]["sent_s"] + 1e-3 * (max(answers) if answers else 0.0)
            fxb_change = (t_c, float(applied[0]["command"].split()[-1]))  # "set fxb_bounds MIN MAX"
    if kind == "forward":
        analyse_forward(f, result, fxb_change)
    else:
        analyse_hover(f, result, name)
    write_series(f, os.path.join(out, "series.csv"))
    write_glyphs(f, os.path.join(out, "glyphs.csv"))
    result["plots"] = [os.path.relpath(p, args.out) for p in plot(out, name, kind, fxb_change)]
    return result


CSV_FIELDS = ["scenario", "launch_exit", "flight_s", "owner_changes",
              "owner_changes_after_first_change", "tracker_left_trajectory",
              "applied_latency_ms.p50", "applied_latency_ms.max", "refusal_latency_ms.p50",
              "refusal_latency_ms.max", "rms_theta_deg", "rms_x_dot_mps", "rms_z_m",
              "forward_solves.n", "forward_solves.converged", "forward_solves.p50_ms",
              "forward_solves.p99_ms", "forward_solves.max_ms", "planned_fxb_max_after_change_n",
              "min_truth_clearance_m", "steady_z_offset_mm", "sag_cm", "within_1cm_after_s",
              "final_x_error_m", "final_z_error_mm"]


def field(result, dotted):
    v = result
    for part in dotted.split("."):
        v = v.get(part) if isinstance(v, dict) else None
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else ""
    return "" if v is None else str(v)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenarios", nargs="*", default=["all"], help="names (default: all)")
    p.add_argument("--bin", default=os.path.join(REPO, "build", "bin"), help="Harrier's binaries")
    p.add_argument("--deploy", default=os.path.join(REPO, "deploy"), help="the launch files")
    p.add_argument("--out", default="scenarios", help="output directory")
    p.add_argument("--domain", type=int, help="DDS domain (default: the launcher's)")
    p.add_argument("--short", action="store_true", help="shortened flights (the system test)")
    p.add_argument("--analyse-only", action="store_true",
                   help="no flights: analyse and plot the traces already in --out")
    args = p.parse_args()
    names = list(SCENARIOS) if args.scenarios == ["all"] else args.scenarios
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        p.error(f"unknown scenario(s) {', '.join(unknown)}; known: {', '.join(SCENARIOS)}")
    if not os.path.exists(os.path.join(args.bin, "harrier_launch")):
        p.error(f"no harrier_launch in {args.bin} (build first, or pass --bin)")
    # The flights and gnuplot run in each scenario's folder: every path absolute.
    args.out, args.bin, args.deploy = (os.path.abspath(d) for d in (args.out, args.bin, args.deploy))
    os.makedirs(args.out, exist_ok=True)
    results = [run(n, args) for n in names]
    with open(os.path.join(args.out, "summary.json"), "w") as out:
        json.dump(clean({"scenarios": results}), out, indent=2)
    with open(os.path.join(args.out, "summary.csv"), "w") as out:
        out.write(",".join(CSV_FIELDS) + "\n")
        for r in results:
            out.write(",".join(field(r, k) for k in CSV_FIELDS) + "\n")
    for r in results:
        line = ", ".join(f"{k} {field(r, k)}" for k in CSV_FIELDS[1:] if field(r, k) != "")
        print(f"{r['scenario']}: {line}" + (f"; ERROR {r['error']}" if "error" in r else ""))
    return 0 if all(r["launch_exit"] == 0 and "error" not in r for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
