"""Procedural textures for the 14 materials, at a physical scale, seeded.

Each generator draws its material's structure — tiles and grout, planks and grain, veins, weave,
blades, speckle — with random colours, sizes and orientations drawn from the seed, so that two
seeds give two different-looking samples of the same material and a CNN has to learn the material,
not a picture. Sizes are in meters and converted with ``px_per_m``, so a texture drawn for a
patch shows the material at its real scale.
"""

from __future__ import annotations

from typing import Callable

import cv2
import numpy as np

from friction_walk.errors import FrictionWalkError


class TextureError(FrictionWalkError):
    """A texture was asked for an unknown material or an impossible size."""


Generator = Callable[[np.random.Generator, int, int, float], np.ndarray]


# -- building blocks ----------------------------------------------------------------------------

def _noise(rng: np.random.Generator, h: int, w: int, cell_px: float) -> np.ndarray:
    """Smooth value noise in [0, 1] with features about ``cell_px`` pixels wide."""
    cell = max(cell_px, 1.0)
    gh, gw = int(np.ceil(h / cell)) + 2, int(np.ceil(w / cell)) + 2
    grid = rng.random((gh, gw)).astype(np.float32)
    big = cv2.resize(grid, (int(gw * cell), int(gh * cell)), interpolation=cv2.INTER_CUBIC)
    oy, ox = rng.integers(0, max(1, big.shape[0] - h)), rng.integers(0, max(1, big.shape[1] - w))
    return np.clip(big[oy:oy + h, ox:ox + w], 0.0, 1.0)


def _fractal(rng: np.random.Generator, h: int, w: int, cell_px: float, octaves: int = 4, gain: float = 0.5) -> np.ndarray:
    """Multi-octave noise in [0, 1]: large features with finer detail on top."""
    total = np.zeros((h, w), np.float32)
    amp, norm = 1.0, 0.0
    for k in range(octaves):
        total += amp * _noise(rng, h, w, cell_px / 2 ** k)
        norm += amp
        amp *= gain
    return total / norm


def _colorize(base: np.ndarray, value: np.ndarray, contrast: float) -> np.ndarray:
    """RGB float image: ``base`` colour (0-1) modulated by ``value`` (0-1) around 0.5."""
    return base[None, None, :] * (1.0 + contrast * (value[..., None] - 0.5) * 2.0)


def _jitter(rng: np.random.Generator, rgb: tuple[float, float, float], amount: float = 0.08) -> np.ndarray:
    return np.clip(np.array(rgb) + rng.uniform(-amount, amount, 3), 0.0, 1.0)


