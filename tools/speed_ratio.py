#!/usr/bin/env python3
"""Our simulator's RK4 step against MuJoCo's on the same URDF, measured side by side (issue 11).

For each robot, `--rounds` rounds; round k runs both benchmarks back to back, ours first in
even rounds and MuJoCo's first in odd ones, so that both see the same load of the shared VM
(whose timings move by ±30 %), and the ratio is formed per round:

* ours: `target/release/smcspo bench --scenario S --json`: `sim_rk4_steps_per_s` (`World::step`
  with RK4, best of 5 × 100,000 steps) and `control_update_ns` (one control cycle of all arms,
  best of 5 replays);
* MuJoCo: `tools/bench_mujoco.py --urdf U PRESET ARGS --json` (RK4 `mj_step`, the model built as
  its docstring says): `steps_per_s`, the median of `--mj-repeats` × `--mj-seconds`; its best
  repetition is shown as well (ours is a best-of figure), and the ratio against that best.

Robots: `paper`, scenario IV on urdf/dual_arm.urdf, MuJoCo preset `dual-arm-home` with the pad
pair `left_ee:0.02:right_ee:0.02`, target ours/MuJoCo ≥ 5; `baxter`, scenario `baxter`
(params/scenarios/baxter.yaml, urdf/baxter/baxter.urdf: example-robot-data's URDF, which is used
from the installed package if the repository copy is missing), MuJoCo preset `baxter` (fingers
and head locked off the arms' paths), targets ratio ≥ 3 and control cycle ≤ 3 µs. A target is
met when the median over the rounds meets it, the ratio taken against MuJoCo's best repetition
(best against best). The exit code is 0 whether met or not, non-zero on
any failure. Build first with `cargo build --release --bins`; run with the project's venv:

    .venv/bin/python tools/speed_ratio.py [--robot paper|baxter] [--rounds 5] [--json]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BAXTER_URDF = "urdf/baxter/baxter.urdf"  # params/scenarios/baxter.yaml, robot.urdf
ERD_BAXTER = "share/example-robot-data/robots/baxter_description/urdf/baxter.urdf"


def fail(msg):
    sys.exit(f"speed_ratio: {msg}")


def baxter_urdf():
    if (ROOT / BAXTER_URDF).is_file():
        return BAXTER_URDF
    try:  # as tests/python/test_robot_models.py finds it
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        fail(f"{BAXTER_URDF} is missing and example-robot-data is not installed")
    for f in dist.files or []:
        if f.as_posix().endswith(ERD_BAXTER):
            return str(dist.locate_file(f))
    fail(f"{BAXTER_URDF} is missing and example-robot-data has no baxter.urdf")


ROBOTS = {
    "paper": dict(scenario="IV", urdf=lambda: "urdf/dual_arm.urdf", ratio=5.0, cycle_ns=None,
                  mj=["--preset", "dual-arm-home", "--contact", "left_ee:0.02:right_ee:0.02"]),
    "baxter": dict(scenario="baxter", urdf=baxter_urdf, ratio=3.0, cycle_ns=3000.0,
                   mj=["--preset", "baxter", "--lock-off-path", "left_gripper,right_gripper"]),
}


def run_json(cmd, what):
    """Run `cmd` from the repository root; its last stdout line parsed as JSON."""
    try:
        p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as e:
        fail(f"{what} failed to run: {e}")
    lines = p.stdout.strip().splitlines()
    if p.returncode != 0 or not lines:
        tail = "\n".join((p.stderr or p.stdout).strip().splitlines()[-10:])
        fail(f"{what} failed (exit {p.returncode}): {' '.join(map(str, cmd))}\n{tail}")
    try:
        return json.loads(lines[-1])
    except json.JSONDecodeError:
        fail(f"{what} printed no JSON as its last line: {lines[-1][:200]}")


def load():
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def measure(name, args, log):
    r = ROBOTS[name]
    urdf = r["urdf"]()
    ours_cmd = [str(args.smcspo), "bench", "--scenario", r["scenario"], "--json"]
    mj_cmd = [args.python, str(ROOT / "tools/bench_mujoco.py"), "--urdf", urdf, *r["mj"],
              "--seconds", str(args.mj_seconds), "--repeats", str(args.mj_repeats),
              "--warmup", str(args.mj_warmup), "--json"]
    log(f"\n== {name}: smcspo bench --scenario {r['scenario']} vs MuJoCo on {urdf}")
    log(f"   ours:   {' '.join(ours_cmd)}")
    log(f"   MuJoCo: {' '.join(mj_cmd)}")
    log(f"   load average before: {load()}")
    log(f"{'round':>5} {'first':>6} {'ours steps/s':>13} {'MuJoCo med':>11} {'MuJoCo best':>12} "
        f"{'ratio':>6} {'vs best':>8} {'cycle ns':>9}")
    rounds = []
    for k in range(args.rounds):
        first = "ours" if k % 2 == 0 else "MuJoCo"
        res = {}
        for who in (("ours", "mj") if first == "ours" else ("mj", "ours")):
            if who == "ours":
                res["ours"] = run_json(ours_cmd, "smcspo bench")
            else:
                res["mj"] = run_json(mj_cmd, "bench_mujoco.py")
        ours, mj = res["ours"], res["mj"]
        if mj.get("problems"):
            fail(f"bench_mujoco.py reports problems: {mj['problems']}")
        row = {"round": k + 1, "first": first,
               "ours_steps_per_s": float(ours["sim_rk4_steps_per_s"]),
               "mujoco_steps_per_s": float(mj["steps_per_s"]),
               "mujoco_best_steps_per_s": float(max(mj["runs"])),
               "control_update_ns": float(ours["control_update_ns"])}
        row["ratio"] = row["ours_steps_per_s"] / row["mujoco_steps_per_s"]
        row["ratio_vs_best"] = row["ours_steps_per_s"] / row["mujoco_best_steps_per_s"]
        rounds.append(row)
        log(f"{k + 1:>5} {first:>6} {row['ours_steps_per_s']:>13,.0f} {row['mujoco_steps_per_s']:>11,.0f} "
            f"{row['mujoco_best_steps_per_s']:>12,.0f} {row['ratio']:>6.2f} {row['ratio_vs_best']:>8.2f} "
            f"{row['control_update_ns']:>9,.0f}")
    ratios = [x["ratio"] for x in rounds]
    cycles = [x["control_update_ns"] for x in rounds]
    out = {"robot": name, "scenario": r["scenario"], "urdf": urdf, "rounds": rounds,
           "ratio_median": statistics.median(ratios), "ratio_min": min(ratios),
           "ratio_vs_best_median": statistics.median(x["ratio_vs_best"] for x in rounds),
           "ratio_target": r["ratio"], "control_update_ns_median": statistics.median(cycles),
           "control_update_ns_max": max(cycles), "control_target_ns": r["cycle_ns"],
           "mujoco": mj.get("mujoco"), "cpu": ours.get("cpu")}
    # Like for like: our best of 5 against MuJoCo's best repetition (its median only flatters us
    # when the load slows some of its repetitions).
    out["ratio_met"] = out["ratio_vs_best_median"] >= r["ratio"]
    met = lambda b: "met" if b else "NOT met"  # noqa: E731
    best_min = min(x["ratio_vs_best"] for x in rounds)
    log(f"ratio ours/MuJoCo's best: median {out['ratio_vs_best_median']:.2f}, min {best_min:.2f} "
        f"(against MuJoCo's median: median {out['ratio_median']:.2f}, min {out['ratio_min']:.2f}); "
        f"target >= {r['ratio']:g}: {met(out['ratio_met'])} (min {met(best_min >= r['ratio'])})")
    cyc = f"control cycle: median {out['control_update_ns_median']:,.0f} ns, max {out['control_update_ns_max']:,.0f} ns"
    if r["cycle_ns"] is not None:
        out["control_met"] = out["control_update_ns_median"] <= r["cycle_ns"]
        cyc += (f"; target <= {r['cycle_ns'] / 1000:g} us: {met(out['control_met'])} "
                f"(max {met(out['control_update_ns_max'] <= r['cycle_ns'])})")
    log(cyc)
    log(f"   load average after: {load()}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", action="append", choices=sorted(ROBOTS),
                    help="robot to measure (repeatable; default: paper and baxter)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds per robot (default 5)")
    ap.add_argument("--mj-seconds", type=float, default=0.8, help="bench_mujoco.py --seconds (default 0.8)")
    ap.add_argument("--mj-repeats", type=int, default=5, help="bench_mujoco.py --repeats (default 5)")
    ap.add_argument("--mj-warmup", type=float, default=0.5, help="bench_mujoco.py --warmup (default 0.5)")
    ap.add_argument("--smcspo", type=Path, default=ROOT / "target/release/smcspo",
                    help="the smcspo binary (default target/release/smcspo)")
    venv = ROOT / ".venv/bin/python"
    ap.add_argument("--python", default=str(venv) if venv.exists() else sys.executable,
                    help="Python with mujoco for bench_mujoco.py (default .venv/bin/python if present)")
    ap.add_argument("--json", action="store_true",
                    help="the table to stderr, one JSON object on stdout as the last line")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")
    if not os.access(args.smcspo, os.X_OK):
        fail(f"{args.smcspo} missing: build it with `cargo build --release --bins`")
    log = (lambda *a: print(*a, file=sys.stderr, flush=True)) if args.json else \
        (lambda *a: print(*a, flush=True))
    log(f"speed_ratio: {os.cpu_count()} CPUs, load average {load()} (1, 5, 15 min)")
    results = [measure(n, args, log) for n in (args.robot or ["paper", "baxter"])]
    log(f"\nload average at the end: {load()}")
    if args.json:
        print(json.dumps({"robots": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
