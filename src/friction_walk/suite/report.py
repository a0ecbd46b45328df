"""The suite's report: success rates with Wilson 95 % intervals per planner and perception on the
feasible scenes, what the planners made of the infeasible ones, the blind robot's slips and
falls, planning time against distance, and the calibration of the executed contacts: the share
whose measured RCOF stayed within the Q the plan counted on, and within the floor's true μ
(``contact_records.calibration``) (``report.md``, ``success.png``, ``planning_time.png``,
``calibration.png``)."""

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
                     "no_plan_on_feasible": sum(not r["plan_found"] for r in feasible),
                     **_calibration_totals(runs)})
    return rows


def _calibration_totals(runs: list[dict]) -> dict:
    keys = ("contacts", "with_quantile", "rcof_within_quantile", "with_true_friction", "rcof_within_true_friction",
            "slipped")
    totals = dict.fromkeys(keys, 0)
    for r in runs:
        for k in keys:
            totals[k] += int((r.get("contact_calibration") or {}).get(k, 0))
    return {f"contacts_{k}" if k != "contacts" else k: v for k, v in totals.items()}


def _share(part: int, whole: int) -> str:
    return "—" if whole == 0 else f"{part / whole:.3f} ({part}/{whole})"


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
        lines += ["", "## Feasible scenes not walked safely", "", "| scene | planner | perception | why | pictures |",
                  "| --- | --- | --- | --- | --- |"]
        for r in failures:
            why = (r["reason"] if not r["plan_found"] else "fell" if r["fell"] else
                   f"slipped {1000 * (r['max_slip_m'] or 0):.0f} mm" if r["slipped"] else "missed the goal")
            lines.append(f"| {r['scene']} | {r['planner']} | {r['perception']} | {why} | {_pictures(r, out)} |")
    crossed = [r for r in suite["runs"] if not r["feasible"] and r["planner"] == "friction" and r["plan_found"]]
    if crossed:
        lines += ["", "## Infeasible scenes the friction-aware planner planned across", "",
                  "| scene | perception | judged | outcome | pictures |", "| --- | --- | --- | --- | --- |"]
        for r in crossed:
            outcome = "safe" if r["safe"] else "fell" if r["fell"] else f"slip {1000 * (r['max_slip_m'] or 0):.0f} mm"
            lines.append(f"| {r['scene']} | {r['perception']} | {r['feasibility_reason']} | {outcome} | "
                         f"{_pictures(r, out)} |")
    lines += ["", "## Executed contacts", "",
              "Per planned stance and foot, the largest measured ‖f_t‖/f_n while the foot carried ≥ 10 % of the "
              "weight, on forces averaged over 20 ms (contact_records.py). Within the true μ = below 95 % of it "
              "(at the cone's edge a contact slides).", "",
              "| planner | perception | contacts | measured RCOF ≤ Q | measured RCOF < true μ | slipped > 5 mm |",
              "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['planner']} | {r['perception']} | {r['contacts']} | "
                     f"{_share(r['contacts_rcof_within_quantile'], r['contacts_with_quantile'])} | "
                     f"{_share(r['contacts_rcof_within_true_friction'], r['contacts_with_true_friction'])} | "
                     f"{_share(r['contacts_slipped'], r['contacts'])} |")
    lines += ["", "![success rates](success.png)", "", "![planning time against distance](planning_time.png)", "",
              "![executed contacts: measured RCOF against Q and true friction](calibration.png)", ""]
    _plots(rows, suite["runs"], out)
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def _pictures(run: dict, out: Path) -> str:
    """Links to a run's pictures that exist under ``out`` (its cloud, plan and the walk's last frame)."""
    folder = Path("runs") / f"{run['scene']}_{run['planner']}_{run['perception']}"
    links = []
    for label, name in (("cloud", "cloud.png"), ("plan", "plan.png"), ("walk", "walk_3.png")):
        if (out / folder / name).exists():
            links.append(f"[{label}]({(folder / name).as_posix()})")
    return " ".join(links)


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
    _calibration_plot(runs, out / "calibration.png")


def _calibration_plot(runs: list[dict], path: Path) -> None:
    """Measured RCOF per executed contact against the Q its plan counted on (friction-aware
    planner) and against the floor's true μ (all): points under the diagonal held."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    for ax, column, title in ((axes[0], 0, "against Q (friction-aware plans)"), (axes[1], 2, "against true μ")):
        slip_label = "slipped > 5 mm"
        for planner, colour in (("friction", "#4c78a8"), ("blind", "#e45756")):
            if column == 0 and planner == "blind":
                continue  # the blind planner's Q is its assumed friction, not a perception
            pts = [(c[column], c[1], c[3]) for r in runs if r["planner"] == planner for c in r.get("contacts", [])
                   if c[column] is not None and c[1] is not None]
            if pts:
                x, y, slipped = (list(v) for v in zip(*pts))
                ax.scatter(x, y, s=6, alpha=0.4, color=colour, label=f"{planner} ({len(pts)})")
                sx = [a for a, sl in zip(x, slipped) if sl]
                sy = [b for b, sl in zip(y, slipped) if sl]
                if sx:
                    ax.scatter(sx, sy, s=20, marker="x", color="k", label=slip_label)
                    slip_label = None
        ax.plot([0, 1.5], [0, 1.5], "k--", lw=0.8)
        ax.set_xlim(0, 1.5)
        ax.set_ylim(0, 1.2)
        ax.set_xlabel("Q" if column == 0 else "true μ under the sole")
        ax.set_title(title, fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    axes[0].set_ylabel("measured RCOF (20 ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