def _coords(h: int, w: int, px_per_m: float, angle: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates in meters, rotated by ``angle``."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32) / px_per_m
    c, s = np.cos(angle), np.sin(angle)
    return c * xx + s * yy, -s * xx + c * yy


def _finish(img: np.ndarray) -> np.ndarray:
    return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


# -- the materials ------------------------------------------------------------------------------

def asphalt(rng, h, w, ppm):
    grey = rng.uniform(0.22, 0.38)
    v = 0.6 * _fractal(rng, h, w, 0.3 * ppm, 3) + 0.4 * rng.random((h, w))
    img = _colorize(np.array([grey, grey, grey * rng.uniform(0.95, 1.05)]), v, 0.45)
    stones = rng.random((h, w)) < rng.uniform(0.01, 0.03)  # light aggregate
    img[stones] = rng.uniform(0.5, 0.7)
    if rng.random() < 0.5:  # a painted road line
        x, _ = _coords(h, w, ppm, rng.uniform(-0.2, 0.2))
        off, width = rng.uniform(0, x.max() + 1e-6), rng.uniform(0.08, 0.15)
        img[np.abs(x - off) < width / 2] = _jitter(rng, (0.9, 0.9, 0.85), 0.05) * (0.85 + 0.15 * rng.random())
    return img


def grass(rng, h, w, ppm):
    base = _jitter(rng, (0.22, 0.45, 0.12), 0.07)
    img = _colorize(base, _fractal(rng, h, w, 0.4 * ppm, 3), 0.5)
    n_blades = int(h * w * rng.uniform(0.02, 0.04))
    lean = rng.uniform(-0.6, 0.6)
    length = max(2, int(rng.uniform(0.02, 0.05) * ppm))
    canvas = (img * 255).astype(np.uint8).copy()
    ys, xs = rng.integers(0, h, n_blades), rng.integers(0, w, n_blades)
    shades = rng.uniform(0.5, 1.4, n_blades)
    angles = lean + rng.normal(0.0, 0.35, n_blades)
    for y, x, sh, a in zip(ys, xs, shades, angles):
        col = tuple(int(c) for c in np.clip(base * sh * 255 * np.array([0.9, 1.1, 0.7]), 0, 255))
        cv2.line(canvas, (int(x), int(y)), (int(x + length * np.sin(a)), int(y - length * np.cos(a))), col, 1)
    return canvas.astype(np.float32) / 255.0


def rock(rng, h, w, ppm):
    base = _jitter(rng, (0.45, 0.42, 0.38), 0.1)
    v = _fractal(rng, h, w, 0.25 * ppm, 5, 0.6)
    img = _colorize(base, v, 0.7)
    cracks = np.abs(_fractal(rng, h, w, 0.15 * ppm, 3) - 0.5) < 0.012
    img[cracks] *= 0.35
    return img


def sand(rng, h, w, ppm):
    base = _jitter(rng, (0.82, 0.72, 0.5), 0.06)
    x, y = _coords(h, w, ppm, rng.uniform(0, np.pi))
    warp = _fractal(rng, h, w, 0.3 * ppm, 2)
    ripples = 0.5 + 0.5 * np.sin(2 * np.pi * (x / rng.uniform(0.04, 0.09) + 3.0 * warp))
    v = 0.45 * ripples + 0.25 * _fractal(rng, h, w, 0.2 * ppm, 3) + 0.3 * rng.random((h, w))
    return _colorize(base, v, 0.25)


def sky(rng, h, w, ppm):
    top, bottom = _jitter(rng, (0.35, 0.6, 0.92), 0.06), _jitter(rng, (0.7, 0.85, 0.98), 0.04)
    t = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None, None]
    img = top * (1 - t) + bottom * t + np.zeros((h, w, 3), np.float32)
    clouds = np.clip((_fractal(rng, h, w, 0.8 * ppm, 5, 0.55) - rng.uniform(0.45, 0.6)) * 3.0, 0.0, 1.0)
    return img * (1 - clouds[..., None]) + clouds[..., None] * rng.uniform(0.9, 1.0)


def snow(rng, h, w, ppm):
    base = _jitter(rng, (0.92, 0.94, 0.98), 0.03)
    img = _colorize(base, _fractal(rng, h, w, 0.4 * ppm, 4), 0.12)
    img[..., 2] += 0.04 * (1 - _fractal(rng, h, w, 0.6 * ppm, 2))  # blue in the hollows
    sparkle = rng.random((h, w)) < 0.004
    img[sparkle] = 1.0
    return img


def water(rng, h, w, ppm):
    base = _jitter(rng, (0.12, 0.3, 0.5), 0.06)
    x, y = _coords(h, w, ppm, rng.uniform(0, np.pi))
    warp = _fractal(rng, h, w, 0.25 * ppm, 3)
    waves = np.sin(2 * np.pi * (x / rng.uniform(0.05, 0.12) + 4.0 * warp)) * np.sin(2 * np.pi * (y / 0.17 + 2 * warp))
    v = 0.5 + 0.5 * waves
    img = _colorize(base, v, 0.35)
    glints = np.clip((v - 0.92) * 8.0, 0.0, 1.0)[..., None]  # specular highlights
    reflection = _fractal(rng, h, w, 1.0 * ppm, 2)[..., None] * 0.15
    return img * (1 - glints) + glints * 0.95 + reflection


def carpet(rng, h, w, ppm):
    base = _jitter(rng, tuple(rng.uniform(0.2, 0.7, 3)), 0.0)
    pile = rng.random((h, w)).astype(np.float32)
    pile = cv2.GaussianBlur(pile, (0, 0), 0.7)
    img = _colorize(base, 0.6 * pile + 0.4 * _fractal(rng, h, w, 0.2 * ppm, 2), 0.45)
    if rng.random() < 0.6:  # a woven pattern of a second colour
        x, y = _coords(h, w, ppm, 0.0)
        period = rng.uniform(0.08, 0.2)
        pattern = ((np.floor(x / period) + np.floor(y / period)) % 2 == 0)
        img[pattern] = img[pattern] * _jitter(rng, (0.8, 0.8, 0.8), 0.15)
    return img


