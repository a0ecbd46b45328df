"""A Bayesian friction memory: what executed steps say about μ, per material and per place
(issue 21; the paper's conclusion: friction distributions "could also be learned over time with
locomotion experience").

**Model.** μ lives on a fixed grid over [0, ``MU_MAX``]. Each material starts from its table
p.d.f. (config/materials.yaml, a normal truncated at 0); a point mass at 0 (water, cloth, ...)
stays one: no step is ever planned there, and the table says nothing can hold on it.

**Evidence.** An executed contact gives its largest sustained measured ratio r = ‖f_t‖/f_n while
loaded (``contact_records``) and whether the sole slipped. The ratio is measured with noise
σ (``noise``, default 0.03: force sensing and the 20 ms average), so a demand d ~ N(r, σ) met μ:
- held without slip: P(held | μ) = P(d ≤ μ) = Φ((μ - r)/σ) (μ ≥ r, softly);
- slipped: P(slip | μ) = 1 - Φ((μ - r)/σ) (μ ≤ r, softly).
Both are censored observations; the update is exact on the grid, no Gaussian approximation.

**Two levels.**
- *Per material, across places* (the paper's "learned over time"): a contact on a sole whose
  class mixture is w counts w_m of an observation for class m (its likelihood to the power w_m).
  At this level a contact may come from a place unlike its material (wet, dirty): its likelihood
  is the robust (1-ε)·L(μ) + ε·L̄, L̄ its mean over the grid (ε = ``outlier_share``, 0.2). A few
  slips on one wet patch of ceramic barely move ceramic; the same evidence from place after place
  does.
- *Per place*: the 5 cm cells (``place_size``) of the map. A cell's prior is the mixture of the
  materials' table p.d.f.s under the map's class probabilities there (model H0, "like its
  material"), or, with probability ε, uniform on the grid (H1, "unlike it": wet, oily). The table,
  not the material posteriors: then each level is one exact Bayesian update, monotone in its
  evidence (a prior that itself moves with the evidence is not), and planning takes the lower of
  the two. Its evidence is the
  contacts at and near it, each at the weight k(d)·BC: k(d) = exp(-d²/2ℓ²) of the distance d from
  the cell to the nearest cell the sole touched (ℓ = ``spread``, 0.1 m, cut at 3ℓ; a sole's own
  cells have d = 0), and BC the Bhattacharyya coefficient of the cell's class probabilities and
  the contact's (ground that looks different learns nothing from it).
  A likelihood to a power below 1 is a tempered one: a slip says that ground nearby that looks
  the same is likely wet too, as wet patches are larger than a sole. The cell's posterior is exact
  under the two-hypothesis prior. The planner reads it at the level α at which the prior's
  α-quantile *is* the material's (1-η)-quantile μ_q, α = (1-ε)(1-η) + ε·μ_q/MU_MAX: the planner
  already plans on the material quantile everywhere it has not stepped, so an untouched place
  reads exactly that, and evidence moves it from there. At a fixed level the quantile is monotone
  in the evidence (a held step's likelihood rises with μ, a slip's falls: the posterior is
  stochastically larger or smaller), so no held step ever lowers a place and no slip raises it.
  A place where steps held keeps its material's quantile or more; a place that slipped where its
  material would not becomes "unlike it", its quantile below what slipped there. A wet patch,
  which looks like its dry material, drags its own places down without dragging the material
  everywhere.

**Planning** reads the (1-η)-quantile of the posterior: of the sole's mixture of material
posteriors (the sole-mixture rule of DESIGN.md section 4; ``planning_materials``), and, where
experience lowered a place below what the map alone says, that place's quantile as a cap on the
friction of any sole over it (``friction_caps``: caps only lower friction, so the planner's
heuristics stay admissible).

**Persistence** is a versioned ``.npz`` of the raw observations (no pickles): the posteriors are
recomputed from them, so a file written with one noise setting can be read with another.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.special import log_ndtr

from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable, load_materials

#: the μ grid's upper end and size (steps of 0.0025)
MU_MAX = 2.0
GRID_SIZE = 801
#: the file format's version
VERSION = 1


def footstep_key(contact: dict) -> tuple:
    """Which footstep an executed contact (a ``result.json`` contact) belongs to: the foot and its
    planned pose. A sole that stays down through several stances is one footstep."""
    return (contact["foot"], round(contact["x"], 4), round(contact["y"], 4), round(contact["yaw"], 4))


class FrictionMemoryError(FrictionWalkError):
    """A memory file that cannot be read (missing, malformed, another version or material table)."""


@dataclass(frozen=True)
class ContactObservation:
    """One executed contact, as the memory takes it."""

    ratio: float  # largest sustained measured ‖f_t‖/f_n while loaded
    slipped: bool
    probabilities: np.ndarray  # (K,) class mixture under the sole (sums to 1)
    places: tuple[tuple[int, int], ...] = ()  # the place cells the sole touched

    def __post_init__(self) -> None:
        p = np.asarray(self.probabilities, dtype=float)
        if not np.isfinite(self.ratio) or self.ratio < 0 or p.ndim != 1 or not np.all(p >= 0) or p.sum() <= 0:
            raise FrictionMemoryError(f"a contact observation needs a finite ratio >= 0 and class probabilities "
                                      f">= 0 with a positive sum, got ratio {self.ratio} and {p.shape} probabilities")


def _log_prior(materials: MaterialTable, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, G) log prior density per material on the grid, and the mask of point masses at 0."""
    means, stds = materials.means, materials.stds
    point = stds <= 0
    out = np.full((len(materials), len(grid)), -np.inf)
    for k in np.flatnonzero(~point):
        out[k] = -0.5 * ((grid - means[k]) / stds[k]) ** 2
    for k in np.flatnonzero(point):
        out[k, int(np.argmin(np.abs(grid - means[k])))] = 0.0
    return out, point


