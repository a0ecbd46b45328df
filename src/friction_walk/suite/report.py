"""The suite's report: success rates with Wilson 95 % intervals per planner and perception on the
feasible scenes, what the planners made of the infeasible ones, the blind robot's slips and
falls, and planning time against distance (``report.md``, ``success.png``, ``planning_time.png``)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % by default); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _groups(runs: list[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = {}
    for r in runs:
        out.setdefault((r["planner"], r["perception"]), []).append(r)
    return out


def summarize(suite: dict) -> list[dict]:
    """Per (planner, perception): the figures of report.md."""
    rows = []
    for (planner, perception), runs in sorted(_groups(suite["runs"]).items()):
        feasible = [r for r in runs if r["feasible"]]
        infeasible = [r for r in runs if not r["feasible"]]
        ok = sum(bool(r["safe"]) for r in feasible)
        lo, hi = wilson_interval(ok, len(feasible))
        rows.append({"planner": planner, "perception": perception, "feasible": len(feasible), "safe": ok,
                     "safe_rate": ok / len(feasible) if feasible else None, "ci95": (lo, hi),
                     "infeasible": len(infeasible),
                     "infeasible_no_plan": sum(not r["plan_found"] and bool(r["reason"]) for r in infeasible),
                     "slipped": sum(bool(r["slipped"]) for r in runs), "fell": sum(bool(r["fell"]) for r in runs),
                     "no_plan_on_feasible": sum(not r["plan_found"] for r in feasible)})
    return rows


def write_report(suite: dict, out: Path | str) -> Path:
    out = Path(out)
    rows = summarize(suite)
    lines = [f"# Suite, seed {suite['seed']}: {len(suite['runs'])} runs", "",
             f"Wet share {suite.get('wet_share', 0.0)}; a scene is feasible when a sole-wide corridor of ground "
             f"whose true μ exceeds {suite.get('slow_step_friction', float('nan')):.3f} (a slow step) connects "
             "start and goal (suite/scenes.py). Safe = reached the goal, no fall, slip < 1 cm.", "",
             "| planner | perception | feasible scenes | safe | rate (95 % CI) | no plan on feasible | "
             "infeasible: no plan, with a reason | slipped (all scenes) | fell (all scenes) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        rate = "—" if r["safe_rate"] is None else f"{r['safe_rate']:.2f} ({r['ci95'][0]:.2f}–{r['ci95'][1]:.2f})"
        lines.append(f"| {r['planner']} | {r['perception']} | {r['feasible']} | {r['safe']} | {rate} | "
                     f"{r['no_plan_on_feasible']} | {r['infeasible_no_plan']} / {r['infeasible']} | {r['slipped']} | "
                     f"{r['fell']} |")
    failures = [r for r in suite["runs"] if r["feasible"] and not r["safe"]]
    if failures:
        lines += ["", "## Feasible scenes not walked safely", "", "| scene | planner | perception | why |",
                  "| --- | --- | --- | --- |"]
        for r in failures:
            why = (r["reason"] if not r["plan_found"] else "fell" if r["fell"] else
                   f"slipped {1000 * (r['max_slip_m'] or 0):.0f} mm" if r["slipped"] else "missed the goal")
            lines.append(f"| {r['scene']} | {r['planner']} | {r['perception']} | {why} |")
    lines += ["", "![success rates](success.png)", "", "![planning time against distance](planning_time.png)", ""]
    _plots(rows, suite["runs"], out)
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def _plots(rows: list[dict], runs: list[dict], out: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    labels = [f"{r['planner']}\n{r['perception']}" for r in rows]
    rates = [r["safe_rate"] or 0.0 for r in rows]
    err = [[rate - r["ci95"][0] for rate, r in zip(rates, rows)], [r["ci95"][1] - rate for rate, r in zip(rates, rows)]]
    ax.bar(range(len(rows)), rates, yerr=err, capsize=4, color="#4c78a8")
    ax.set_xticks(range(len(rows)), labels)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("safe on feasible scenes")
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for (planner, perception), marker in zip(sorted({(r["planner"], r["perception"]) for r in runs}), "osx^"):
        pts = [(r["distance_m"], r["planning_time_s"]) for r in runs if r["planner"] == planner
               and r["perception"] == perception and r["planning_time_s"] is not None and r["distance_m"] is not None]
        if pts:
            ax.scatter(*zip(*pts), marker=marker, label=f"{planner}, {perception}")
    ax.set_xlabel("start to goal [m]")
    ax.set_ylabel("footstep planning [s]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "planning_time.png", dpi=100)
    plt.close(fig)
