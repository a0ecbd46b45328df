"""Terrain for foot placement, from a friction cloud (paper section IV-A; DESIGN.md section 4).

The paper constrains contact positions to the point cloud: candidate positions are the cloud
voxel-downsampled (open3d; the voxel size sets the planner's resolution), each with a normal. A
sole placed at (x, y, yaw) is judged on the full-resolution points under it, found by a range
search on a grid of square cells over their xy (2.5-D: a height hint restricts the points to a
vertical window, for floors under overhangs):

- its support plane, a least-squares fit z = a·x + b·y + c (height at the sole centre, normal);
- its support fraction: the sole is cut into cells of about ``support_cell`` and a cell counts
  when it holds a point within ``height_tolerance`` of the plane, so holes and edges under the
  sole show up as empty cells even where the plane fit itself looks fine;
- its roughness, the largest distance of a point under the sole from the plane;
- its friction (``sole_friction``, DESIGN.md section 4):
  - ``mixture`` (the default): the (1-η)-quantile of the **sole mixture**, eq. 1 with the class
    probabilities averaged over the points under the sole (grown by the friction margin): the
    friction of a contact point drawn uniformly from the sole. On one material it is that
    material's quantile; zero-friction classes holding ≥ 1-η of the sole's mass give 0, a thinner
    share lowers Q without zeroing it (pixel noise spread over a sole is not a strip of cloth).
    Exact: the same tabulated quantile as the pixels' (perception/friction.py), run on the
    averaged row inside the compiled sole loop. A point whose probabilities are unknown (no valid
    row) is a point mass at friction 0 (unknown is not safe). A cloud without probabilities
    falls back to ``minimum``.
  - ``minimum``: the minimum friction quantile over the points under the sole (the first
    version's stricter rule). A point with data but no finite quantile counts as friction 0. The
    quantiles may first be closed over balls of ``friction_closing`` (planning/friction_closing.py):
    low-friction specks thinner than twice that, below what a segmentation resolves, do not count;
    regions wider than that count to their borders.
  - either way, no more than the least **cap** under the (grown) sole: what experience says of a
    place (a friction memory's caps, issue 21; ``caps``). Caps only lower friction, so every bound
    the planner draws from the points' own quantiles stays an upper bound.

Friction does not make a contact invalid here: zero friction is the oracle's infinite cost.
One range search serves every yaw tried at a position (the planner tries a discrete set, and keeps
the search for the yaws it asks for later); the range search, the test of the points against each
rotated rectangle and the fit run in one compiled call for many positions (numba).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numba as nb
import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from friction_walk.cloud import FrictionCloud
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable, load_materials
from friction_walk.perception.friction import (DEFAULT_ETA, FrictionMixture, QuantileKernel, pixel_friction,
                                               quantile_kernel, rows_quantile)
from friction_walk.planning.friction_closing import close_friction
from friction_walk.planning.zero_border import zero_border_points

#: how the friction under a sole is read from its points (DESIGN.md section 4)
SOLE_FRICTION_RULES = ("mixture", "minimum")


class TerrainError(FrictionWalkError):
    """The cloud or the parameters give no terrain to plan on."""


@dataclass(frozen=True)
class TerrainParams:
    """How contacts are sampled and judged. Lengths in meters, angles in radians."""

    voxel_size: float = 0.04  # [m] resolution of the candidate contact positions
    normal_radius: float = 0.10  # [m] neighbourhood of a candidate's normal estimate (open3d)
    normal_max_nn: int = 30  # at most this many neighbours per normal estimate
    height_tolerance: float = 0.01  # [m] a point this close to the sole plane supports the sole
    support_cell: float = 0.025  # [m] side of the sample cells over the sole; must exceed the point spacing
    min_support: float = 0.9  # fraction of the sole's cells that must be supported
    max_slope: float = 0.35  # [rad] steepest support plane a sole may stand on (about 20°)
    max_roughness: float = 0.03  # [m] largest distance of a point under the sole from its plane
    vertical_window: float = 0.15  # [m] with a height hint, points farther above or below are ignored
    obstacle_clearance: float = 0.03  # [m] points higher than this above a support plane are obstacles
    friction_closing: float = 0.0  # [m] radius of the closing of the quantiles (minimum rule); 0 = none
    sole_friction: str = "mixture"  # SOLE_FRICTION_RULES: the sole mixture's quantile, or the minimum quantile
    eta: float = DEFAULT_ETA  # chance-constraint level of the sole mixture's quantile
    zero_veto: float = 1.0  # mixture rule: a point whose zero-friction probability is >= this zeroes the sole (> 1: off)
    zero_border: float = 0.0  # [m] mixture rule: zero-friction regions grown by this veto too (0: off)
    zero_region: float = 0.3  # a point this likely zero-friction belongs to a region, for zero_border
    zero_speck: float = 0.06  # [m] regions that hold no disc of this radius are noise, for zero_border

    def __post_init__(self) -> None:
        for name in ("voxel_size", "normal_radius", "height_tolerance", "support_cell", "max_slope",
                     "max_roughness", "vertical_window"):
            if not getattr(self, name) > 0.0:
                raise TerrainError(f"terrain parameter {name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.min_support <= 1.0:
            raise TerrainError(f"terrain parameter min_support must lie in [0, 1], got {self.min_support}")
        if self.normal_max_nn < 3:
            raise TerrainError(f"terrain parameter normal_max_nn must be ≥ 3, got {self.normal_max_nn}")
        if not self.friction_closing >= 0.0:
            raise TerrainError(f"terrain parameter friction_closing must be ≥ 0 m, got {self.friction_closing}")
        if self.sole_friction not in SOLE_FRICTION_RULES:
            raise TerrainError(f"terrain parameter sole_friction {self.sole_friction!r} is unknown; choose one of "
                               f"{', '.join(SOLE_FRICTION_RULES)}")
        if self.friction_closing > 0.0 and self.sole_friction != "minimum":
            raise TerrainError("terrain parameter friction_closing closes the per-point quantiles before their "
                               "minimum: it needs sole_friction: minimum (the sole mixture averages the noise "
                               "it was made for)")
        if not self.zero_veto > 0.0:
            raise TerrainError(f"terrain parameter zero_veto must be > 0 (> 1 turns it off), got {self.zero_veto}")
        if not (self.zero_border >= 0.0 and self.zero_speck >= 0.0):
            raise TerrainError(f"terrain parameters zero_border and zero_speck must be >= 0 m, got {self.zero_border}, "
                               f"{self.zero_speck}")
        if not 0.0 < self.zero_region <= 1.0:
            raise TerrainError(f"terrain parameter zero_region must lie in (0, 1], got {self.zero_region}")
        if self.zero_border > 0.0 and self.zero_veto > 1.0:
            raise TerrainError("terrain parameter zero_border acts through the zero-friction veto, which zero_veto > 1 "
                               "turns off: set zero_veto <= 1 or zero_border 0")
        if not 0.0 < self.eta < 1.0:
            raise TerrainError(f"terrain parameter eta must lie in (0, 1), got {self.eta}")
        if not self.obstacle_clearance >= 0.0:
            raise TerrainError(f"terrain parameter obstacle_clearance must be ≥ 0, got {self.obstacle_clearance}")


@dataclass(frozen=True, eq=False, slots=True)
class FootContact:
    """A sole placed on the terrain: (x, y) is the centre of the sole rectangle, yaw its heading."""

    x: float  # [m]
    y: float  # [m]
    yaw: float  # [rad]
    height: float  # [m] z of the support plane at (x, y); NaN without a plane
    normal: np.ndarray  # (3,) unit normal of the support plane, z > 0; NaN without a plane
    support: float  # fraction of the sole's cells holding a point near the plane, in [0, 1]
    roughness: float  # [m] largest distance of a point under the sole from the plane
    friction: float  # friction quantile under the sole (TerrainParams.sole_friction); NaN when no point is under it
    n_points: int  # cloud points under the sole
    valid: bool
    reason: str  # why it is not valid, in words; "" when valid

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.height])

    @property
    def rotation(self) -> np.ndarray:
        """3x3 sole orientation: z along the normal, x the yaw heading projected onto the plane."""
        z = self.normal
        heading = np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0])
        x = heading - (heading @ z) * z
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(z, x), z])


class SoleArrays(NamedTuple):
    """A sole evaluated at one position for several yaws (one entry per yaw; see FootContact)."""

    count: np.ndarray  # int, cloud points under the sole
    fit: np.ndarray  # bool, a support plane was fitted
    support: np.ndarray
    roughness: np.ndarray
    slope: np.ndarray  # [rad]
    height: np.ndarray  # NaN without a plane
    friction: np.ndarray  # NaN without points
    normal: np.ndarray  # (n, 3)


class Terrain:
    """A friction cloud indexed for foot placement: candidate contacts and sole evaluation."""

    def __init__(self, cloud: FrictionCloud, params: TerrainParams = TerrainParams(),
                 materials: MaterialTable | None = None, caps: FrictionCapSource | None = None) -> None:
        """``materials``: the friction p.d.f.s a point's class probabilities stand for (default:
        config/materials.yaml). ``caps``: what experience says of places (a friction memory's
        ``friction_caps``): a sole over a capped point reads at most the least cap under it."""
        self.params = params
        materials = materials or load_materials()
        valid = cloud.valid
        self.points = cloud.xyz[valid].astype(np.float64).reshape(-1, 3)  # (N, 3) full resolution [m]
        if len(self.points) == 0:
            msg = "the friction cloud has no points with data (empty or all NaN): nothing to stand on"
            raise TerrainError(msg)
        #: the rule in use: ``params.sole_friction``, or ``minimum`` for a cloud without probabilities
        self.sole_friction = params.sole_friction if cloud.probabilities is not None else "minimum"
        if self.sole_friction == "mixture":
            self.weights, quantile = _mixture_weights(cloud.probabilities[valid], params.eta, materials)
            self.friction = quantile  # (N,) each point's own quantile Q (its row's; unknown: 0)
            extended = _with_unknown(FrictionMixture.from_materials(materials))
            mixture = quantile_kernel(params.eta, extended)
            zero = (extended.stds == 0) & (extended.means <= 0)
            zero_share = self.weights[:, zero].sum(axis=1, dtype=np.float64).astype(np.float32)
            veto_share = zero_share
            if params.zero_border > 0.0:  # the regions' borders veto as certain ground does
                veto_share = zero_share.copy()
                veto_share[zero_border_points(self.points[:, :2], zero_share, params.zero_region, params.zero_speck,
                                              params.zero_border)] = 1.0
            cap = _caps(caps, self.points, cloud.probabilities[valid], params.eta)
        else:
            q = cloud.friction_quantile[valid].astype(np.float64).reshape(-1)
            raw = np.where(np.isfinite(q), np.maximum(q, 0.0), 0.0)
            self.friction = close_friction(self.points, raw, params.friction_closing)  # (N,) quantile Q per point
            self.friction = np.minimum(self.friction, _caps(caps, self.points, None, params.eta))
            cap = np.zeros(0, np.float64)
            self.weights = np.zeros((0, 1), np.float64)
            mixture = quantile_kernel(params.eta)
            zero_share = veto_share = np.zeros(0, np.float32)
        self.frame_id = cloud.frame_id
        p = params
        self.kernel_data = SoleKernelData(self.points, self.friction, _point_grid(self.points[:, :2]),
                                          p.vertical_window, p.support_cell, p.height_tolerance, p.min_support,
                                          p.max_slope, p.max_roughness, self.sole_friction == "mixture",
                                          self.weights, mixture, zero_share, veto_share, float(params.zero_veto), cap)
        #: the same for a sole that already stands and holds the robot (``sole_batch(standing=True)``):
        #: the zero-friction regions' border does not veto it, only what lies under it does
        self.standing_data = self.kernel_data._replace(veto_share=zero_share)
        #: (N,) the caps of the points (inf: none); the minimum rule folds them into ``friction``
        self.caps = cap if self.sole_friction == "mixture" else np.full(len(self.points), np.inf)

        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points))
        self._down = pcd.voxel_down_sample(params.voxel_size)
        self.candidates = np.asarray(self._down.points).copy()  # (M, 3) candidate contact positions [m]
        self._candidate_normals: np.ndarray | None = None
        self._candidate_tree = cKDTree(self.candidates[:, :2])

    @property
    def candidate_normals(self) -> np.ndarray:
        """(M, 3) unit normals of the candidates, z ≥ 0 where defined: estimated when first asked
        for (the planner judges each sole on its own plane fit, so a plan needs none; 4 ms a lab plan)."""
        if self._candidate_normals is None:
            p = self.params
            self._down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=p.normal_radius,
                                                                          max_nn=p.normal_max_nn))
            self._down.orient_normals_to_align_with_direction(np.array([0.0, 0.0, 1.0]))
            self._candidate_normals = np.asarray(self._down.normals).copy()
        return self._candidate_normals

    def candidates_near(self, x: float, y: float, radius: float, z: float | None = None) -> np.ndarray:
        """Indices into ``candidates`` within ``radius`` [m] of (x, y) horizontally (and the vertical
        window around ``z`` if given), sorted: the range search that adds a contact."""
        idx = np.asarray(self._candidate_tree.query_ball_point((x, y), radius), dtype=np.intp)
        if z is not None:
            idx = idx[np.abs(self.candidates[idx, 2] - z) <= self.params.vertical_window]
        return np.sort(idx)

    def evaluate_foot(self, x: float, y: float, yaw: float, sole_length: float, sole_width: float,
                      z: float | None = None) -> FootContact:
        """The sole of ``sole_length`` × ``sole_width`` [m] centred at (x, y) with heading ``yaw``;
        ``z``, if given, keeps only points within ``vertical_window`` of it."""
        return self.evaluate_yaws(x, y, [yaw], sole_length, sole_width, z)[0]

    def evaluate_yaws(self, x: float, y: float, yaws, sole_length: float, sole_width: float,
                      z: float | None = None) -> list[FootContact]:
        """``evaluate_foot`` at one position for every yaw in ``yaws``, with one range search."""
        yaws = np.atleast_1d(np.asarray(yaws, dtype=np.float64))
        e = self.sole_arrays(x, y, yaws, sole_length, sole_width, z)
        x, y = float(x), float(y)
        out = []
        for k, (yaw, nk, fk, sup, rough, slope, height, mu) in enumerate(zip(
                yaws.tolist(), e.count.tolist(), e.fit.tolist(), e.support.tolist(), e.roughness.tolist(),
                e.slope.tolist(), e.height.tolist(), e.friction.tolist())):
            reason = self.reject(nk, fk, sup, slope, rough)
            out.append(FootContact(x, y, yaw, height, e.normal[k], sup, rough, mu, nk, not reason, reason))
        return out

    def sole_arrays(self, x: float, y: float, yaws, sole_length: float, sole_width: float,
                    z: float | None = None, friction_margin: float = 0.0, standing: bool = False) -> SoleArrays:
        """``evaluate_yaws`` as arrays, without a FootContact per yaw: the planner evaluates thousands
        of placements and needs only validity, friction and height of most of them. With a
        ``friction_margin`` [m] the friction is read over the sole grown by it on every side (a
        slippery strip just outside the sole still counts); all else is the sole's own.
        ``standing``: the sole already holds the robot, so the border of zero-friction regions
        (``zero_border``) does not veto it, as the margin does not grow it."""
        yaws = np.atleast_1d(np.asarray(yaws, dtype=np.float64))
        return self.sole_batch(np.array([x], np.float64), np.array([y], np.float64),
                               np.array([0, len(yaws)], np.int64), yaws, sole_length, sole_width,
                               None if z is None else np.array([z], np.float64), friction_margin, standing)

    def sole_batch(self, xs: np.ndarray, ys: np.ndarray, group_start: np.ndarray, yaws: np.ndarray,
                   sole_length: float, sole_width: float, zs: np.ndarray | None = None,
                   friction_margin: float = 0.0, standing: bool = False) -> SoleArrays:
        """``sole_arrays`` for many positions in one compiled call: position g = (xs[g], ys[g]) with
        the yaws ``yaws[group_start[g]:group_start[g + 1]]`` (one entry per yaw, in that order).
        Why: the planner asks for a few new yaws at many positions per expansion, and a Python
        call per position cost more than the evaluation itself."""
        half_l, half_w = self.sole_half_sizes(sole_length, sole_width, friction_margin)
        if not (np.isfinite(xs).all() and np.isfinite(ys).all() and np.isfinite(yaws).all()):
            raise TerrainError("sole positions and yaws must be finite numbers")
        zs = np.full(len(xs), np.nan) if zs is None else np.ascontiguousarray(zs, dtype=np.float64)
        yaws = np.asarray(yaws, dtype=np.float64)
        return SoleArrays(*sole_batch_kernel(
            np.ascontiguousarray(xs, dtype=np.float64), np.ascontiguousarray(ys, dtype=np.float64), zs,
            np.ascontiguousarray(group_start, dtype=np.int64), np.cos(yaws), np.sin(yaws), half_l, half_w,
            friction_margin, self.standing_data if standing else self.kernel_data, NO_CACHE))

    def sole_half_sizes(self, sole_length: float, sole_width: float, friction_margin: float) -> tuple[float, float]:
        """Half length and width of a sole, after checking them and the margin."""
        if not (sole_length > 0.0 and sole_width > 0.0):
            raise TerrainError(f"sole size must be > 0, got {sole_length} x {sole_width} m")
        if not friction_margin >= 0.0:
            raise TerrainError(f"friction margin must be >= 0 m, got {friction_margin}")
        return 0.5 * sole_length, 0.5 * sole_width

    def friction_within(self, xy: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per (N, 2) position: the number of points within ``radius`` [m] horizontally and their
        lowest and highest own friction quantile (inf / -inf where there are none). Compiled, on the
        points' grid. Bounds for any sole within that radius: the minimum rule gives at most the
        lowest, a mixture of the points' rows at most the highest (a mixture's quantile lies between
        its components')."""
        xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
        return _friction_within(xy, float(radius), self.points, self.friction, self.kernel_data.grid)

    def decisive_points(self, floor: float) -> np.ndarray:
        """Mask over the points: one of them inside a sole's friction rectangle gives that sole a
        friction ≤ ``floor`` by itself, whatever else lies under it: under the sole mixture a
        zero-friction veto (zero_share ≥ zero_veto) or a cap ≤ floor (the sole reads at most its
        least cap); under the minimum rule a quantile ≤ floor."""
        d = self.kernel_data
        if d.use_mixture:
            return (d.veto_share >= d.zero_veto) | (d.cap <= floor)
        return d.friction <= floor

    def mixture_friction_upper(self, xy: np.ndarray, inner: float, outer: float,
                               count_radius: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Per (N, 2) position, under the sole mixture: an upper bound of the friction any sole
        centred there reads, whatever its yaw (-inf without points). ``outer``: the radius of the
        circle around the grown sole, ``inner``: the radius of the disc inside it at every yaw.
        The highest point quantile within ``outer`` (a mixture's quantile lies between its
        components'), and 0 where the sole reads 0 at every yaw: either a point in the disc vetoes
        (zero-friction probability ≥ ``zero_veto``), or the disc's zero-friction mass alone is
        ≥ 1 - η of the most points the sole can hold (the mixture's CDF at 0 is then ≥ 1 - η at every
        yaw, its quantile 0). One range search per position, which also counts the points within
        ``count_radius`` (≤ ``outer``) of it: returns (upper bound, count)."""
        xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
        if self.sole_friction != "mixture":
            raise TerrainError("mixture_friction_upper needs the sole mixture rule")
        if not 0.0 <= count_radius <= outer:
            raise TerrainError(f"count_radius must lie in [0, {outer}], got {count_radius}")
        if not len(self.points):
            return np.full(len(xy), -np.inf), np.zeros(len(xy), np.int64)
        data = self.kernel_data
        return _mixture_friction_upper(xy, float(inner), float(outer), float(count_radius), self.points, self.friction,
                                       data.zero_share, data.veto_share, data.grid, float(data.zero_veto),
                                       1.0 - float(self.params.eta))

    def region_friction(self, x: float, y: float, radius: float) -> tuple[int, float]:
        """(points, friction) of the ground within ``radius`` [m] of (x, y) horizontally, by the sole
        rule in use: the quantile of the points' mean class probabilities (mixture), or their lowest
        quantile (minimum); friction NaN without points. The robot's start soles, which its own body
        hides from the camera, are judged on the ground seen around them this way."""
        idx = _points_within(float(x), float(y), float(radius), self.points, self.kernel_data.grid)
        if len(idx) == 0:
            return 0, math.nan
        if self.sole_friction == "minimum":
            return len(idx), float(self.friction[idx].min())
        row = self.weights[idx].mean(axis=0, keepdims=True)
        return len(idx), min(float(rows_quantile(row, self.kernel_data.mixture)[0]), float(self.caps[idx].min()))

    def valid_mask(self, e: SoleArrays) -> np.ndarray:
        """``reject(...) == ""`` for every yaw of ``e``, vectorized."""
        return sole_valid(e.count, e.fit, e.support, e.slope, e.roughness, self.kernel_data)

    def reject(self, n: int, fit: bool, support: float, slope: float, roughness: float) -> str:
        p = self.params
        if n == 0:
            return "no cloud points under the sole: outside the map or over a hole"
        if not fit:
            return f"only {n} cloud points under the sole, too few or too aligned to fit its support plane"
        if support < p.min_support:
            return (f"only {support:.0%} of the sole is supported (minimum {p.min_support:.0%}): "
                    f"a hole or an edge under it")
        if slope > p.max_slope:
            return f"the ground under the sole slopes {math.degrees(slope):.0f}° (max {math.degrees(p.max_slope):.0f}°)"
        if roughness > p.max_roughness:
            return (f"a point lies {roughness * 100:.1f} cm off the sole's support plane "
                    f"(max {p.max_roughness * 100:.1f} cm): the ground under it is too rough")
        return ""

    def points_above(self, x: float, y: float, radius: float, plane_point, plane_normal,
                     clearance: float | None = None) -> np.ndarray:
        """Cloud points within ``radius`` [m] of (x, y) horizontally that lie more than ``clearance``
        (default ``obstacle_clearance``) above the plane through ``plane_point`` with ``plane_normal``:
        the obstacles a trunk or swing-foot box is checked against. (K, 3) [m]."""
        clearance = self.params.obstacle_clearance if clearance is None else clearance
        normal = np.asarray(plane_normal, dtype=np.float64)
        normal = normal / np.linalg.norm(normal) * (1.0 if normal[2] >= 0.0 else -1.0)
        pts = self.points[_points_within(float(x), float(y), float(radius), self.points, self.kernel_data.grid)]
        return pts[(pts - np.asarray(plane_point, dtype=np.float64)) @ normal > clearance]


class _PointGrid(NamedTuple):
    """The points' xy binned into square cells (CSR: ``order[start[c]:start[c + 1]]`` are the points
    of cell c = ix * ny + iy, by index): the range search of the compiled sole evaluation."""

    x0: float
    y0: float
    inv_cell: float
    nx: int
    ny: int
    start: np.ndarray
    order: np.ndarray


class FrictionCapSource(Protocol):
    """What knows more about places than the map: a friction memory (knowledge/friction_memory.py)."""

    def friction_caps(self, xy: np.ndarray, probabilities: np.ndarray | None, eta: float) -> np.ndarray:
        """(N,) the most friction a sole over each (N, 2) point may read (inf: no limit)."""
        ...


def _caps(source: FrictionCapSource | None, points: np.ndarray, probabilities: np.ndarray | None,
          eta: float) -> np.ndarray:
    """The points' caps from ``source`` (all inf without one), checked."""
    if source is None:
        return np.full(len(points), np.inf)
    probs = None if probabilities is None else np.asarray(probabilities).reshape(len(points), -1)
    cap = np.asarray(source.friction_caps(points[:, :2], probs, eta), np.float64).reshape(-1)
    if cap.shape != (len(points),) or np.isnan(cap).any():
        raise TerrainError(f"friction caps must be one number per point ({len(points)}), got {cap.shape} with NaN: "
                           f"{bool(np.isnan(cap).any())}")
    return np.maximum(cap, 0.0)


class SoleKernelData(NamedTuple):
    """What the compiled sole evaluation needs of a terrain (its points, their grid, its params)."""

    points: np.ndarray  # (N, 3)
    friction: np.ndarray  # (N,)
    grid: _PointGrid
    vertical_window: float
    support_cell: float
    height_tolerance: float
    min_support: float
    max_slope: float
    max_roughness: float
    use_mixture: bool  # the sole mixture (else the minimum of ``friction``)
    weights: np.ndarray  # (N, K + 1) float64 class probabilities, last column unknown (μ = 0); (0, 1) unused
    mixture: QuantileKernel  # the K classes' p.d.f.s plus the unknown point mass at 0, at level η
    zero_share: np.ndarray  # (N,) float32 probability of a zero-friction class (unknown included); (0,) unused
    veto_share: np.ndarray  # (N,) float32 what the veto reads: zero_share, 1 on a zero-friction region's border
    zero_veto: float  # a point with veto_share >= this under a sole gives it friction 0
    cap: np.ndarray  # (N,) mixture rule: the most friction a sole over the point may read (inf: none); (0,) unused


def _with_unknown(mixture: FrictionMixture) -> FrictionMixture:
    """``mixture`` with one more class: unknown ground, a point mass at friction 0."""
    return FrictionMixture(np.append(mixture.means, 0.0), np.append(mixture.stds, 0.0))


def _mixture_weights(probabilities: np.ndarray, eta: float,
                     materials: MaterialTable) -> tuple[np.ndarray, np.ndarray]:
    """(N, K + 1) float64 rows: the (N, K) probabilities normalized to sum 1 (clouds carry them
    quantized), and a last column holding the whole mass of rows that are no distribution (non-finite,
    negative, or all 0: unknown ground); and each row's own (1-η)-quantile (float64)."""
    p = np.ascontiguousarray(probabilities).reshape(-1, probabilities.shape[-1])
    if p.shape[1] != len(materials):
        raise TerrainError(f"the cloud's points carry {p.shape[1]} class probabilities; config/materials.yaml "
                           f"has {len(materials)} materials")
    w, single = _normalized_rows(p.astype(np.float64, copy=False))
    # rows of one class (every ground-truth point, saturated SegNet pixels, unknown ground) take
    # their class's quantile, solved once per class by the same kernel: identical values, and a
    # ground-truth cloud's 44 k rows cost 15 solves instead of 44 k (25 ms of a 0.13 s lab plan)
    mixture = _with_unknown(FrictionMixture.from_materials(materials))
    one = single >= 0
    q = np.empty(len(w), np.float64)
    q[one] = pixel_friction(np.eye(w.shape[1]), eta, mixture).quantile[single[one]]
    if not one.all():
        q[~one] = pixel_friction(w[~one], eta, mixture).quantile
    return w, q


@nb.njit(cache=True)
def _normalized_rows(p):
    """``_mixture_weights``'s rows in one pass, and per row the one class holding all its mass
    (-1 when several do; K, the unknown column, for rows that are no distribution)."""
    n, k = p.shape
    w = np.zeros((n, k + 1))
    single = np.empty(n, np.int64)
    for i in range(n):
        total, ok, last, count = 0.0, True, -1, 0
        for j in range(k):
            v = p[i, j]
            if not 0.0 <= v < math.inf:  # NaN, negative or infinite
                ok = False
            total += v
            if v > 0.0:
                last, count = j, count + 1
        if ok and total > 0.0 and total < math.inf:
            for j in range(k):
                w[i, j] = p[i, j] / total
            single[i] = last if count == 1 else -1
        else:
            w[i, k] = 1.0
            single[i] = k
    return w, single


_EMPTY = np.zeros(0, np.int64)
NO_CACHE = (_EMPTY, _EMPTY, np.zeros(1, np.int64), _EMPTY, _EMPTY)  # sole_batch_kernel keeps no range search


def _point_grid(xy: np.ndarray, cell: float = 0.05, max_cells: int = 1 << 20) -> _PointGrid:
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    cell = max(cell, float(np.sqrt((hi[0] - lo[0] + cell) * (hi[1] - lo[1] + cell) / max_cells)))
    nx, ny = int((hi[0] - lo[0]) / cell) + 1, int((hi[1] - lo[1]) / cell) + 1
    ix = np.minimum(((xy[:, 0] - lo[0]) / cell).astype(np.int64), nx - 1)
    iy = np.minimum(((xy[:, 1] - lo[1]) / cell).astype(np.int64), ny - 1)
    key = ix * ny + iy
    order = np.argsort(key, kind="stable").astype(np.int64)
    start = np.searchsorted(key[order], np.arange(nx * ny + 1)).astype(np.int64)
    return _PointGrid(float(lo[0]), float(lo[1]), 1.0 / cell, nx, ny, start, order)


@nb.njit(cache=True)
def _points_within(x, y, r, points, grid):
    """Indices of the points within ``r`` of (x, y) horizontally, cell by cell (a fixed order: sums
    over them come out the same wherever they are taken; sorting them cost eight times the search)."""
    x0, y0, inv_cell, nx, ny, start, order = grid
    i0, i1 = max(int(math.floor((x - r - x0) * inv_cell)), 0), min(int(math.floor((x + r - x0) * inv_cell)), nx - 1)
    j0, j1 = max(int(math.floor((y - r - y0) * inv_cell)), 0), min(int(math.floor((y + r - y0) * inv_cell)), ny - 1)
    n = 0
    for i in range(i0, i1 + 1):
        n += start[i * ny + j1 + 1] - start[i * ny + j0] if j1 >= j0 else 0
    buf = np.empty(n, np.int64)
    n = 0
    r2 = r * r
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            cell = i * ny + j
            for t in range(start[cell], start[cell + 1]):
                p = order[t]
                dx, dy = points[p, 0] - x, points[p, 1] - y
                if dx * dx + dy * dy <= r2:
                    buf[n] = p
                    n += 1
    return buf[:n]


@nb.njit(cache=True)
def _friction_within(xy, radius, points, q, grid):
    count, lowest, highest = np.zeros(len(xy), np.int64), np.full(len(xy), np.inf), np.full(len(xy), -np.inf)
    for i in range(len(xy)):
        near = _points_within(xy[i, 0], xy[i, 1], radius, points, grid)
        count[i] = len(near)
        for p in near:
            lowest[i] = min(lowest[i], q[p])
            highest[i] = max(highest[i], q[p])
    return count, lowest, highest


@nb.njit(cache=True)
def _mixture_friction_upper(xy, inner, outer, count_radius, points, q, zero_share, veto_share, grid, veto, share):
    out = np.full(len(xy), -np.inf)
    count = np.zeros(len(xy), np.int64)
    r2, c2 = inner * inner, count_radius * count_radius
    for i in range(len(xy)):
        near = _points_within(xy[i, 0], xy[i, 1], outer, points, grid)
        if len(near) == 0:
            continue
        mass, highest, vetoed = 0.0, -np.inf, False
        for p in near:
            highest = max(highest, q[p])
            dx, dy = points[p, 0] - xy[i, 0], points[p, 1] - xy[i, 1]
            d2 = dx * dx + dy * dy
            if d2 <= r2:
                vetoed = vetoed or veto_share[p] >= veto
                mass += zero_share[p]
            if d2 <= c2:  # _points_within's own test
                count[i] += 1
        out[i] = 0.0 if vetoed or mass >= share * len(near) else highest
    return out, count


@nb.njit(cache=True)
def sole_valid(count, fit, support, slope, roughness, data):
    """``Terrain.reject(...) == ""`` per entry (compiled: the planner's placement kernel uses it too)."""
    out = np.empty(len(count), np.bool_)
    for k in range(len(count)):
        out[k] = (count[k] > 0 and fit[k] and support[k] >= data.min_support and slope[k] <= data.max_slope
                  and roughness[k] <= data.max_roughness)
    return out


@nb.njit(cache=True)
def sole_batch_kernel(xs, ys, zs, group_start, cos, sin, half_l, half_w, margin, data, cache):
    """``Terrain.sole_batch``'s SoleArrays fields. Per position g: the points within reach (and the
    vertical window of zs[g] unless it is NaN), then per yaw (cos, sin) of its group: the points inside the
    sole rectangle, their least-squares plane dz = a·dx + b·dy + c (dz from the points' mean
    height), the supported fraction of the cells over the sole, the largest distance to the plane,
    and the friction inside the rectangle grown by ``margin``: the quantile of the mean class
    probabilities there, no more than the least cap there (mixture; the quantiles of all soles
    solved in one batch at the end) or the minimum quantile. Loops over points (numba):
    numpy's dozens of small array operations per sole cost ten times more.

    ``cache`` = (slot, pool, used, start, length) keeps range searches: group g's points are
    ``pool[start[slot[g]]:][:length[slot[g]]]`` once searched (start −1: not yet; slot −1: do not
    keep), appended while the pool has room (``used[0]`` entries taken). Without a height hint only."""
    points, q = data.points, data.cap if data.use_mixture else data.friction
    n_l = max(1, math.ceil(2.0 * half_l / data.support_cell - 1e-9))
    n_w = max(1, math.ceil(2.0 * half_w / data.support_cell - 1e-9))
    min_spread = 1e-6 * data.support_cell ** 4  # var(x)·var(y) − cov(x, y)² above it: not points on a line
    reach = math.hypot(half_l + margin, half_w + margin)
    n_req = len(cos)
    count = np.zeros(n_req, np.int64)
    fit = np.zeros(n_req, np.bool_)
    support, roughness = np.zeros(n_req), np.full(n_req, np.nan)
    slope, height, friction = np.full(n_req, np.nan), np.full(n_req, np.nan), np.full(n_req, np.nan)
    normal = np.full((n_req, 3), np.nan)
    occupied = np.empty(n_l * n_w, np.bool_)
    scale_l, scale_w = n_l / (2.0 * half_l), n_w / (2.0 * half_w)
    weights = data.weights
    n_cls = weights.shape[1] if data.use_mixture else 0
    mix = np.zeros((n_req if data.use_mixture else 0, max(n_cls, 1)))  # mean row under each sole
    vetoed = np.zeros(n_req, np.bool_)
    for g in range(len(xs)):
        slot, pool, used, start, length = cache
        k = slot[g] if len(slot) else -1
        if k >= 0 and start[k] >= 0:
            near = pool[start[k]:start[k] + length[k]]
        else:
            near = _points_within(xs[g], ys[g], reach, points, data.grid)
            if k >= 0 and used[0] + len(near) <= len(pool):
                start[k], length[k] = used[0], len(near)
                pool[used[0]:used[0] + len(near)] = near
                used[0] += len(near)
        if not math.isnan(zs[g]):
            near = near[np.abs(points[near, 2] - zs[g]) <= data.vertical_window]
        n_pts = len(near)
        dx, dy, dz, qg = np.empty(n_pts), np.empty(n_pts), np.empty(n_pts), np.empty(n_pts)
        z0 = 0.0
        for i in range(n_pts):
            z0 += points[near[i], 2]
        z0 = z0 / n_pts if n_pts else 0.0
        for i in range(n_pts):
            p = near[i]
            dx[i], dy[i], dz[i], qg[i] = points[p, 0] - xs[g], points[p, 1] - ys[g], points[p, 2] - z0, q[p]
        inside = np.empty(n_pts, np.bool_)
        cell = np.empty(n_pts, np.int64)
        for k in range(group_start[g], group_start[g + 1]):
            n, fmin, ok, a, b, c, worst, supported = _one_yaw(
                cos[k], sin[k], dx, dy, dz, qg, half_l, half_w, margin, n_l, n_w,
                data.height_tolerance, min_spread, scale_l, scale_w, inside, cell, occupied)
            count[k] = n
            if n > 0:
                friction[k] = fmin
                if n_cls:
                    most_zero = _mean_row(cos[k], sin[k], dx, dy, near, weights, data.veto_share, half_l + margin,
                                          half_w + margin, mix[k])
                    vetoed[k] = most_zero >= data.zero_veto
            if ok:
                fit[k] = True
                norm = np.sqrt(1.0 + a * a + b * b)
                normal[k, 0], normal[k, 1], normal[k, 2] = -a / norm, -b / norm, 1.0 / norm
                height[k] = z0 + c
                roughness[k] = worst
                support[k] = supported
            slope[k] = np.arccos(1.0 / np.sqrt(1.0 + a * a + b * b))
    if n_cls:
        seen = np.flatnonzero(count > 0)
        q = rows_quantile(mix[seen], data.mixture)
        for i in range(len(seen)):
            friction[seen[i]] = 0.0 if vetoed[seen[i]] else min(q[i], friction[seen[i]])
    return count, fit, support, roughness, slope, height, friction, normal


@nb.njit(cache=True)
def _mean_row(cs, sn, dx, dy, near, weights, veto_share, half_l, half_w, out):
    """``out`` = the mean of ``weights[near[i]]`` over the points (dx, dy) inside the rectangle of
    half sizes (half_l, half_w) at yaw (cos, sin), left 0 when none is; returns the largest
    ``veto_share`` among those points (-1 without any)."""
    n = 0
    most = -1.0
    for i in range(len(dx)):
        u = cs * dx[i] + sn * dy[i]
        v = cs * dy[i] - sn * dx[i]
        if abs(u) <= half_l and abs(v) <= half_w:
            n += 1
            row = weights[near[i]]
            for c in range(len(out)):
                out[c] += row[c]
            most = max(most, veto_share[near[i]])
    if n:
        for c in range(len(out)):
            out[c] /= n
    return most


@nb.njit(cache=True)
def _one_yaw(cs, sn, dx, dy, dz, q, half_l, half_w, margin, n_l, n_w, tol, min_spread, scale_l, scale_w,
             inside, cell, occupied):
    """The sole at yaw (cos, sin) over the points (dx, dy, dz, q) relative to its centre:
    (points inside, min quantile over the grown rectangle, plane fitted, a, b, c, roughness, support)."""
    n_pts = len(dx)
    n = 0
    sx = sy = sz = sxx = sxy = syy = sxz = syz = 0.0
    fmin = np.inf
    for i in range(n_pts):
        u = cs * dx[i] + sn * dy[i]
        v = cs * dy[i] - sn * dx[i]
        ins = abs(u) <= half_l and abs(v) <= half_w
        inside[i] = ins
        if abs(u) <= half_l + margin and abs(v) <= half_w + margin:
            fmin = min(fmin, q[i])
        if ins:
            n += 1
            x, y, z = dx[i], dy[i], dz[i]
            sx += x
            sy += y
            sz += z
            sxx += x * x
            sxy += x * y
            syy += y * y
            sxz += x * z
            syz += y * z
            cell[i] = min(int((u + half_l) * scale_l), n_l - 1) * n_w + min(int((v + half_w) * scale_w), n_w - 1)
    if n < 3:
        return n, fmin, False, 0.0, 0.0, 0.0, np.nan, 0.0
    mx, my, mz = sx / n, sy / n, sz / n
    cxx, cxy, cyy = sxx / n - mx * mx, sxy / n - mx * my, syy / n - my * my
    cxz, cyz = sxz / n - mx * mz, syz / n - my * mz
    det = cxx * cyy - cxy * cxy
    if not det > min_spread:
        return n, fmin, False, 0.0, 0.0, 0.0, np.nan, 0.0
    a = (cyy * cxz - cxy * cyz) / det
    b = (cxx * cyz - cxy * cxz) / det
    c = mz - a * mx - b * my
    inv_norm = 1.0 / np.sqrt(1.0 + a * a + b * b)
    occupied[:] = False
    worst = 0.0
    for i in range(n_pts):
        if inside[i]:
            d = abs(dz[i] - a * dx[i] - b * dy[i] - c) * inv_norm
            worst = max(worst, d)
            if d <= tol:
                occupied[cell[i]] = True
    return n, fmin, True, a, b, c, worst, occupied.sum() / (n_l * n_w)
