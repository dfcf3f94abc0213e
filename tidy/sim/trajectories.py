"""Smooth camera paths through a synthetic scene (the camera half of the synthetic world).

Their IMU readings are simulated in the harness (``harness.datasets.synthetic.imu_sim``).

Conventions:

* World frame: z up, gravity ``g_w = (0, 0, -9.81)`` m/s^2, metres.
* Camera frame: OpenCV (x right, y down, z forward). Poses are ``T_world_cam``.
* Every path is a finite sum of sinusoids in position and in yaw/pitch/roll, so position,
  velocity, acceleration, orientation, angular velocity and angular acceleration are all closed
  form (the path is C-infinity) and the IMU computed from them is exactly consistent with the
  ground truth; nothing is differentiated numerically.
* Orientation: ``R_world_cam = Rz(yaw) @ Ry(pitch) @ Rx(roll) @ R_BODY_CAM`` where the body frame
  is x forward, y left, z up, and ``R_BODY_CAM`` makes the camera look along body +x.

Named paths (``circle``, ``linear``, ``eight``) scale to the scene's walkable region and are
periodic, so any number of frames stays inside the scene. ``walk`` goes forward from the region's
start along its heading and does not come back: it stays inside the corridor for its first 20 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidy.errors import TidyError

GRAVITY_W = np.array([0.0, 0.0, -9.81])

# Columns are the camera axes (x right, y down, z forward) in the body frame (x fwd, y left, z up).
R_BODY_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

TRAJECTORIES: tuple[str, ...] = ("circle", "linear", "eight", "static", "walk")


# ------------------------------------------------------------------------------------------------
# Sums of sinusoids with closed-form derivatives


@dataclass(frozen=True)
class Sinusoids:
    """``f(t) = c + rate t + sum_k a_k sin(w_k t + p_k)``; ``terms`` holds ``(a_k, w_k, p_k)``."""

    c: float = 0.0
    terms: tuple[tuple[float, float, float], ...] = ()
    rate: float = 0.0

    def eval(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative (0, 1 or 2) at times ``t`` [N] seconds."""
        t = np.asarray(t, dtype=np.float64)
        out = np.full(t.shape, (self.c if order == 0 else self.rate if order == 1 else 0.0))
        if order == 0 and self.rate:
            out += self.rate * t
        for a, w, p in self.terms:
            ph = w * t + p
            if order == 0:
                out += a * np.sin(ph)
            elif order == 1:
                out += a * w * np.cos(ph)
            else:
                out -= a * w * w * np.sin(ph)
        return out


def _wobble(rng: np.random.Generator, amp_rad: float) -> tuple[tuple[float, float, float], ...]:
    """Handheld jitter: three sinusoids at 0.3-1.3 Hz with total amplitude about ``amp_rad``."""
    freqs = rng.uniform(0.3, 1.3, 3)
    amps = amp_rad * rng.uniform(0.3, 0.6, 3)
    phases = rng.uniform(0, 2 * np.pi, 3)
    return tuple((float(a), float(2 * np.pi * f), float(p)) for a, f, p in zip(amps, freqs, phases))


# ------------------------------------------------------------------------------------------------
# Paths


@dataclass(frozen=True)
class WalkRegion:
    """Where a camera may go in a scene: centre ``(x, y)``, half extents ``(ax, ay)``, eye height ``z``."""

    cx: float
    cy: float
    ax: float
    ay: float
    z: float = 1.4
    yaw0: float = 0.0  # the direction the camera mostly looks (rad, about world z; 0 = +x)


@dataclass
class PathState:
    """Camera kinematics at ``N`` instants (world frame, SI units)."""

    t: np.ndarray  # [N] s
    p: np.ndarray  # [N, 3] camera position
    v: np.ndarray  # [N, 3]
    a: np.ndarray  # [N, 3]
    R: np.ndarray  # [N, 3, 3] R_world_cam
    Rd: np.ndarray  # [N, 3, 3] dR/dt
    Rdd: np.ndarray  # [N, 3, 3] d2R/dt2

    @property
    def omega_cam(self) -> np.ndarray:
        """Angular velocity in the camera frame [N, 3] rad/s: ``vee(R^T dR/dt)``."""
        W = np.einsum("nji,njk->nik", self.R, self.Rd)
        return np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)


