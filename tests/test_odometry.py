"""MonoOdometry on rendered corridor sequences (tests/scenes.py) with known trajectories.

Bound: on clean frames the ATE after Sim(3) is under 2 % of the path length, with every frame
located.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import scenes
from harness.eval.trajectory import evaluate_trajectory
from harness.vo.klt import KLTConfig, KLTTracker
from harness.vo.odometry import MonoOdometry, OdometryConfig

N = 60
ODO = OdometryConfig(init_parallax_px=15.0)  # 320x256 images: half the 640-px default parallax


_IMAGES: dict = {}


def _images(cam, Ts) -> list[np.ndarray]:
    """Rendered uint8 frames, cached per camera and trajectory (rendering dominates the test time)."""
    key = (cam.width, cam.height, tuple(cam.dist), Ts.tobytes())
    if key not in _IMAGES:
        tex = scenes.textures(seed=0)
        _IMAGES[key] = [scenes.to_u8(scenes.render(T, cam, tex)[0]) for T in Ts]
    return _IMAGES[key]


def _track(cam, Ts, gyro=False, undistort=True, blank=()):
    ts = scenes.stamps(len(Ts))
    tr = KLTTracker(KLTConfig(min_distance=20, undistort=undistort))
    images = _images(cam, Ts)
    out = []
    for k, T in enumerate(Ts):
        img = np.full((cam.height, cam.width), 128, np.uint8) if k in blank else images[k]
        imu = scenes.gyro_between(Ts[k - 1], T, ts[k - 1], ts[k]) if (k and gyro) else None
        out.append((tr.track(img, cam, int(ts[k]), imu), imu))
    return out


def _odometry(frames, cam, config=ODO):
    odo = MonoOdometry(config, cam)
    for tf, imu in frames:
        odo.step(tf, imu)
    return odo.result()


@pytest.fixture(scope="module")
def orbit():
    return scenes.orbit(N)


@pytest.fixture(scope="module")
def clean_frames(orbit):
    return _track(scenes.camera(), orbit)


def test_clean_orbit_recovered(orbit, clean_frames):
    r = _odometry(clean_frames, scenes.camera())
    gt = scenes.trajectory(orbit)
    m = evaluate_trajectory(gt, r.trajectory)
    assert r.init_frame is not None and r.init_frame <= 10
    assert r.reinitialisations == 0 and r.lost_frames == [] and r.status == "tracking"
    assert len(r.trajectory) == N and r.keyframes >= 5 and r.segments == [0]
    assert r.summary()["posed_frames"] == N and r.summary()["n_lost"] == 0
    assert not m.failed and m.coverage == 1.0
    assert gt.length_m > 3.5  # one lap: 3.9 m
    assert m.ate_percent < 2.0, m
    assert m.rpe_rot_deg < 1.0


def test_same_seed_same_result_and_other_seed_close(clean_frames):
    a = _odometry(clean_frames, scenes.camera(), OdometryConfig(init_parallax_px=15.0, seed=3))
    b = _odometry(clean_frames, scenes.camera(), OdometryConfig(init_parallax_px=15.0, seed=3))
    np.testing.assert_array_equal(a.trajectory.positions, b.trajectory.positions)
    c = _odometry(clean_frames, scenes.camera(), OdometryConfig(init_parallax_px=15.0, seed=4))
    gt = scenes.trajectory(scenes.orbit(N))
    assert evaluate_trajectory(gt, c.trajectory).ate_percent < 2.0


def test_gyro_prior(orbit):
    frames = _track(scenes.camera(), orbit, gyro=True)
    r = _odometry(frames, scenes.camera())
    m = evaluate_trajectory(scenes.trajectory(orbit), r.trajectory)
    assert r.reinitialisations == 0 and m.coverage == 1.0
    assert m.ate_percent < 2.0


def test_distorted_camera_needs_undistortion(orbit):
    cam = scenes.camera(dist=[-0.25, 0.06, 0.0, 0.0, 0.0])  # barrel, as on the real OBV frames
    gt = scenes.trajectory(orbit)
    good = evaluate_trajectory(gt, _odometry(_track(cam, orbit), cam).trajectory)
    raw = evaluate_trajectory(gt, _odometry(_track(cam, orbit, undistort=False), cam).trajectory)
    assert good.ate_percent < 2.0
    assert raw.failed or raw.ate_percent > 3 * good.ate_percent


def test_static_camera_never_initialises():
    Ts = np.array([scenes.pose([0, 0, 0])] * 12)
    r = _odometry(_track(scenes.camera(), Ts), scenes.camera())
    assert r.init_frame is None and len(r.trajectory) == 0 and r.status == "initialising"
    assert r.lost_frames == [] and r.frames == 12
    m = evaluate_trajectory(scenes.trajectory(scenes.orbit(12)), r.trajectory)
    assert m.failed and m.label() == "Fail" and math.isnan(m.ate_rmse)


def test_lost_then_reinitialised(orbit):
    blank = set(range(30, 38))  # the sensor shows nothing for 8 frames: every track is lost
    cfg = OdometryConfig(init_parallax_px=15.0, max_lost_frames=3)
    r = _odometry(_track(scenes.camera(), orbit, blank=blank), scenes.camera(), cfg)
    assert r.reinitialisations == 1 and len(r.segments) == 2 and r.segments[1] >= 38
    assert set(range(30, 38)) <= set(r.lost_frames)
    assert r.status == "tracking"
    located = set(int(t) for t in r.trajectory.t_ns)
    ts = scenes.stamps(N)
    assert all(int(ts[k]) in located for k in range(55, N))  # tracking again after the gap
    # the new segment's scale is a guess: whole-trajectory Sim(3) is honest about it, but each
    # segment alone is accurate
    gt = scenes.trajectory(orbit)
    seg2 = r.trajectory.t_ns >= ts[r.segments[1]]
    from harness.core.sequence import Trajectory

    part = Trajectory(r.trajectory.t_ns[seg2], r.trajectory.positions[seg2], r.trajectory.quats_wxyz[seg2])
    m2 = evaluate_trajectory(gt, part)
    assert not m2.failed and m2.ate_percent < 3.0


def test_reference_moves_on_while_camera_waits(orbit):
    # 12 frames standing still before the lap: with init_max_frames=5 the reference frame moves on
    # (its gyro window re-based), and initialisation happens once the camera moves
    cam = scenes.camera()
    images = [_images(cam, orbit)[0]] * 12 + _images(cam, orbit)[:30]
    Ts = np.concatenate([orbit[:1].repeat(12, axis=0), orbit[:30]])
    ts = scenes.stamps(len(Ts))
    tr = KLTTracker(KLTConfig(min_distance=20))
    odo = MonoOdometry(OdometryConfig(init_parallax_px=15.0, init_max_frames=5), cam)
    for k, img in enumerate(images):
        imu = scenes.gyro_between(Ts[k - 1], Ts[k], ts[k - 1], ts[k]) if k else None
        odo.step(tr.track(img, cam, int(ts[k]), imu), imu)
    r = odo.result()
    assert r.init_frame is not None and r.init_frame >= 12 and r.segments[0] >= 6
    m = evaluate_trajectory(scenes.trajectory(Ts), r.trajectory)
    assert not m.failed and m.ate_percent < 2.0


@pytest.mark.slow
def test_synthetic_sequence_clean_corridor():
    """The real synthetic world (harness.datasets.synthetic.sequence) at 320x256, fixed tone-map range, IMU on."""
    from harness.datasets.synthetic import sequence as synthetic
    from tidy.tonemap import fixed_range

    seq = synthetic.SyntheticSequence(scene="corridor", trajectory="circle", frames=90, noise="clean",
                                      width=320, height=256)
    tr = KLTTracker(KLTConfig(min_distance=15), seq.T_imu_cam)
    odo = MonoOdometry(OdometryConfig(init_parallax_px=12.5), seq.camera, seq.T_imu_cam)
    lo = hi = None
    for fr in seq.frames():
        if lo is None:  # one range for the whole sequence, from the first frame
            lo, hi = np.percentile(fr.image, [0.5, 99.5])
            lo, hi = lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)
        odo.step(tr.track(fixed_range(fr.image, lo, hi), seq.camera, fr.t_ns, fr.imu), fr.imu)
    r = odo.result()
    m = evaluate_trajectory(seq.ground_truth(), r.trajectory)
    assert r.reinitialisations == 0 and m.coverage > 0.9
    assert m.ate_percent < 2.0, m  # the module's bound


def _static_pattern_frames(n: int = 300, n_static: int = 120, n_moving: int = 30, seed: int = 0):
    """``n`` track frames of a camera that turns (gyro 0.5 rad/s about y) while ``n_static``
    features stay put (stuck to a fixed pattern) and ``n_moving`` short-lived scene features slide
    by 1 px a frame: the odometry cannot initialise, for hundreds of frames."""
    from harness.core.sequence import ImuBatch
    from harness.core.tracks import NEW, PERSISTENT, TrackFrame

    rng = np.random.default_rng(seed)
    static = rng.uniform([20, 20], [300, 236], (n_static, 2))
    moving0 = rng.uniform([20, 20], [300, 236], (n_moving, 2))
    ts = scenes.stamps(n)
    frames = []
    for k in range(n):
        life = k % 8  # scene features live 8 frames, then new ids
        mid = 10_000 + (k // 8) * n_moving + np.arange(n_moving)
        ids = np.concatenate([np.arange(n_static), mid]).astype(np.int64)
        pts = np.concatenate([static, moving0 + [life * 1.0, 0.0]])
        status = np.full(len(ids), PERSISTENT, np.int8)
        if k == 0:
            status[:] = NEW
        elif life == 0:
            status[n_static:] = NEW
        tf = TrackFrame(t_ns=int(ts[k]), ids=ids, pts=pts, pts_undist=pts.copy(), status=status,
                        track_len=np.ones(len(ids), np.int32), image_size=(320, 256))
        imu = None
        if k:
            t = np.linspace(ts[k - 1], ts[k], 6)[1:].astype(np.int64)
            imu = ImuBatch(t, np.tile([0.0, 0.5, 0.0], (len(t), 1)), np.tile([0.0, -9.81, 0.0], (len(t), 1)))
        frames.append((tf, imu))
    return frames


def test_long_stretch_without_initialisation_stays_finite():
    """Hundreds of frames on a static pattern: the rotation accumulated over the initialisation window
    stays a rotation (no overflow / NaN warnings: RuntimeWarning is an error here) and no
    initialisation happens on the pattern's zero parallax."""
    import warnings

    odo = MonoOdometry(OdometryConfig(), scenes.camera())
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        for tf, imu in _static_pattern_frames():
            odo.step(tf, imu)
    r = odo.result()
    assert r.init_frame is None and len(r.trajectory) == 0
    for _, _, _, _, R in odo._window:
        assert R is not None and np.all(np.isfinite(R))
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)