def ceramic(rng, h, w, ppm):
    tile = rng.choice([0.15, 0.2, 0.3, 0.4])
    grout = rng.uniform(0.004, 0.008)
    base = _jitter(rng, tuple(rng.choice([(0.9, 0.9, 0.86), (0.75, 0.72, 0.68), (0.85, 0.88, 0.9), (0.6, 0.45, 0.35)])), 0.05)
    x, y = _coords(h, w, ppm, 0.0)
    ox, oy = rng.uniform(0, tile, 2)
    ix, iy = np.floor((x + ox) / tile).astype(int), np.floor((y + oy) / tile).astype(int)
    per_tile = np.random.default_rng(int(rng.integers(1 << 31))).uniform(0.93, 1.07, (iy.max() + 1, ix.max() + 1))
    img = base[None, None, :] * per_tile[iy, ix][..., None]
    img = img * (0.96 + 0.08 * _fractal(rng, h, w, 0.1 * ppm, 2)[..., None])
    fx, fy = (x + ox) % tile, (y + oy) % tile
    in_grout = (fx < grout) | (fy < grout)
    img[in_grout] = _jitter(rng, (0.55, 0.55, 0.52), 0.08)
    gloss = np.clip(1.0 - np.hypot(fx / tile - 0.3, fy / tile - 0.3) * 2.5, 0, 1) ** 3 * 0.12  # glazed shine
    return img + gloss[..., None]


def cloth(rng, h, w, ppm):
    base = _jitter(rng, tuple(rng.uniform(0.15, 0.85, 3)), 0.0)
    x, y = _coords(h, w, ppm, rng.uniform(-0.3, 0.3))
    thread = rng.uniform(0.003, 0.006)
    warp = 0.5 + 0.5 * np.sin(np.pi * x / thread)
    weft = 0.5 + 0.5 * np.sin(np.pi * y / thread)
    over = (np.floor(x / thread) + np.floor(y / thread)) % 2 == 0
    weave = np.where(over, warp, weft)
    folds = _fractal(rng, h, w, 0.25 * ppm, 2)
    img = _colorize(base, 0.5 * weave + 0.5 * folds, 0.5)
    if rng.random() < 0.4:  # stripes or checks printed on the fabric
        period = rng.uniform(0.03, 0.1)
        stripes = (np.floor(x / period) % 2 == 0)
        img[stripes] *= _jitter(rng, (0.7, 0.7, 0.7), 0.2)
    return img


def marble(rng, h, w, ppm):
    base = _jitter(rng, tuple(rng.choice([(0.92, 0.92, 0.9), (0.85, 0.82, 0.78), (0.25, 0.25, 0.27), (0.8, 0.75, 0.7)])), 0.04)
    x, y = _coords(h, w, ppm, rng.uniform(0, np.pi))
    turb = _fractal(rng, h, w, 0.3 * ppm, 5, 0.6)
    veins = np.abs(np.sin(2 * np.pi * (x / rng.uniform(0.2, 0.5) + 2.5 * turb)))
    v = veins ** rng.uniform(0.2, 0.5)
    vein_color = _jitter(rng, (0.4, 0.4, 0.42) if base.mean() > 0.5 else (0.85, 0.85, 0.85), 0.08)
    img = base * v[..., None] + vein_color * (1 - v[..., None])
    slab = rng.uniform(0.4, 0.8)
    fx, fy = x % slab, y % slab
    img[(fx < 0.002) | (fy < 0.002)] *= 0.8  # thin joints between slabs
    return img


def metal(rng, h, w, ppm):
    grey = rng.uniform(0.5, 0.75)
    base = np.array([grey, grey * rng.uniform(0.98, 1.02), grey * rng.uniform(1.0, 1.06)])
    brushed = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), sigmaX=max(1.0, 0.03 * ppm), sigmaY=0.5)
    brushed = (brushed - brushed.min()) / (np.ptp(brushed) + 1e-6)
    img = _colorize(base, 0.7 * brushed + 0.3 * _fractal(rng, h, w, 0.5 * ppm, 2), 0.3)
    if rng.random() < 0.5:  # diamond tread plate
        x, y = _coords(h, w, ppm, np.pi / 4)
        p = rng.uniform(0.025, 0.04)
        lug = (np.abs((x % p) - p / 2) < p * 0.12) & (np.abs((y % (2 * p)) - p) < p * 0.5)
        img[lug] *= 1.25
        img[np.roll(lug, 2, axis=0) & ~lug] *= 0.7
    return img


