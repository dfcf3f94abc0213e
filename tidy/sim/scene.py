"""Synthetic indoor thermal scenes: axis-aligned boxes with painted temperature textures, ray cast.

A scene is a *shell* box the camera stands inside (walls, floor, ceiling) plus solid boxes seen
from outside (pillars, radiators, lamps, doors' frames, cabinets, desks, people). Each box face
carries a temperature texture in degrees Celsius, painted once per seed at 1 cm per texel:

* a smooth field: base temperature per material, a vertical gradient (warm air under the
  ceiling), warm spots in world space (the wall above a radiator, the ceiling around a lamp);
* fine structure so a KLT tracker has corners even at indoor contrast (a few C): value noise at
  four scales, panel seams, floor tiles, ceiling panels, doors with frames and handles, posters
  with text-like blocks, sockets, radiator fins.

Rendering: :mod:`tidy.sim.render`.

World frame: z up, metres. Temperatures: degrees Celsius.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from tidy.errors import TidyError

SCENES: tuple[str, ...] = ("corridor", "atrium", "room")

TEXEL_M = 0.01  # texture resolution at mip level 0
MIP_LEVELS = 5  # 1, 2, 4, 8, 16 cm
# Contrast of wall decals (doors, posters, boards, seams) relative to the values written below:
# chosen so a clean 640x512 frame, percentile tone-mapped, gives Shi-Tomasi >100 corners despite
# the lamps and people (which set the strongest corner, hence the relative quality threshold).
DECAL_GAIN = 2.0


# ------------------------------------------------------------------------------------------------
# Geometry


@dataclass
class Box:
    """Axis-aligned box ``lo..hi`` (metres). ``inside``: the camera is inside it (the shell)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    material: str
    inside: bool = False
    options: dict = field(default_factory=dict)

    def corners(self) -> np.ndarray:
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        idx = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        return np.where(idx == 0, lo, hi)


@dataclass(frozen=True)
class Spot:
    """A warm (or cold) spot in world space: Gaussian of ``sigma`` metres, ``amp`` Celsius."""

    center: tuple[float, float, float]
    sigma: float
    amp: float


def face_axes(axis: int) -> tuple[int, int]:
    """In-plane (u, v) world axes of a face with normal ``axis``: x->(y,z), y->(x,z), z->(x,y)."""
    return [(1, 2), (0, 2), (0, 1)][axis]


# ------------------------------------------------------------------------------------------------
# Texture painting (1-D coordinate vectors, separable masks: cheap even for 14 m x 9 m walls)


