"""Pictures of results, for people who would rather look than read numbers (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from friction_walk.sim.standing import StandingReport  # noqa: E402


def plot_standing(report: StandingReport, path: Path) -> None:
    """Pelvis height and sole drift over time while standing."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax1.plot(report.times, 1000.0 * (report.pelvis_height - report.pelvis_height[0]))
    ax1.set_ylabel("pelvis height change [mm]")
    ax1.grid(True, alpha=0.3)
    for side, xy in report.sole_xy.items():
        ax2.plot(report.times, 1000.0 * ((xy - xy[0]) ** 2).sum(axis=1) ** 0.5, label=f"{side}_sole")
    ax2.set_ylabel("sole drift [mm]")
    ax2.set_xlabel("time [s]")
    ax2.legend()
    ax2.grid(True, alpha=0.3)
    fig.suptitle("Standing under joint position control")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