def paper(rng, h, w, ppm):
    if rng.random() < 0.4:  # cardboard: brown with corrugation
        base = _jitter(rng, (0.66, 0.5, 0.32), 0.05)
        x, _ = _coords(h, w, ppm, rng.choice([0.0, np.pi / 2]))
        v = 0.7 * (0.5 + 0.5 * np.sin(2 * np.pi * x / 0.008)) + 0.3 * _fractal(rng, h, w, 0.1 * ppm, 3)
        return _colorize(base, v, 0.15)
    base = _jitter(rng, (0.93, 0.92, 0.88), 0.04)
    fibres = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 1.2)
    img = _colorize(base, 0.5 * fibres + 0.5 * _fractal(rng, h, w, 0.15 * ppm, 3), 0.12)
    if rng.random() < 0.5:  # printed lines of text
        _, y = _coords(h, w, ppm, rng.uniform(-0.05, 0.05))
        pitch = rng.uniform(0.008, 0.012)
        text = ((y % pitch) < pitch * 0.35) & (rng.random((h, w)) < 0.6)
        img[text] *= 0.35
    return img


def wood(rng, h, w, ppm):
    base = _jitter(rng, tuple(rng.choice([(0.6, 0.4, 0.22), (0.75, 0.55, 0.35), (0.45, 0.28, 0.15), (0.82, 0.68, 0.48)])), 0.05)
    angle = rng.choice([0.0, np.pi / 2]) + rng.uniform(-0.05, 0.05)
    x, y = _coords(h, w, ppm, angle)
    plank_w, plank_l = rng.uniform(0.08, 0.2), rng.uniform(0.6, 1.5)
    row = np.floor(y / plank_w).astype(int)
    row -= row.min()
    shift = np.random.default_rng(int(rng.integers(1 << 31))).uniform(0, plank_l, row.max() + 1)[row]
    col = np.floor((x + shift) / plank_l).astype(int)
    plank_id = row * 7919 + col * 104729
    tone = 0.85 + 0.3 * ((np.sin(plank_id * 12.9898) * 43758.5453) % 1.0)
    turb = _fractal(rng, h, w, 0.1 * ppm, 3)
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * ((y % plank_w) / rng.uniform(0.006, 0.015) + 6.0 * turb + 0.3 * x))
    img = base * tone[..., None] * (0.8 + 0.25 * rings[..., None])
    seams = ((y % plank_w) < 0.0025) | (((x + shift) % plank_l) < 0.0025)
    img[seams] *= 0.45
    return img


GENERATORS: dict[str, Generator] = {
    "asphalt": asphalt, "grass": grass, "rock": rock, "sand": sand, "sky": sky, "snow": snow, "water": water,
    "carpet": carpet, "ceramic": ceramic, "cloth": cloth, "marble": marble, "metal": metal, "paper": paper,
    "wood": wood,
}


def make_texture(material: str, size_m: tuple[float, float], seed: int, px_per_m: float = 256.0,
                 max_px: int = 2048) -> np.ndarray:
    """An RGB uint8 texture of ``material`` covering ``size_m`` = (width along x, height along y) [m].

    Rows run along +y and columns along +x of the patch. The resolution is ``px_per_m``, reduced
    if a side would exceed ``max_px`` pixels.
    """
    gen = GENERATORS.get(material)
    if gen is None:
        raise TextureError(f"no texture for material {material!r}; known: {', '.join(GENERATORS)}")
    if min(size_m) <= 0:
        raise TextureError(f"texture size must be positive, got {size_m}")
    ppm = min(px_per_m, max_px / max(size_m))
    w, h = max(8, int(round(size_m[0] * ppm))), max(8, int(round(size_m[1] * ppm)))
    rng = np.random.default_rng([seed, sorted(GENERATORS).index(material)])
    return _finish(gen(rng, h, w, ppm).astype(np.float32))


def contact_sheet(materials: list[str], seeds: tuple[int, ...] = (0, 1, 2), tile_m: float = 0.5,
                  px_per_m: float = 256.0) -> np.ndarray:
    """A grid picture: one row per material, one column per seed, with the names written on it."""
    rows = []
    for name in materials:
        tiles = [make_texture(name, (tile_m, tile_m), s, px_per_m) for s in seeds]
        row = np.hstack([np.pad(t, ((2, 2), (2, 2), (0, 0)), constant_values=255) for t in tiles])
        label = np.full((row.shape[0], 120, 3), 255, np.uint8)
        cv2.putText(label, name, (6, row.shape[0] // 2 + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.hstack([label, row]))
    return np.vstack(rows)
