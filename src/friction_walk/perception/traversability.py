"""What the footstep planner reads from a segmentation model, judged against the labels.

Why a figure of its own: accuracy counts the most likely class, but the planner reads the friction
quantile Q at η, and Q is 0 as soon as the probability on the zero-friction materials (sand, sky,
snow, water, cloth, paper; their p.d.f. is the point mass at 0) reaches 1 - η, whichever of them
holds it. The minimum of Q under a sole (DESIGN.md section 4) then makes one such pixel in a few
hundred enough to rule a sole out. So a model is fit to plan walks from when few traversable pixels
read Q = 0 (``traversable_read_zero``), and safe when few zero-friction pixels read Q > 0
(``untraversable_read_positive``: a pixel the planner might step on). The reliability table of
P0 = P(zero-friction material) says whether those probabilities can be taken at their word.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from friction_walk.materials import NO_LABEL, MaterialTable, load_materials
from friction_walk.perception.friction import DEFAULT_ETA, FrictionMixture, pixel_friction

#: Edges of the reliability table's bins of P0.
P0_EDGES = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 0.9, 1.0)


@dataclass(frozen=True)
class TraversabilityReport:
    eta: float
    n_traversable: int  # labelled pixels of a material with friction > 0
    n_untraversable: int  # labelled pixels of a zero-friction material
    traversable_read_zero: float  # share of the traversable pixels with Q = 0 (NaN without any)
    untraversable_read_positive: float  # share of the zero-friction pixels with Q > 0 (NaN without any)
    # per bin of P0 [lo, hi): pixels, their mean P0, the share of them labelled zero-friction
    bins: tuple[tuple[float, float, int, float, float], ...]

    def to_dict(self) -> dict:
        return {"eta": self.eta, "n_traversable": self.n_traversable, "n_untraversable": self.n_untraversable,
                "traversable_read_zero": self.traversable_read_zero,
                "untraversable_read_positive": self.untraversable_read_positive,
                "p0_reliability": [{"p0": [lo, hi], "pixels": n, "mean_p0": m, "observed_zero": o}
                                   for lo, hi, n, m, o in self.bins]}

    def table(self) -> str:
        """Plain-text summary for the command line."""
        lines = [f"at eta {self.eta:g}: traversable pixels read as friction 0: {self.traversable_read_zero:.4f} "
                 f"(of {self.n_traversable}); zero-friction pixels read as friction > 0: "
                 f"{self.untraversable_read_positive:.4f} (of {self.n_untraversable})",
                 f"{'P(zero-friction) bin':<22} {'pixels':>9} {'mean P0':>8} {'observed':>9}"]
        for lo, hi, n, m, o in self.bins:
            if n:
                lines.append(f"[{lo:.3f}, {hi:.3f}){'':<6} {n:>9} {m:>8.4f} {o:>9.4f}")
        return "\n".join(lines)


@dataclass
class TraversabilityTally:
    """Accumulates the report over batches of (probabilities, labels)."""

    eta: float = DEFAULT_ETA
    materials: MaterialTable = field(default_factory=load_materials)

    def __post_init__(self) -> None:
        self._zero = np.array([not m.traversable for m in self.materials], bool)
        self._mixture = FrictionMixture.from_materials(self.materials)
        self._edges = np.asarray(P0_EDGES)
        n_bins = len(P0_EDGES) - 1
        self._count = np.zeros(n_bins, np.int64)
        self._p0_sum = np.zeros(n_bins)
        self._zero_count = np.zeros(n_bins, np.int64)
        self._trav = self._trav_zero = self._untrav = self._untrav_pos = 0

    def add(self, probs: np.ndarray, labels: np.ndarray) -> None:
        """``probs`` (..., K) class probabilities, ``labels`` (...) class ids (NO_LABEL skipped)."""
        labels = np.asarray(labels)
        if probs.shape[:-1] != labels.shape or probs.shape[-1] != len(self._zero):
            raise ValueError(f"probabilities {probs.shape} do not fit labels {labels.shape} of "
                             f"{len(self._zero)} classes")
        keep = labels != NO_LABEL
        rows, truth = probs[keep], labels[keep].astype(np.int64)
        if not len(truth):
            return
        truly_zero = self._zero[truth]
        read_zero = pixel_friction(rows, self.eta, self._mixture).quantile <= 0.0
        self._trav += int((~truly_zero).sum())
        self._trav_zero += int((read_zero & ~truly_zero).sum())
        self._untrav += int(truly_zero.sum())
        self._untrav_pos += int((~read_zero & truly_zero).sum())
        p0 = np.clip(rows[:, self._zero].sum(-1), 0.0, 1.0)
        b = np.clip(np.searchsorted(self._edges, p0, side="right") - 1, 0, len(self._count) - 1)
        self._count += np.bincount(b, minlength=len(self._count))
        self._p0_sum += np.bincount(b, p0, minlength=len(self._count))
        self._zero_count += np.bincount(b, truly_zero, minlength=len(self._count)).astype(np.int64)

    def report(self) -> TraversabilityReport:
        def share(a: int, n: int) -> float:
            return a / n if n else float("nan")

        bins = tuple((float(lo), float(hi), int(n), share(s, n), share(z, n)) for lo, hi, n, s, z in
                     zip(self._edges[:-1], self._edges[1:], self._count, self._p0_sum, self._zero_count))
        return TraversabilityReport(float(self.eta), self._trav, self._untrav, share(self._trav_zero, self._trav),
                                    share(self._untrav_pos, self._untrav), bins)