def _with_static_tracks(frames, n_static: int = 200, seed: int = 1):
    """The tracker's frames plus ``n_static`` features that never move (stuck to a fixed pattern),
    more than the scene's own: their zero flow holds the median parallax over all tracks at 0."""
    from harness.core.tracks import NEW, PERSISTENT, TrackFrame

    rng = np.random.default_rng(seed)
    pts = rng.uniform([5, 5], [315, 251], (n_static, 2))
    ids = np.arange(n_static, dtype=np.int64) + 10_000_000
    out = []
    for k, (tf, imu) in enumerate(frames):
        st = np.full(n_static, NEW if k == 0 else PERSISTENT, np.int8)
        out.append((TrackFrame(t_ns=tf.t_ns, ids=np.concatenate([tf.ids, ids]), pts=np.concatenate([tf.pts, pts]),
                               pts_undist=np.concatenate([tf.pts_undist, pts]), status=np.concatenate([tf.status, st]),
                               track_len=np.concatenate([tf.track_len, np.full(n_static, k + 1, np.int32)]),
                               image_size=tf.image_size), imu))  # fmt: skip
    return out


def test_static_pattern_tracks_do_not_stall_initialisation(orbit, clean_frames):
    """Tracks stuck to a fixed pattern outnumber the scene's: the parallax of the tracks that move
    still initialises (the median over all tracks never reached the threshold), and the static
    tracks stay out of the geometry (the ATE is that of the clean run)."""
    frames = _with_static_tracks(clean_frames)
    n_scene = np.mean([len(tf) for tf, _ in clean_frames])
    assert 200 > n_scene  # the pattern's tracks are the majority
    r = _odometry(frames, scenes.camera())
    m = evaluate_trajectory(scenes.trajectory(orbit), r.trajectory)
    assert r.init_frame is not None and r.init_frame <= 15, r.init_frame
    assert not m.failed and m.ate_percent < 2.0, m