def _normalized(log_density: np.ndarray) -> np.ndarray:
    """Probabilities on the grid (rows sum to 1) from unnormalized log densities."""
    top = np.max(log_density, axis=-1, keepdims=True)
    p = np.exp(log_density - np.where(np.isfinite(top), top, 0.0))
    return p / p.sum(axis=-1, keepdims=True)


def _grid_quantiles(p: np.ndarray, grid: np.ndarray, level) -> np.ndarray:
    """``grid_quantile`` per row of (C, G) ``p`` (``level``: one, or one per row)."""
    c = np.cumsum(p, axis=1)
    level = np.broadcast_to(np.asarray(level, np.float64), (len(p),))[:, None]
    idx = (c < level * c[:, -1:] - 1e-12).sum(axis=1)
    return grid[np.minimum(idx, len(grid) - 1)]


def grid_quantile(p: np.ndarray, grid: np.ndarray, level: float) -> float:
    """The ``level``-quantile of the distribution with probabilities ``p`` on ``grid``: the lowest
    grid value whose cumulative probability reaches the level (conservative for a lower bound)."""
    return float(_grid_quantiles(np.asarray(p)[None, :], grid, level)[0])


class FrictionMemory:
    """Material and place posteriors over μ from contact observations (the module docstring)."""

    def __init__(self, materials: MaterialTable | None = None, noise: float = 0.03, place_size: float = 0.05,
                 outlier_share: float = 0.2, spread: float = 0.1) -> None:
        if not noise > 0 or not place_size > 0 or not spread > 0 or not 0.0 <= outlier_share < 1.0:
            raise FrictionMemoryError(f"noise, place size and spread must be positive and the outlier share in "
                                      f"[0, 1), got {noise}, {place_size}, {spread} and {outlier_share}")
        self.materials = materials or load_materials()
        self.noise, self.place_size, self.outlier_share = float(noise), float(place_size), float(outlier_share)
        self.spread = float(spread)
        self.grid = np.linspace(0.0, MU_MAX, GRID_SIZE)
        self._log_prior, self._point = _log_prior(self.materials, self.grid)
        self._table = _normalized(self._log_prior)  # (K, G) the table's p.d.f.s on the grid
        self.observations: list[ContactObservation] = []
        self._cache: np.ndarray | None = None

    def copy(self) -> "FrictionMemory":
        """The memory as it is now (the observations list copied): what a plan reads while new
        footsteps keep coming in on another thread."""
        out = FrictionMemory(self.materials, self.noise, self.place_size, self.outlier_share, self.spread)
        out.observations = list(self.observations)
        return out

    # -- evidence ---------------------------------------------------------------------------------
    def place_of(self, x: float, y: float) -> tuple[int, int]:
        """The place cell of a map point."""
        return int(np.floor(x / self.place_size)), int(np.floor(y / self.place_size))

    def observe(self, obs: ContactObservation) -> None:
        if len(obs.probabilities) != len(self.materials):
            raise FrictionMemoryError(f"{len(obs.probabilities)} class probabilities for {len(self.materials)} materials")
        self.observations.append(obs)
        self._cache = None

    def log_likelihood(self, obs: ContactObservation) -> np.ndarray:
        """log P(observation | μ) on the grid (the censored likelihood of the module docstring)."""
        z = (self.grid - obs.ratio) / self.noise
        return log_ndtr(-z) if obs.slipped else log_ndtr(z)

    def robust_log_likelihood(self, obs: ContactObservation) -> np.ndarray:
        """The material level's likelihood: the contact may come from a place unlike its material."""
        like = np.exp(self.log_likelihood(obs))
        eps = self.outlier_share
        return np.log((1.0 - eps) * like + eps * like.mean())

    def _weights(self, obs: ContactObservation) -> np.ndarray:
        p = np.asarray(obs.probabilities, dtype=float)
        return p / p.sum()

    def _material_log(self) -> np.ndarray:
        """(K, G) log posteriors of the materials from every observation."""
        if self._cache is not None:
            return self._cache
        out = self._log_prior.copy()
        for obs in self.observations:
            w = self._weights(obs)
            learn = (w > 0) & ~self._point
            if learn.any():
                out[learn] += w[learn, None] * self.robust_log_likelihood(obs)[None, :]
        self._cache = out
        return out

    # -- what planning reads ----------------------------------------------------------------------
    def material_posterior(self, material: str) -> np.ndarray:
        """The material's posterior probabilities on ``grid``."""
        return _normalized(self._material_log()[self.materials.by_name(material).id])

    def mixture_posterior(self, probabilities: np.ndarray) -> np.ndarray:
        """The mixture of the material posteriors under class probabilities (a sole's mixture)."""
        w = np.asarray(probabilities, dtype=float)
        w = w / w.sum()
        return w @ _normalized(self._material_log())

    def cell_posteriors(self, cells: np.ndarray, probabilities: np.ndarray,
                        weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per place cell (C, 2) integer indices with the map's (C, K) class probabilities there:
        its posterior (C, G), the prior it started from (C, G), both with the ε of "unlike its
        material", and the prior without it (C, G): the module docstring. ``weights``: the (C, O)
        ``evidence_weights`` if known."""
        cells = np.asarray(cells, np.float64).reshape(-1, 2)
        probs = np.asarray(probabilities, np.float64).reshape(len(cells), -1)
        probs = probs / np.maximum(probs.sum(axis=1, keepdims=True), 1e-300)
        like_material = probs @ self._table  # (C, G)
        eps = self.outlier_share
        prior = (1.0 - eps) * like_material + eps / like_material.shape[1]
        weights = self.evidence_weights(cells, probs) if weights is None else weights  # (C, O)
        if not weights.any():
            return prior, prior, like_material
        lls = np.stack([self.log_likelihood(o) for o in self.observations])  # (O, G)
        log_post = np.log(np.maximum(prior, 1e-300)) + weights @ lls  # the tempered evidence
        return _normalized(log_post), prior, like_material

    def evidence_weights(self, cells: np.ndarray, probabilities: np.ndarray | None) -> np.ndarray:
        """(C, O) weight of each observation's evidence at each cell: k(d)·BC (module docstring);
        ``probabilities`` None: the cells' looks are unknown, BC = 1."""
        cells = np.asarray(cells, np.float64).reshape(-1, 2)
        out = np.zeros((len(cells), len(self.observations)))
        cut = 3.0 * self.spread
        for j, obs in enumerate(self.observations):
            if not obs.places:
                continue
            d = np.sqrt(((cells[:, None, :] - np.asarray(obs.places, np.float64)[None, :, :]) ** 2).sum(-1)).min(axis=1)
            d *= self.place_size
            k = np.where(d <= cut, np.exp(-0.5 * (d / self.spread) ** 2), 0.0)
            if probabilities is not None:
                k = k * np.sqrt(np.maximum(probabilities, 0.0) * self._weights(obs)[None, :]).sum(axis=1)
            out[:, j] = k
        return out

    def place_posterior(self, place: tuple[int, int], probabilities: np.ndarray) -> np.ndarray:
        """A place's posterior (``cell_posteriors`` for one cell)."""
        return self.cell_posteriors(np.array([place]), np.asarray(probabilities, float)[None, :])[0][0]

    def learned_places(self) -> set[tuple[int, int]]:
        """The cells some sole touched."""
        return set(self.touched_places())

    def touched_places(self) -> dict[tuple[int, int], bool]:
        """The cells some sole touched, each with whether a sole slipped there."""
        out: dict[tuple[int, int], bool] = {}
        for obs in self.observations:
            for place in obs.places:
                out[place] = out.get(place, False) or obs.slipped
        return out

    def quantile(self, probabilities: np.ndarray, eta: float, places: tuple[tuple[int, int], ...] = ()) -> float:
        """The friction a planner may count on under a sole with class mixture ``probabilities``
        over the place cells ``places``: the (1-η)-quantile of the mixture of material posteriors,
        lowered to a place's own quantile where experience put it lower (``friction_caps``)."""
        q = grid_quantile(self.mixture_posterior(probabilities), self.grid, 1.0 - eta)
        if places:
            probs = np.repeat(np.asarray(probabilities, float)[None, :], len(places), axis=0)
            q = min(q, float(self._caps(np.asarray(places), probs, eta).min()))
        return q

    def _caps(self, cells: np.ndarray, probabilities: np.ndarray, eta: float,
              weights: np.ndarray | None = None) -> np.ndarray:
        """Per cell: its quantile at the level α of the module docstring where evidence lowered it
        below its material's, else inf."""
        post, prior, like_material = self.cell_posteriors(cells, probabilities, weights)
        q_material = _grid_quantiles(like_material, self.grid, 1.0 - eta)
        idx = np.minimum(np.searchsorted(self.grid, q_material), len(self.grid) - 1)
        alpha = np.cumsum(prior, axis=1)[np.arange(len(idx)), idx]  # the prior's CDF at the material quantile
        q_post = _grid_quantiles(post, self.grid, alpha)
        q_prior = _grid_quantiles(prior, self.grid, alpha)
        return np.where(q_post < q_prior, q_post, np.inf)

    def friction_caps(self, xy: np.ndarray, probabilities: np.ndarray | None, eta: float) -> np.ndarray:
        """Per map point (N, 2) with its (N, K) class probabilities (None: unknown looks): the most
        friction a sole over it may read, where experience lowered its place below what the map
        alone says (inf elsewhere). The planner's terrain takes the least cap under a sole
        (planning/terrain.py). Points are grouped by place cell (their mean probabilities), and only
        cells within reach of some contact's evidence are computed."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        out = np.full(len(xy), np.inf)
        if not self.observations or not len(xy):
            return out
        touched = np.array(sorted(self.learned_places()), np.float64).reshape(-1, 2)
        if not len(touched):
            return out
        cell = np.floor(xy / self.place_size).astype(np.int64)
        reach = 3.0 * self.spread / self.place_size + 1.0
        lo, hi = touched.min(axis=0) - reach, touched.max(axis=0) + reach
        near = np.flatnonzero(((cell >= lo) & (cell <= hi)).all(axis=1))
        if not len(near):
            return out
        cells, inverse = np.unique(cell[near], axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        k = len(self.materials)
        if probabilities is None:
            probs = np.ones((len(cells), k))
        else:
            p = np.asarray(probabilities, np.float64).reshape(-1, k)[near]
            p = np.where(np.isfinite(p), np.maximum(p, 0.0), 0.0)
            probs = np.zeros((len(cells), k))
            np.add.at(probs, inverse, p)
        probs = probs / np.maximum(probs.sum(axis=1, keepdims=True), 1e-300)
        weights = self.evidence_weights(cells, None if probabilities is None else probs)
        reached = weights.any(axis=1)
        caps = np.full(len(cells), np.inf)
        if reached.any():
            caps[reached] = self._caps(cells[reached], probs[reached], eta, weights[reached])
        out[near] = caps[inverse]
        return out

    def cloud_caps(self, cloud, eta: float):
        """(the cloud's points with data, their ``friction_caps``) of a FrictionCloud: what the
        pictures of the memory draw over a map."""
        flat = cloud.flat_valid() if cloud.organized else cloud
        probs = None if flat.probabilities is None else flat.probabilities.astype(np.float64)
        return flat, self.friction_caps(flat.xyz[:, :2].astype(np.float64), probs, eta)

    def planning_materials(self, eta: float) -> MaterialTable:
        """The materials table the planner believes after what was learned: per material with
        evidence, the normal with the posterior's mean whose (1-η)-quantile is the posterior's
        (exact for a sole on one material; a sole's mixture of classes is then approximate). The
        planner's terrain and oracle take friction as normals per class (DESIGN.md section 4);
        learned places reach the planner as ``friction_caps``."""
        from dataclasses import replace

        from scipy.stats import norm

        if not self.observations:
            return self.materials
        z = float(norm.ppf(eta))
        out = []
        log = self._material_log()
        for m in self.materials:
            if self._point[m.id] or np.allclose(log[m.id], self._log_prior[m.id]):
                out.append(m)
                continue
            p = _normalized(log[m.id])
            mean = float(p @ self.grid)
            q = grid_quantile(p, self.grid, 1.0 - eta)
            out.append(replace(m, friction_mean=mean, friction_std=max(mean - q, 0.0) / z))
        return MaterialTable(tuple(out))

    def places_under(self, x: float, y: float, yaw: float, sole: tuple[float, float]) -> tuple[tuple[int, int], ...]:
        """The place cells a sole rectangle covers (sampled every centimetre)."""
        u, v = np.meshgrid(np.arange(-sole[0] / 2, sole[0] / 2 + 1e-9, 0.01), np.arange(-sole[1] / 2, sole[1] / 2 + 1e-9, 0.01))
        c, s = np.cos(yaw), np.sin(yaw)
        px, py = x + c * u - s * v, y + s * u + c * v
        cells = {(int(a), int(b)) for a, b in zip(np.floor(px.ravel() / self.place_size), np.floor(py.ravel() / self.place_size))}
        return tuple(sorted(cells))

    def observe_contacts(self, contacts: list[dict], sole: tuple[float, float]) -> int:
        """Add the executed contacts of a run (``result.json``'s ``contacts``), one observation per
        footstep: a sole that stays down through several stances held (or slipped at) the largest
        of their ratios, which is one piece of evidence, not several. Footsteps without a class
        mixture (the map saw nothing there) are left out. Returns how many were added."""
        steps: dict[tuple, dict] = {}
        for c in contacts:
            if c.get("probabilities") is None or c.get("measured_rcof") is None:
                continue
            key = footstep_key(c)
            seen = steps.get(key)
            if seen is None:
                steps[key] = dict(c)
            else:
                seen["measured_rcof"] = max(seen["measured_rcof"], c["measured_rcof"])
                seen["slipped"] = bool(seen["slipped"] or c["slipped"])
        for c in steps.values():
            self.observe(ContactObservation(float(c["measured_rcof"]), bool(c["slipped"]),
                                            np.asarray(c["probabilities"], float),
                                            self.places_under(c["x"], c["y"], c["yaw"], sole)))
        return len(steps)

    # -- persistence ------------------------------------------------------------------------------
    def save(self, path: Path | str) -> Path:
        """The observations and the settings, as a versioned .npz (no pickles)."""
        import os

        path = Path(path)
        n = len(self.observations)
        k = len(self.materials)
        places = [(i, px, py) for i, o in enumerate(self.observations) for px, py in o.places]
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        arrays = dict(
            version=np.array(VERSION), materials=np.array(self.materials.names),
            means=self.materials.means, stds=self.materials.stds, noise=np.array(self.noise),
            place_size=np.array(self.place_size), outlier_share=np.array(self.outlier_share),
            spread=np.array(self.spread),
            ratio=np.array([o.ratio for o in self.observations], float).reshape(n),
            slipped=np.array([o.slipped for o in self.observations], bool).reshape(n),
            probabilities=np.array([o.probabilities for o in self.observations], float).reshape(n, k),
            places=np.array(places, np.int64).reshape(-1, 3))
        with tmp.open("wb") as f:  # exactly at ``path`` (savez would append .npz), replaced whole
            np.savez_compressed(f, **arrays)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: Path | str, materials: MaterialTable | None = None, noise: float | None = None) -> "FrictionMemory":
        """Read a memory file; ``noise`` overrides the file's measurement noise."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as f:
                data = {key: f[key] for key in f.files}
        except (OSError, ValueError, KeyError) as exc:
            raise FrictionMemoryError(f"cannot read the friction memory {path}: {' '.join(str(exc).split())}") from None
        need = {"version", "materials", "means", "stds", "noise", "place_size", "ratio", "slipped", "probabilities",
                "places"}
        if not need <= set(data):
            raise FrictionMemoryError(f"{path} is not a friction memory (missing {sorted(need - set(data))})")
        if int(data["version"]) != VERSION:
            raise FrictionMemoryError(f"{path} is a version {int(data['version'])} friction memory; this reads {VERSION}")
        memory = cls(materials, float(data["noise"]) if noise is None else noise, float(data["place_size"]),
                     float(data.get("outlier_share", 0.2)), float(data.get("spread", 0.1)))
        if list(data["materials"]) != memory.materials.names:
            raise FrictionMemoryError(f"{path} was learned over other material classes ({', '.join(data['materials'])})")
        by_obs: dict[int, list[tuple[int, int]]] = {}
        for i, px, py in data["places"].tolist():
            by_obs.setdefault(i, []).append((px, py))
        for i, (r, s, p) in enumerate(zip(data["ratio"], data["slipped"], data["probabilities"])):
            memory.observe(ContactObservation(float(r), bool(s), np.asarray(p, float), tuple(by_obs.get(i, ()))))
        return memory