def _noise(nv: int, nu: int, scale_m: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth value noise with feature size ``scale_m``, unit std, float32 [nv, nu].

    Random values on a grid of ``scale_m`` cells, bicubic-interpolated to at most 8 samples per
    cell and then bilinearly to texels (a cubic pass straight to 1 cm texels over a whole 14 m x 9 m
    wall would dominate the painting time; 8 samples per cell leave no visible facets).
    """
    import cv2

    step = scale_m / TEXEL_M  # texels per noise cell
    gv, gu = int(np.ceil(nv / step)) + 2, int(np.ceil(nu / step)) + 2
    coarse = rng.standard_normal((gv, gu)).astype(np.float32)
    sub = min(step, 8.0)  # samples per cell of the intermediate grid
    mid = cv2.resize(coarse, (max(2, int(round(gu * sub))), max(2, int(round(gv * sub)))), interpolation=cv2.INTER_CUBIC)
    if sub == step:
        big = mid
    else:
        big = cv2.resize(mid, (max(2, int(round(gu * step))), max(2, int(round(gv * step)))), interpolation=cv2.INTER_LINEAR)
    return big[:nv, :nu] if big.shape[0] >= nv and big.shape[1] >= nu else cv2.resize(big, (nu, nv))


def _octaves(nv: int, nu: int, rng: np.random.Generator, amps=(0.05, 0.07, 0.10, 0.15), scales=(0.04, 0.12, 0.4, 1.5)) -> np.ndarray:
    out = np.zeros((nv, nu), np.float32)
    for a, s in zip(amps, scales):
        if a:
            out += np.float32(a) * _noise(nv, nu, s, rng)
    return out


def _step(x: np.ndarray, x0: float, x1: float, soft: float = TEXEL_M) -> np.ndarray:
    """1-D soft box: ~1 inside ``[x0, x1]``, 0 outside, edges one texel wide (float32)."""
    return np.clip(np.minimum(x - x0, x1 - x) / soft + 0.5, 0.0, 1.0).astype(np.float32)


def _lines(x: np.ndarray, period: float, width: float, phase: float = 0.0) -> np.ndarray:
    """1-D periodic thin lines (1 on a line of ``width`` metres every ``period``)."""
    d = np.abs(((x - phase) % period) - period / 2) - (period / 2 - width / 2)
    return np.clip(d / TEXEL_M + 0.5, 0.0, 1.0).astype(np.float32)


def _rect(tex: np.ndarray, u: np.ndarray, v: np.ndarray, u0, u1, v0, v1, value) -> None:
    """Add ``value`` (scalar or [nv, nu] array) inside a soft rectangle, in place."""
    mu, mv = _step(u, u0, u1), _step(v, v0, v1)
    iu, iv = np.nonzero(mu)[0], np.nonzero(mv)[0]
    if len(iu) == 0 or len(iv) == 0:
        return
    su, sv = slice(iu[0], iu[-1] + 1), slice(iv[0], iv[-1] + 1)
    m = mv[sv, None] * mu[None, su]
    val = value[sv, su] if isinstance(value, np.ndarray) else value
    tex[sv, su] += m * val


def _text_blocks(tex, u, v, u0, u1, v0, v1, amp, rng) -> None:
    """Rows of small rectangles (lines of text, pictograms) inside a poster or sign."""
    row_h = rng.uniform(0.03, 0.06)
    vv = v1 - 1.5 * row_h
    while vv - row_h > v0 + 0.02:
        uu = u0 + 0.03
        while uu < u1 - 0.05:
            w = rng.uniform(0.03, 0.15)
            if rng.random() < 0.8:
                _rect(tex, u, v, uu, min(uu + w, u1 - 0.03), vv - row_h * 0.7, vv, amp * rng.uniform(0.6, 1.0))
            uu += w + rng.uniform(0.02, 0.05)
        vv -= row_h * rng.uniform(1.4, 2.2)


def _paint_wall(u, v, rng, opts) -> np.ndarray:
    """Painted plaster wall: panels, skirting, doors, posters, sockets; ``v`` is height (m)."""
    nv, nu = len(v), len(u)
    base = opts.get("base", 21.0)
    smooth = np.full((nv, nu), base, np.float32) + _octaves(nv, nu, rng, amps=(0.08, 0.1, 0.12, 0.15))
    smooth += np.float32(0.35) * (v[:, None] / max(v[-1], 1.0)).astype(np.float32)  # warmer near the ceiling
    tex = np.zeros((nv, nu), np.float32)  # the decals, scaled by ``decal_gain`` at the end
    seam = _lines(u, opts.get("panel", 1.2), 0.012, rng.uniform(0, 1.2))
    tex -= np.float32(0.4) * seam[None, :]
    tex -= np.float32(0.12) * _lines(v, 1.0, 0.01, 0.45)[:, None]
    _rect(tex, u, v, u[0] - 1, u[-1] + 1, -1.0, 0.10, -0.5)  # skirting board
    _rect(tex, u, v, u[0] - 1, u[-1] + 1, 0.095, 0.11, 0.3)  # its top edge
    pos = u[0] + rng.uniform(0.3, 1.5)
    while pos < u[-1] - 1.0:
        kind = rng.choice(["door", "poster", "board", "window", "sign"], p=opts.get("p", [0.3, 0.25, 0.2, 0.1, 0.15]))
        if kind == "door" and opts.get("doors", True) and pos + 1.1 < u[-1]:
            w = 0.9
            _rect(tex, u, v, pos - 0.06, pos + w + 0.06, 0.0, 2.11, 0.9)  # frame (metal: low emissivity)
            leaf = rng.uniform(-1.2, -0.6) + _octaves(nv, nu, rng, amps=(0.05, 0.08, 0.08, 0.0))
            _rect(tex, u, v, pos, pos + w, 0.0, 2.05, leaf - 0.9)
            for pv in (0.35, 1.2):  # door panels
                _rect(tex, u, v, pos + 0.12, pos + w - 0.12, pv, pv + 0.7, 0.5)
                _rect(tex, u, v, pos + 0.15, pos + w - 0.15, pv + 0.03, pv + 0.67, -0.5)
            _rect(tex, u, v, pos + 0.08, pos + w - 0.08, 0.0, 0.25, -0.6)  # kick plate
            hu = pos + w - 0.12
            _rect(tex, u, v, hu - 0.08, hu + 0.02, 0.98, 1.02, 3.0)  # handle (touched: warm)
            _rect(tex, u, v, hu - 0.01, hu + 0.02, 0.9, 1.1, 1.0)
            _rect(tex, u, v, pos + w + 0.15, pos + w + 0.23, 1.05, 1.15, 1.0)  # light switch
            _rect(tex, u, v, pos + 0.25, pos + w - 0.25, 1.6, 1.75, -0.9)  # name plate
            _text_blocks(tex, u, v, pos + 0.25, pos + w - 0.25, 1.6, 1.75, 0.7, rng)
            pos += w + rng.uniform(0.8, 2.5)
        elif kind == "window" and opts.get("windows", False) and pos + 1.6 < u[-1]:
            w = rng.uniform(1.0, 1.5)
            top = min(v[-1] - 0.3, 2.4)
            _rect(tex, u, v, pos - 0.05, pos + w + 0.05, 0.85, top + 0.05, -1.5)  # frame
            glass = -3.0 + _octaves(nv, nu, rng, amps=(0.0, 0.1, 0.2, 0.4))  # cold glass (x decal gain)
            _rect(tex, u, v, pos, pos + w, 0.9, top, glass)
            _rect(tex, u, v, pos + w / 2 - 0.03, pos + w / 2 + 0.03, 0.9, top, 3.0)  # mullion
            pos += w + rng.uniform(0.6, 1.5)
        elif kind == "sign":
            w, h = rng.uniform(0.2, 0.4), rng.uniform(0.1, 0.25)
            vc = rng.uniform(1.6, 2.1)
            _rect(tex, u, v, pos, pos + w, vc, vc + h, rng.choice([-1, 1]) * rng.uniform(0.6, 1.2))
            _text_blocks(tex, u, v, pos, pos + w, vc, vc + h, rng.choice([-1, 1]) * 0.8, rng)
            pos += w + rng.uniform(0.5, 1.5)
        elif kind == "board" and pos + 1.4 < u[-1]:  # notice board with sheets of paper pinned on it
            w, h = rng.uniform(0.9, 1.3), rng.uniform(0.6, 0.9)
            vb = rng.uniform(0.95, 1.2)
            _rect(tex, u, v, pos - 0.02, pos + w + 0.02, vb - 0.02, vb + h + 0.02, 0.8)  # frame
            _rect(tex, u, v, pos, pos + w, vb, vb + h, -0.9)  # cork
            for _ in range(rng.integers(5, 11)):
                sw, sh = (0.21, 0.297) if rng.random() < 0.7 else (0.297, 0.21)
                su, sv = rng.uniform(pos, pos + w - sw), rng.uniform(vb, vb + h - sh)
                _rect(tex, u, v, su, su + sw, sv, sv + sh, rng.uniform(0.7, 1.5))
                _text_blocks(tex, u, v, su, su + sw, sv, sv + sh, -rng.uniform(0.4, 0.8), rng)
            pos += w + rng.uniform(0.3, 1.0)
        else:  # poster
            w, h = rng.uniform(0.4, 0.9), rng.uniform(0.5, 1.0)
            vc = rng.uniform(1.1, 1.4)
            if vc + h < v[-1] - 0.1:
                amp = rng.choice([-1, 1]) * rng.uniform(0.7, 1.4)
                _rect(tex, u, v, pos, pos + w, vc, vc + h, amp)
                _text_blocks(tex, u, v, pos, pos + w, vc, vc + h, -np.sign(amp) * rng.uniform(0.6, 1.0), rng)
            pos += w + rng.uniform(0.3, 1.0)
        if rng.random() < 0.4:  # a socket near the floor
            su = pos - rng.uniform(0.2, 0.4)
            _rect(tex, u, v, su, su + 0.08, 0.28, 0.36, 0.8)
            _rect(tex, u, v, su + 0.02, su + 0.06, 0.31, 0.33, 1.2)
    return smooth + np.float32(opts.get("decal_gain", DECAL_GAIN)) * tex


def _paint_floor(u, v, rng, opts) -> np.ndarray:
    nv, nu = len(v), len(u)
    tile = opts.get("tile", 0.6)
    tex = np.full((nv, nu), opts.get("base", 19.8), np.float32) + _octaves(nv, nu, rng, amps=(0.05, 0.06, 0.08, 0.12))
    iu = np.floor(u / tile).astype(int)
    iv = np.floor(v / tile).astype(int)
    tid = rng.standard_normal((iv.max() - iv.min() + 1, iu.max() - iu.min() + 1)).astype(np.float32)
    tex += np.float32(0.4) * tid[(iv - iv.min())[:, None], (iu - iu.min())[None, :]]
    grout = np.maximum(_lines(u, tile, 0.015)[None, :], _lines(v, tile, 0.015)[:, None])
    tex += np.float32(0.8) * grout
    for _ in range(int(0.05 * nu * nv * TEXEL_M**2) + 2):  # scuffs / stains
        cu, cv_ = rng.uniform(u[0], u[-1]), rng.uniform(v[0], v[-1])
        s = rng.uniform(0.05, 0.2)
        _rect(tex, u, v, cu, cu + s, cv_, cv_ + s * rng.uniform(0.3, 1.0), rng.uniform(-0.6, 0.6))
    return tex


def _paint_ceiling(u, v, rng, opts) -> np.ndarray:
    nv, nu = len(v), len(u)
    p = opts.get("panel", 0.6)
    tex = np.full((nv, nu), opts.get("base", 22.6), np.float32) + _octaves(nv, nu, rng, amps=(0.04, 0.05, 0.08, 0.1))
    iu = np.floor(u / p).astype(int)
    iv = np.floor(v / p).astype(int)
    pid = rng.standard_normal((iv.max() - iv.min() + 1, iu.max() - iu.min() + 1)).astype(np.float32)
    tex += np.float32(0.35) * pid[(iv - iv.min())[:, None], (iu - iu.min())[None, :]]
    tbar = np.maximum(_lines(u, p, 0.025)[None, :], _lines(v, p, 0.025)[:, None])
    tex -= np.float32(1.0) * tbar
    return tex


def _paint_solid(material: str, axis: int, side: int, u, v, rng, opts) -> np.ndarray:
    """Textures of solid boxes; ``axis``/``side`` say which face (axis 2, side 1 = top)."""
    nv, nu = len(v), len(u)
    top = axis == 2 and side == 1
    if material == "lamp":
        tex = np.full((nv, nu), 25.0, np.float32)
        # Three fluorescent tubes along the lamp's long axis, under a diffuser.
        long_u = (u[-1] - u[0]) >= (v[-1] - v[0])
        x = v if long_u else u
        x0, x1 = x[0], x[-1]
        for k in range(3):
            c = x0 + (k + 1) * (x1 - x0) / 4
            m = _step(x, c - 0.02, c + 0.02, 0.015) * np.float32(3.0)
            tex += m[:, None] if long_u else m[None, :]
        return tex + _octaves(nv, nu, rng, amps=(0.1, 0.2, 0.0, 0.0))
    if material == "radiator":
        tex = np.full((nv, nu), opts.get("base", 36.0), np.float32)
        if axis != 2:
            fins = np.cos(2 * np.pi * u / 0.045).astype(np.float32)
            tex += np.float32(1.5) * fins[None, :]
            tex -= np.float32(3.0) * (1.0 - (v - v[0]) / max(v[-1] - v[0], 0.1))[:, None].astype(np.float32)
        return tex + _octaves(nv, nu, rng, amps=(0.1, 0.1, 0.2, 0.0))
    if material == "person":
        tex = np.full((nv, nu), opts.get("base", 29.0), np.float32) + _octaves(nv, nu, rng, amps=(0.15, 0.3, 0.4, 0.3))
        if axis == 2:
            return tex + np.float32(2.0 if top else -2.0)
        h = v - v[0]
        H = v[-1] - v[0]
        head = _step(h, H - 0.24, H + 1.0, 0.03)
        tex += np.float32(4.5) * head[:, None]
        tex += np.float32(-1.5) * _step(h, -1, 0.85, 0.03)[:, None]  # trousers: cooler
        tex += np.float32(1.5) * _step(h, H - 0.32, H - 0.24, 0.02)[:, None]  # neck
        w = u[-1] - u[0]
        belt = _step(h, 0.85, 0.9)[:, None] * _step(u, u[0] + 0.05 * w, u[-1] - 0.05 * w)[None, :]
        tex -= np.float32(1.0) * belt
        return tex
    if material == "pillar":
        tex = np.full((nv, nu), opts.get("base", 20.6), np.float32) + _octaves(nv, nu, rng, amps=(0.08, 0.1, 0.15, 0.2))
        if axis != 2:
            tex -= np.float32(0.3) * _lines(v, 0.3, 0.01)[:, None]
            tex -= np.float32(0.2) * _lines(u, 0.6, 0.01, 0.1)[None, :]
            _rect(tex, u, v, u[0] + 0.1, u[0] + 0.3, 1.3, 1.6, rng.uniform(-0.8, 0.8))
        return tex
    if material == "cabinet":
        tex = np.full((nv, nu), opts.get("base", 20.9), np.float32) + _octaves(nv, nu, rng, amps=(0.03, 0.05, 0.05, 0.05))
        if axis != 2:
            tex -= np.float32(0.35) * _lines(v, opts.get("drawer", 0.35), 0.01, v[0])[:, None]
            tex -= np.float32(0.3) * _lines(u, max(u[-1] - u[0], 0.2) / 2, 0.01, u[0])[None, :]
            for vv in np.arange(v[0] + 0.25, v[-1] - 0.05, opts.get("drawer", 0.35)):
                cu = (u[0] + u[-1]) / 2
                _rect(tex, u, v, cu - 0.08, cu + 0.08, vv - 0.01, vv + 0.01, 0.8)
        return tex
    if material == "desk":
        tex = np.full((nv, nu), opts.get("base", 21.2), np.float32) + _octaves(nv, nu, rng, amps=(0.04, 0.06, 0.08, 0.0))
        if top:
            for _ in range(4):  # papers, a keyboard, a warm mug
                cu, cv_ = rng.uniform(u[0] + 0.1, u[-1] - 0.4), rng.uniform(v[0] + 0.05, v[-1] - 0.3)
                _rect(tex, u, v, cu, cu + 0.21, cv_, cv_ + 0.3, -0.4)
            cu, cv_ = rng.uniform(u[0] + 0.1, u[-1] - 0.2), rng.uniform(v[0] + 0.05, v[-1] - 0.2)
            _rect(tex, u, v, cu, cu + 0.08, cv_, cv_ + 0.08, 25.0)
        return tex
    if material == "monitor":
        tex = np.full((nv, nu), 25.5, np.float32) + _octaves(nv, nu, rng, amps=(0.05, 0.1, 0.1, 0.0))
        if axis != 2:
            w, h = u[-1] - u[0], v[-1] - v[0]
            _rect(tex, u, v, u[0] + 0.02, u[0] + w - 0.02, v[0] + 0.02, v[0] + h - 0.03, 2.5)
        return tex
    if material == "bench":
        tex = np.full((nv, nu), 20.4, np.float32) + _octaves(nv, nu, rng, amps=(0.05, 0.08, 0.1, 0.0))
        if top:  # slats along the bench's long side
            if (v[-1] - v[0]) < (u[-1] - u[0]):
                tex -= np.float32(0.4) * _lines(v, 0.12, 0.01)[:, None]
            else:
                tex -= np.float32(0.4) * _lines(u, 0.12, 0.01)[None, :]
        return tex
    if material == "exit_sign":  # illuminated sign hanging from the ceiling: warm, with lettering
        tex = np.full((nv, nu), 24.5, np.float32) + _octaves(nv, nu, rng, amps=(0.05, 0.05, 0.0, 0.0))
        if axis != 2 and (u[-1] - u[0]) > 0.1:
            _rect(tex, u, v, u[0] + 0.02, u[-1] - 0.02, v[0] + 0.02, v[-1] - 0.02, 1.5)
            _text_blocks(tex, u, v, u[0] + 0.02, u[-1] - 0.02, v[0] + 0.02, v[-1] - 0.02, -1.5, rng)
        return tex
    if material == "extinguisher":
        tex = np.full((nv, nu), 19.5, np.float32) + _octaves(nv, nu, rng, amps=(0.05, 0.05, 0.0, 0.0))
        _rect(tex, u, v, u[0] - 1, u[-1] + 1, v[0] + 0.15, v[0] + 0.3, 0.6)
        return tex
    raise TidyError(f"synthetic: no painter for material {material!r}")


# ------------------------------------------------------------------------------------------------
# Scene


@dataclass
class SceneSpec:
    """What a scene builder returns: the shell, the solids, warm spots and the walkable region."""

    name: str
    shell: Box
    solids: list[Box]
    spots: list[Spot]
    region: "object"  # trajectories.WalkRegion


class Scene:
    """A painted scene ready for ray casting: boxes, face tables and the texture atlas (mipmapped).

    Face ``f`` of box ``b`` has global id ``6 * b + 2 * axis + side`` (side 0 = low coordinate).
    Box 0 is the shell. Tables are indexed ``[level, face]``.
    """

    def __init__(self, spec: SceneSpec, seed: int = 0):
        import cv2

        self.name = spec.name
        self.spec = spec
        self.region = spec.region
        self.boxes = [spec.shell] + list(spec.solids)
        nb = len(self.boxes)
        self.lo = np.array([b.lo for b in self.boxes], np.float64)
        self.hi = np.array([b.hi for b in self.boxes], np.float64)
        nf = 6 * nb
        L = MIP_LEVELS
        self.n_faces = nf
        self.offset = np.zeros((L, nf), np.int64)
        self.nu0 = np.zeros(nf, np.int32)  # padded level-0 texture size; level l is >> l
        self.nv0 = np.zeros(nf, np.int32)
        self.u0 = np.zeros(nf, np.float32)
        self.v0 = np.zeros(nf, np.float32)
        self.normal_axis = np.zeros(nf, np.int8)
        chunks: list[np.ndarray] = []
        total = 0
        rng_root = np.random.SeedSequence([seed, 77, SCENES.index(spec.name) if spec.name in SCENES else 99])
        face_rngs = rng_root.spawn(nf)
        for b, box in enumerate(self.boxes):
            for axis in range(3):
                ua, va = face_axes(axis)
                for side in (0, 1):
                    f = 6 * b + 2 * axis + side
                    rng = np.random.default_rng(face_rngs[f])
                    u0, u1 = box.lo[ua], box.hi[ua]
                    v0, v1 = box.lo[va], box.hi[va]
                    # Texels are exactly TEXEL_M; the texture is edge-padded to a multiple of
                    # 2**(L-1) so every mip level halves exactly and shares the level-0 mapping.
                    nu = max(2, int(np.ceil((u1 - u0) / TEXEL_M - 1e-6)))
                    nv = max(2, int(np.ceil((v1 - v0) / TEXEL_M - 1e-6)))
                    u = u0 + (np.arange(nu) + 0.5) * TEXEL_M
                    v = v0 + (np.arange(nv) + 0.5) * TEXEL_M
                    tex = self._paint(box, axis, side, u, v, rng)
                    tex = self._apply_spots(tex, axis, box.hi[axis] if side else box.lo[axis], u, v, spec.spots)
                    q = 2 ** (L - 1)
                    pu, pv = max(2 * q, -(-nu // q) * q), max(2 * q, -(-nv // q) * q)
                    level = np.pad(tex.astype(np.float32), ((0, pv - nv), (0, pu - nu)), mode="edge")
                    self.u0[f], self.v0[f] = u0, v0
                    self.normal_axis[f] = axis
                    self.nu0[f], self.nv0[f] = pu, pv
                    for lv in range(L):
                        if lv:
                            h, w = level.shape
                            level = cv2.resize(level, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
                        self.offset[lv, f] = total
                        chunks.append(level.reshape(-1))
                        total += level.size
        self.atlas = np.concatenate(chunks).astype(np.float32)
        if self.atlas.size >= 2**31:
            raise TidyError(f"synthetic: scene {spec.name!r} texture atlas too large ({self.atlas.size} texels)")
        self.offset_flat = self.offset.reshape(-1).astype(np.int32)  # [level * n_faces + face]
        self.level_scale = (1.0 / (TEXEL_M * 2.0 ** np.arange(L))).astype(np.float32)  # texels per metre
        self.temp_range = (float(self.atlas.min()), float(self.atlas.max()))

    def _paint(self, box: Box, axis: int, side: int, u, v, rng) -> np.ndarray:
        if box.inside:
            if axis == 2:
                return (_paint_ceiling if side else _paint_floor)(u, v, rng, box.options.get("ceiling" if side else "floor", {}))
            wall_opts = dict(box.options.get("wall", {}))
            wall_opts.update(box.options.get(f"wall{axis}{side}", {}))
            return _paint_wall(u, v - v[0] + 0.5 * (v[1] - v[0]), rng, wall_opts)
        return _paint_solid(box.material, axis, side, u, v, rng, box.options)

    @staticmethod
    def _apply_spots(tex, axis, plane, u, v, spots) -> np.ndarray:
        ua, va = face_axes(axis)
        for s in spots:
            c = np.asarray(s.center, dtype=np.float64)
            d2n = (plane - c[axis]) ** 2
            gu = np.exp(-((u - c[ua]) ** 2) / (2 * s.sigma**2))
            gv = np.exp(-((v - c[va]) ** 2) / (2 * s.sigma**2))
            k = s.amp * np.exp(-d2n / (2 * s.sigma**2))
            iu, iv = np.nonzero(abs(k) * gu > 1e-4)[0], np.nonzero(gv > 1e-4)[0]
            if len(iu) and len(iv) and abs(k) * gu.max() * gv.max() > 1e-3:
                su, sv = slice(iu[0], iu[-1] + 1), slice(iv[0], iv[-1] + 1)
                tex[sv, su] += np.float32(k) * np.outer(gv[sv], gu[su]).astype(np.float32)
        return tex


# ------------------------------------------------------------------------------------------------
# Scene builders


def _corridor():
    from tidy.sim.trajectories import WalkRegion

    L, W, H = 26.0, 2.6, 2.8
    y0, y1 = -W / 2, W / 2
    shell = Box((-2.0, y0, 0.0), (L - 2.0, y1, H), "shell", inside=True,
                options={"wall": {"panel": 1.2}, "wall01": {"doors": True, "p": [0.3, 0.25, 0.25, 0.0, 0.2]},
                         "wall00": {"doors": True}})  # fmt: skip
    solids, spots = [], []
    for k, x in enumerate(np.arange(-0.5, L - 2.5, 2.6)):  # ceiling lamps
        solids.append(Box((x, -0.35, H - 0.06), (x + 1.2, 0.35, H), "lamp"))
        spots.append(Spot((x + 0.6, 0.0, H), 0.6, 1.0))
    for x, side in ((3.2, 1), (8.8, -1), (14.0, 1), (19.5, -1)):  # radiators on the walls
        ys = (y1 - 0.1, y1) if side > 0 else (y0, y0 + 0.1)
        solids.append(Box((x, ys[0], 0.15), (x + 1.0, ys[1], 0.75), "radiator"))
        spots.append(Spot((x + 0.5, side * W / 2, 1.0), 0.45, 1.6))
    for x in (5.0, 12.5, 18.0):  # exit signs across the corridor, hanging from the ceiling
        solids.append(Box((x, -0.2, H - 0.45), (x + 0.04, 0.2, H - 0.25), "exit_sign"))
        solids.append(Box((x + 0.01, -0.01, H - 0.25), (x + 0.03, 0.01, H), "cabinet"))
    for x, y in ((4.1, y1 - 0.05), (7.6, y0), (9.4, y1 - 0.05), (13.3, y0), (15.2, y1 - 0.05)):  # wall boxes
        solids.append(Box((x, y, 1.45), (x + 0.12, y + 0.05, 1.6), "exit_sign"))
    solids.append(Box((6.0, y0, 0.0), (6.6, y0 + 0.45, 1.9), "cabinet"))
    solids.append(Box((11.5, y1 - 0.4, 0.0), (13.0, y1, 0.45), "bench"))
    solids.append(Box((10.2, y0, 0.55), (10.4, y0 + 0.15, 1.0), "extinguisher"))
    solids.append(Box((16.0, 0.3, 0.0), (16.4, 0.6, 1.76), "person"))
    solids.append(Box((21.0, -0.8, 0.0), (21.35, -0.5, 1.68), "person", options={"base": 28.0}))
    solids.append(Box((L - 3.0, y0, 0.0), (L - 2.6, y0 + 0.4, H), "pillar"))
    solids.append(Box((L - 3.0, y1 - 0.4, 0.0), (L - 2.6, y1, H), "pillar"))
    region = WalkRegion(cx=2.2, cy=0.0, ax=2.0, ay=0.45, z=1.45, yaw0=0.0)
    return SceneSpec("corridor", shell, solids, spots, region)


def _atrium():
    from tidy.sim.trajectories import WalkRegion

    S, H = 7.0, 9.0
    shell = Box((-S, -S, 0.0), (S, S, H), "shell", inside=True,
                options={"wall": {"panel": 2.0, "windows": True, "p": [0.25, 0.2, 0.2, 0.2, 0.15]},
                         "floor": {"tile": 0.8}, "ceiling": {"panel": 1.2, "base": 23.5}})  # fmt: skip
    solids, spots = [], []
    for px in (-4.5, 4.5):
        for py in (-4.5, 4.5):
            solids.append(Box((px - 0.3, py - 0.3, 0.0), (px + 0.3, py + 0.3, H), "pillar"))
    for px in (-3.0, 0.0, 3.0):
        for py in (-3.0, 0.0, 3.0):
            solids.append(Box((px - 0.4, py - 0.4, H - 0.1), (px + 0.4, py + 0.4, H), "lamp"))
            spots.append(Spot((px, py, H), 1.0, 1.2))
    solids.append(Box((5.5, -2.0, 0.0), (6.1, 2.0, 0.45), "bench"))
    solids.append(Box((-2.0, 5.6, 0.0), (2.0, 6.2, 0.45), "bench"))
    for x, y in ((6.9, -4.0), (-6.9, 1.0), (2.0, -6.9)):
        ax_ = 0 if abs(x) > 6 else 1
        lo = [x - 0.5, y - 0.5, 0.15]
        hi = [x + 0.5, y + 0.5, 0.75]
        if ax_ == 0:
            lo[0], hi[0] = (x - 0.1, S) if x > 0 else (-S, x + 0.1)
        else:
            lo[1], hi[1] = (-S, y + 0.1)
        solids.append(Box(tuple(lo), tuple(hi), "radiator"))
        spots.append(Spot((x, y, 1.0), 0.5, 1.5))
    solids.append(Box((4.0, 2.5, 0.0), (4.4, 2.85, 1.75), "person"))
    solids.append(Box((-5.0, -3.0, 0.0), (-4.6, -2.7, 1.8), "person", options={"base": 28.5}))
    solids.append(Box((5.6, 4.6, 0.0), (6.3, 5.4, 1.1), "desk"))
    solids.append(Box((-6.5, -6.5, 0.0), (-5.8, -5.9, 2.0), "cabinet"))
    region = WalkRegion(cx=0.0, cy=0.0, ax=2.6, ay=2.2, z=1.45, yaw0=0.0)
    return SceneSpec("atrium", shell, solids, spots, region)


def _room():
    from tidy.sim.trajectories import WalkRegion

    X, Y, H = 3.8, 2.6, 2.9
    shell = Box((-X, -Y, 0.0), (X, Y, H), "shell", inside=True,
                options={"wall": {"panel": 0.9, "windows": True}, "wall01": {"windows": False},
                         "floor": {"tile": 0.5}})  # fmt: skip
    solids, spots = [], []
    solids.append(Box((2.4, -2.0, 0.0), (X, 0.0, 0.75), "desk"))
    solids.append(Box((2.6, -1.5, 0.75), (2.7, -0.9, 1.15), "monitor"))
    solids.append(Box((2.6, -0.8, 0.75), (2.7, -0.3, 1.1), "monitor"))
    solids.append(Box((1.6, -1.5, 0.0), (2.0, -1.1, 1.25), "person"))  # someone sitting
    solids.append(Box((-X, 1.6, 0.0), (-2.6, Y, 1.9), "cabinet"))
    solids.append(Box((-1.0, Y - 0.6, 0.0), (1.2, Y, 0.75), "desk"))
    solids.append(Box((0.1, Y - 0.3, 0.75), (0.7, Y - 0.2, 1.15), "monitor"))
    solids.append(Box((2.2, Y - 0.1, 0.15), (3.2, Y, 0.7), "radiator"))
    spots.append(Spot((2.7, Y, 1.0), 0.45, 1.5))
    solids.append(Box((-X, -2.3, 0.0), (-3.3, -0.9, 0.8), "cabinet", options={"drawer": 0.25}))
    for px in (-1.8, 1.8):
        solids.append(Box((px - 0.6, -0.3, H - 0.05), (px + 0.6, 0.3, H), "lamp"))
        spots.append(Spot((px, 0.0, H), 0.6, 1.0))
    region = WalkRegion(cx=-0.3, cy=-0.4, ax=1.2, ay=0.6, z=1.4, yaw0=0.0)
    return SceneSpec("room", shell, solids, spots, region)


_BUILDERS = {"corridor": _corridor, "atrium": _atrium, "room": _room}


@lru_cache(maxsize=6)
def build_scene(name: str, seed: int = 0) -> Scene:
    """The named scene painted with ``seed`` (cached: painting takes a second or so)."""
    if name not in _BUILDERS:
        raise TidyError(f"synthetic: unknown scene {name!r}; choose one of {list(SCENES)}")
    return Scene(_BUILDERS[name](), seed=seed)
