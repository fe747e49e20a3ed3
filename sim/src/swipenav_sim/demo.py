# SPDX-License-Identifier: MIT
"""swipenav-demo-fig5: the paper's Figure 5 through the lockstep SIL, and
the two navigation modes beyond it (docs/navigation.md).

Runs sim/scenarios/fig5_constant.toml (w_o = 1.0 throughout, the paper's
conventional method, dotted), sim/scenarios/fig5_gesture.toml (w_o lowered
to 0.2 from 5 s to 7 s by SetWeights frames, as the gesture daemon sends them,
solid), and the same square in robust and auto mode (fig5_robust.toml,
fig5_auto.toml) through the SIL; then a hard scene (hard_wall_gap.toml: a
wall with one gap off the line) in paper, robust and auto mode. Writes

* OUT/fig5.png: (a) the four paths with the square, robot moving left to
  right; (b) the robot's active w_o over time (read back from the trace:
  auto's is the robot's own choice);
* OUT/hard_scene.png: the hard scene's three paths;
* OUT/summary.json: {runs: {...}, hard_scene: {...}, claims: {...}} with
  path_length_m, time_to_goal_s, reached_goal, min_clearance_m (body
  clearance: the firmware's default body radius, 0.2 m), final_error_m;
* a table on stdout.

Exit status 0 when every claim holds (the paper's: both paper runs reach the
goal, neither touches the square, the gesture path is shorter; robust and
auto reach the goal above the 0.05 m clearance floor; auto is no longer than
the gesture run and keeps its clearance target; on the hard scene paper does
not reach the goal and robust and auto do), 1 when one fails, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .engines import EngineRun, run_engine  # noqa: E402
from .errors import SilError, SimInputError  # noqa: E402
from .metrics import RunMetrics, body_radius_m, compute_metrics  # noqa: E402
from .params import DEFAULT_CONFIG_HEADER, DEFAULT_PLANT_FILE, REPO_ROOT, read_plant_file  # noqa: E402
from .plot import draw_obstacles  # noqa: E402
from .scenario import NAV_DEFAULTS, Scenario, compile_scenario, final_goal, load_scenario, obstacle_intervals  # noqa: E402

import dataclasses  # noqa: E402

log = logging.getLogger("swipenav-demo-fig5")

SCENARIO_DIR = REPO_ROOT / "sim" / "scenarios"
RUNS = {"constant": "fig5_constant.toml", "gesture": "fig5_gesture.toml",
        "robust": "fig5_robust.toml", "auto": "fig5_auto.toml"}
HARD_SCENE = "hard_wall_gap.toml"
HARD_MODES = ("paper", "robust", "auto")
STYLE = {"constant": (":", "tab:blue", 2.0), "gesture": ("-", "tab:red", 1.6),
         "robust": ("--", "tab:green", 1.6), "auto": ("-.", "tab:purple", 1.6), "paper": (":", "tab:blue", 2.0)}
LABEL = {"constant": "paper, conventional (w_o = 1.0)", "gesture": "paper, proposed (gesture)",
         "robust": "robust", "auto": "auto (w_o set by the robot)", "paper": "paper"}


def _clear_ok(m: RunMetrics, floor: float) -> bool:
    return m.min_clearance_m is not None and m.min_clearance_m >= floor


def check_claims(m: dict[str, RunMetrics], hard: dict[str, RunMetrics] | None = None,
                 margin_m: float = float(NAV_DEFAULTS["clearance_margin"]),
                 target_m: float = float(NAV_DEFAULTS["clearance_target"])) -> dict[str, bool]:
    """The paper's Figure 5 claims and the navigation modes' claims, as
    booleans. Clearances are body clearances ("touches": <= 0)."""
    c, g = m["constant"], m["gesture"]
    claims = {
        "both_reach_goal": c.reached_goal and g.reached_goal,
        "neither_touches_square": all(x.min_clearance_m is not None and x.min_clearance_m > 0.0 for x in (c, g)),
        "gesture_path_shorter": g.path_length_m < c.path_length_m,
    }
    if "robust" in m and "auto" in m:
        r, a = m["robust"], m["auto"]
        claims["robust_and_auto_reach_goal"] = r.reached_goal and a.reached_goal
        claims["robust_and_auto_keep_the_floor"] = _clear_ok(r, margin_m) and _clear_ok(a, margin_m)
        claims["auto_no_longer_than_gesture"] = a.path_length_m <= g.path_length_m
        claims["auto_keeps_its_target"] = _clear_ok(a, target_m - 0.01)
    if hard is not None:
        claims["hard_scene_paper_does_not_reach"] = not hard["paper"].reached_goal
        claims["hard_scene_robust_and_auto_reach"] = all(
            hard[k].reached_goal and _clear_ok(hard[k], margin_m) for k in ("robust", "auto"))
    return claims


def plot_fig5(path: Path, sc: Scenario, runs: dict[str, EngineRun]) -> None:
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7.5, 7.0), gridspec_kw={"height_ratios": [1.5, 1]})
    draw_obstacles(ax, obstacle_intervals(sc))
    for k, run in runs.items():
        ls, col, lw = STYLE[k]
        ax.plot(run.trace.col("x_true_m"), run.trace.col("y_true_m"), ls, color=col, lw=lw, label=LABEL[k])
    ax.plot(*sc.start[:2], "ko", ms=5)
    ax.annotate("start", sc.start[:2], textcoords="offset points", xytext=(0, -14), ha="center", fontsize=8)
    ax.plot(*sc.goal, "k*", ms=10)
    ax.annotate("goal", sc.goal, textcoords="offset points", xytext=(0, -14), ha="center", fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) robot paths (SIL, fixed-point firmware)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    for k, run in runs.items():
        ls, col, lw = STYLE[k]
        bx.plot(run.trace.col("t_s"), run.trace.col("w_o"), ls, color=col, lw=lw, label=LABEL[k])
    bx.set_xlabel("t [s]")
    bx.set_ylabel("w_o")
    bx.set_ylim(0.0, 1.2)
    bx.set_title("(b) repulsive weight w_o applied by the robot")
    bx.grid(True, alpha=0.3)
    bx.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_hard(path: Path, sc: Scenario, runs: dict[str, EngineRun]) -> None:
    fig, ax = plt.subplots(1, 1, figsize=(7.5, 5.0))
    draw_obstacles(ax, obstacle_intervals(sc))
    for k, run in runs.items():
        ls, col, lw = STYLE[k]
        ax.plot(run.trace.col("x_true_m"), run.trace.col("y_true_m"), ls, color=col, lw=lw, label=LABEL[k])
    ax.plot(*sc.start[:2], "ko", ms=5)
    ax.plot(*sc.goal, "k*", ms=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{sc.name}: {sc.description}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _fmt(v: float | bool | None, spec: str = ".3f") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return format(v, spec)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="swipenav-demo-fig5", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--out", type=Path, default=REPO_ROOT / "build" / "demo",
                    help="output directory for fig5.png, summary.json and the traces (default: %(default)s)")
    ap.add_argument("--sil", type=Path, default=None,
                    help="SIL binary (default: $SWIPENAV_SIL, else build/sim/swipenav-sil)")
    ap.add_argument("--plant", type=Path, default=DEFAULT_PLANT_FILE, help="plant file (default: %(default)s)")
    ap.add_argument("--scenario-dir", type=Path, default=SCENARIO_DIR,
                    help="where fig5_constant.toml and fig5_gesture.toml are (default: %(default)s)")
    ap.add_argument("--engine", choices=["sil", "reference"], default="sil",
                    help="run the SIL (default) or the float reference model")
    ap.add_argument("--config-header", type=Path, default=DEFAULT_CONFIG_HEADER,
                    help="firmware configuration header for the reference model (default: %(default)s)")
    ap.add_argument("--robot-radius", type=float, default=None, metavar="M",
                    help="body radius [m] subtracted from the clearance; 'touches' means clearance <= 0 "
                         "after subtracting it (default: the scenario's [robot] body_radius, else the "
                         "firmware's 0.2 m)")
    ap.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(name)s: %(levelname)s: %(message)s")
    try:
        keys = read_plant_file(args.plant)
        scen = {k: load_scenario(args.scenario_dir / f, keys) for k, f in RUNS.items()}
        hard_base = load_scenario(args.scenario_dir / HARD_SCENE, keys)
        hard_scen = {k: dataclasses.replace(hard_base, follow_mode=k) for k in HARD_MODES}

        def run_all(scenarios: dict[str, Scenario], base: Path) -> tuple[dict[str, EngineRun], dict[str, RunMetrics]]:
            runs: dict[str, EngineRun] = {}
            metrics: dict[str, RunMetrics] = {}
            for k, sc in scenarios.items():
                out = base / k
                compiled = compile_scenario(sc, out)
                runs[k] = run_engine(args.engine, compiled, out, plant_file=args.plant,
                                     config_header=args.config_header, sil=args.sil)
                radius = body_radius_m(sc) if args.robot_radius is None else args.robot_radius
                metrics[k] = compute_metrics(runs[k].trace, obstacle_intervals(sc), final_goal(sc),
                                             robot_radius_m=radius)
            return runs, metrics

        runs, metrics = run_all(scen, args.out)
        hard_runs, hard_metrics = run_all(hard_scen, args.out / "hard")
    except SimInputError as exc:
        print(f"swipenav-demo-fig5: {exc}", file=sys.stderr)
        return 2
    except SilError as exc:
        print(f"swipenav-demo-fig5: {exc}", file=sys.stderr)
        return 1
    claims = check_claims(metrics, hard_metrics)
    args.out.mkdir(parents=True, exist_ok=True)
    plot_fig5(args.out / "fig5.png", scen["gesture"], runs)
    plot_hard(args.out / "hard_scene.png", hard_base, hard_runs)
    summary = {
        "engine": args.engine,
        "runs": {k: {**m.as_dict(), "scenario": scen[k].name, "trace": str(runs[k].trace_path)}
                 for k, m in metrics.items()},
        "hard_scene": {k: {**m.as_dict(), "scenario": hard_base.name, "follow_mode": k,
                           "trace": str(hard_runs[k].trace_path)} for k, m in hard_metrics.items()},
        "path_length_change_rel": metrics["gesture"].path_length_m / metrics["constant"].path_length_m - 1.0,
        "claims": claims,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    rows = [("run", "path [m]", "time to goal [s]", "reached", "min body clearance [m]", "final error [m]")]
    for k, m in [*metrics.items(), *((f"hard/{k}", m) for k, m in hard_metrics.items())]:
        rows.append((k, _fmt(m.path_length_m), _fmt(m.time_to_goal_s, ".2f"), _fmt(m.reached_goal),
                     _fmt(m.min_clearance_m), _fmt(m.final_error_m, ".4f")))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for n, r in enumerate(rows):
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
        if n == 0:
            print("  ".join("-" * w for w in widths))
    print(f"gesture path vs constant: {100 * summary['path_length_change_rel']:+.1f} %")
    for name, ok in claims.items():
        print(f"claim {name}: {'holds' if ok else 'FAILS'}")
    print(f"written: {args.out / 'fig5.png'}, {args.out / 'hard_scene.png'}, {args.out / 'summary.json'}")
    return 0 if all(claims.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