def _rot(axis: int, ang: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrices about a body axis [N, 3, 3] and the generator K (dR/dang = R @ K)."""
    c, s = np.cos(ang), np.sin(ang)
    n = len(ang)
    R = np.zeros((n, 3, 3))
    K = np.zeros((3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[:, axis, axis] = 1.0
    R[:, i, i] = c
    R[:, j, j] = c
    R[:, i, j] = -s
    R[:, j, i] = s
    K[i, j] = -1.0
    K[j, i] = 1.0
    return R, K


@dataclass(frozen=True)
class CameraPath:
    """A named, smooth camera path: position and yaw/pitch/roll as :class:`Sinusoids` of time."""

    name: str
    x: Sinusoids
    y: Sinusoids
    z: Sinusoids
    yaw: Sinusoids
    pitch: Sinusoids
    roll: Sinusoids

    def state(self, t) -> PathState:
        """Kinematics at times ``t`` (seconds since the path's start, any shape -> flattened)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64)).reshape(-1)
        pos = [np.stack([s.eval(t, k) for s in (self.x, self.y, self.z)], axis=1) for k in range(3)]
        mats, dmats, ddmats = [], [], []
        for axis, s in ((2, self.yaw), (1, self.pitch), (0, self.roll)):
            th, thd, thdd = s.eval(t, 0), s.eval(t, 1), s.eval(t, 2)
            R, K = _rot(axis, th)
            Rd = (R @ K) * thd[:, None, None]
            Rdd = (R @ K @ K) * (thd**2)[:, None, None] + (R @ K) * thdd[:, None, None]
            mats.append(R)
            dmats.append(Rd)
            ddmats.append(Rdd)
        A, B, C = mats
        Ad, Bd, Cd = dmats
        Add, Bdd, Cdd = ddmats
        R = A @ B @ C
        Rd = Ad @ B @ C + A @ Bd @ C + A @ B @ Cd
        Rdd = (
            Add @ B @ C + A @ Bdd @ C + A @ B @ Cdd
            + 2.0 * (Ad @ Bd @ C + Ad @ B @ Cd + A @ Bd @ Cd)
        )  # fmt: skip
        Rb = R_BODY_CAM
        return PathState(t, pos[0], pos[1], pos[2], R @ Rb, Rd @ Rb, Rdd @ Rb)

    def mean_speed(self, duration_s: float = 20.0) -> float:
        t = np.linspace(0.0, duration_s, 2001)
        return float(np.linalg.norm(self.state(t).v, axis=1).mean())


def make_path(name: str, region: WalkRegion, speed: float = 0.75, seed: int = 0) -> CameraPath:
    """The named path scaled to ``region``, with mean speed about ``speed`` m/s.

    * ``circle``: an ellipse filling the region, the camera looking mostly along ``yaw0`` with a
      slow +-17 deg yaw swing (so the view has parallax and rotation).
    * ``linear``: back and forth along the region's x axis with a walking sway.
    * ``eight``: a figure eight (Lissajous 1:2).

    * ``walk``: forward along +x from the region's low-x end at ``speed``, with a slow lateral
      sway, a gentle yaw swing (+-6 deg) and the head bob; it does not turn back.

    * ``static``: the camera held still at the region's centre (for fixed-pattern tests and
      noise calibration; the IMU then reads gravity plus noise).

    All moving paths add a walking bob (1.8 Hz, 1.5 cm) and handheld rotation jitter (a few degrees,
    0.3-1.3 Hz). ``seed`` only varies the jitter's phases and frequencies; the default seed 0
    gives the same path for every sequence seed unless asked otherwise.
    """
    if name not in TRAJECTORIES:
        raise TidyError(f"synthetic: unknown trajectory {name!r}; choose one of {list(TRAJECTORIES)}")
    if name == "static":
        c = Sinusoids
        return CameraPath(name, c(region.cx), c(region.cy), c(region.z), c(region.yaw0), c(np.deg2rad(2.0)), c(0.0))
    rng = np.random.default_rng([seed, 9001, TRAJECTORIES.index(name)])
    ax, ay = region.ax, region.ay
    bob = (0.015, 2 * np.pi * 1.8, 0.0)
    if name == "circle":
        perim = np.pi * (3 * (ax + ay) - np.sqrt((3 * ax + ay) * (ax + 3 * ay)))  # Ramanujan
        w = 2 * np.pi * speed / perim
        x = Sinusoids(region.cx, ((ax, w, 0.0),))
        y = Sinusoids(region.cy, ((-ay, w, np.pi / 2),))
        yaw_terms = ((0.30, w, 0.0),)
    elif name == "linear":
        w = speed * np.pi / (2 * ax)
        x = Sinusoids(region.cx, ((ax, w, 0.0),))
        y = Sinusoids(region.cy, ((0.03, 2 * np.pi * 0.9, 0.0), (0.25 * ay, 0.5 * w, 0.3)))
        yaw_terms = ((0.15, 0.7 * w + 0.2, 0.5),)
    elif name == "walk":
        x = Sinusoids(region.cx - region.ax, ((0.04, 2 * np.pi * 0.9, 0.0),), rate=speed)
        y = Sinusoids(region.cy, ((0.15, 2 * np.pi * 0.07, 0.4), (0.02, 2 * np.pi * 0.9, 1.2)))
        yaw_terms = ((np.deg2rad(6.0), 2 * np.pi * 0.11, 0.3), (np.deg2rad(3.0), 2 * np.pi * 0.23, 2.0))
    else:  # eight
        # Mean speed of the 1:2 Lissajous with unit w, found numerically once.
        tt = np.linspace(0, 2 * np.pi, 4001)
        unit = np.mean(np.hypot(ax * np.cos(tt), 2 * ay * np.cos(2 * tt)))
        w = speed / unit
        x = Sinusoids(region.cx, ((ax, w, 0.0),))
        y = Sinusoids(region.cy, ((ay, 2 * w, 0.0),))
        yaw_terms = ((0.35, w, np.pi / 3),)
    z = Sinusoids(region.z, (bob, (0.05, 0.37, 1.0)))
    yaw = Sinusoids(region.yaw0, yaw_terms + _wobble(rng, np.deg2rad(2.5)))
    pitch = Sinusoids(np.deg2rad(2.0), ((np.deg2rad(3.0), 0.41, 0.2),) + _wobble(rng, np.deg2rad(1.5)))
    roll = Sinusoids(0.0, ((np.deg2rad(2.0), 0.53, 1.1),) + _wobble(rng, np.deg2rad(1.0)))
    return CameraPath(name, x, y, z, yaw, pitch, roll)
