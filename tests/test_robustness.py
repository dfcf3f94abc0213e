"""The bad-input corpus: every case gives one clear line (HarnessError / TidyError; CLI: exit 1 and
a single stderr line) or a documented skip counted in ``metrics.json`` - never a traceback or a
silent wrong number.

Decisions pinned here:
* a frame of another size mid-sequence: HarnessError naming the source and the frame (runner, readers);
* time going backwards / a repeated stamp: the runner skips the frame and counts it in
  ``warnings["frames_skipped_time_not_increasing"]`` (RunResult.warnings and metrics.json);
* ground truth missing: the run completes, ``evaluated: false`` and ATE null;
  ground truth not overlapping the images: OBV bags raise a HarnessError naming both time spans,
  an in-memory sequence reports ``Fail`` with the association reason;
* flat (constant) 16-bit frames: mapped to one finite 8-bit value, and the odometry reports Fail;
* NaN/inf: refused by the Denoiser (``nan_policy='raise'``) and by tidy.metrics; float frames are
  refused by the runner's tone mapper.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import types
import warnings
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest
from bag_helpers import ros2_image_bag, synthetic_obv_bag, tiny_checkpoint

from harness.bagtools import denoise_bag
from harness.cli import main
from harness.core.sequence import CameraModel, Frame, Sequence, Trajectory
from harness.datasets.rosbag import decode_image
from harness.errors import HarnessError
from harness.pipeline import load_pipeline
from harness.runner import run
from tidy.errors import TidyError

ROOT = Path(__file__).resolve().parents[1]


class ListSequence(Sequence):
    """Frames from a list of (t_ns, image); a panning texture unless images are given."""

    def __init__(self, images, stamps=None, gt="match", h=48, w=64):
        self.name, self.dataset, self.source = "bad", "test", "<memory:bad>"
        self.images = images
        self.stamps = list(stamps) if stamps is not None else [i * 33_000_000 for i in range(len(images))]
        self.camera = CameraModel(w, h, np.array([[40.0, 0, w / 2], [0, 40.0, h / 2], [0, 0, 1]]))
        self.bit_depth = 16
        self.n_frames = len(images)
        self._gt = gt

    def frames(self, max_frames=None) -> Iterator[Frame]:
        for i, (t, img) in enumerate(zip(self.stamps, self.images)):
            yield Frame(index=i, t_ns=int(t), image=img, bit_depth=16)

    def ground_truth(self):
        if self._gt is None:
            return None
        n = len(self.images)
        t = np.asarray(sorted(self.stamps), dtype=np.int64) + (0 if self._gt == "match" else 10**12)
        return Trajectory(t, np.c_[np.linspace(0, 1, n), np.zeros(n), np.zeros(n)], np.tile([1.0, 0, 0, 0], (n, 1)))


def panning(n=8, h=48, w=64, seed=0):
    tex = (np.random.default_rng(seed).random((h, w + 4 * n)) * 4000 + 20000).astype(np.uint16)
    return [np.ascontiguousarray(tex[:, 2 * i: 2 * i + w]) for i in range(n)]


def _tio():
    cfg = copy.deepcopy(load_pipeline("vo"))
    cfg.trials = 1
    return cfg


def _one_line_cli(argv, capsys):
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 1, (out, err)
    assert err.count("\n") == 1 and err.startswith(f"harness {argv[0]}: error: "), err
    assert "Traceback" not in err
    return err


# ----------------------------------------------------------------------------------- bags

def test_truncated_bag_cli_and_denoise_bag(tmp_path, capsys):
    bag = ros2_image_bag(tmp_path / "b", "sqlite3", n=3)
    # ROS1: half a synthetic OBV bag
    good = synthetic_obv_bag(tmp_path / "good.bag", frames=3, width=64, height=48)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    err = _one_line_cli(["run", "vo", "--seq", str(cut), "--out", str(tmp_path / "runs"), "--no-progress"], capsys)
    assert "cut.bag" in err and ("truncated" in err or "corrupt" in err)
    err = _one_line_cli(["denoise-bag", str(cut), str(tmp_path / "o.bag"), "--no-progress"], capsys)
    assert "cut.bag: cannot open bag" in err
    assert not (tmp_path / "o.bag").exists()
    # ROS2: database file cut in half
    db = next(bag.glob("*.db3"))
    db.write_bytes(db.read_bytes()[:1024])
    err = _one_line_cli(["denoise-bag", str(bag), str(tmp_path / "o2"), "--topic", "/cam/thermal"], capsys)
    assert str(bag) in err and not (tmp_path / "o2").exists()


def test_corrupt_chunk_in_the_middle_of_a_bag(tmp_path):
    """The index is intact, a compressed chunk is not: the error comes while streaming, OUT is absent."""
    good = synthetic_obv_bag(tmp_path / "a.bag", frames=12, width=64, height=48)
    data = good.read_bytes()
    hits = 0
    for frac in (0.5, 0.4, 0.6, 0.7):
        bad = bytearray(data)
        off = int(len(data) * frac)
        bad[off:off + 200] = bytes(b ^ 0x5A for b in bad[off:off + 200])
        cut = tmp_path / "c.bag"
        cut.write_bytes(bytes(bad))
        out = tmp_path / "o.bag"
        try:
            denoise_bag(cut, out, denoiser=lambda x: x)
        except HarnessError as exc:
            assert "c.bag" in str(exc) and "\n" not in str(exc)
            assert not out.exists()
            hits += "while reading" in str(exc)
        else:
            out.unlink()  # flipped pixel bytes cannot be noticed: ROS1 bags carry no checksums
    assert hits >= 1  # at least one of the corruptions lands in a chunk (bags carry no checksums)


def test_cli_error_is_one_line_without_traceback_in_a_real_process(tmp_path):
    cut = tmp_path / "cut.bag"
    cut.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    p = subprocess.run([sys.executable, "-m", "harness.cli", "run", "vo", "--seq", str(cut), "--no-progress"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 1, p.stderr
    assert p.stderr.count("\n") == 1 and "cut.bag" in p.stderr and "Traceback" not in p.stderr


def _msg(data, h, w, step, encoding, big=0):
    return types.SimpleNamespace(height=h, width=w, step=step, encoding=encoding, is_bigendian=big,
                                 data=np.frombuffer(bytes(data), np.uint8))


@pytest.mark.parametrize("h, w, step, enc, nbytes, words", [
    (4, 5, 15, "rgb8", 60, ["unexpected image encoding 'rgb8'", "mono16"]),
    (4, 5, 8, "mono16", 32, ["too short", "step 8"]),            # step smaller than width * 2
    (4, 5, 10, "mono16", 30, ["too short", "30 bytes"]),         # data shorter than height * step
    (0, 5, 10, "mono16", 0, ["size 5x0"]),                       # zero-size image
    (4, 0, 0, "mono8", 0, ["size 0x4"]),
])
def test_bad_image_messages(h, w, step, enc, nbytes, words):
    with pytest.raises(HarnessError) as ei:
        decode_image(_msg(np.zeros(nbytes, np.uint8), h, w, step, enc), "x.bag:/cam")
    msg = str(ei.value)
    assert msg.startswith("x.bag:/cam") and "\n" not in msg
    for word in words:
        assert word in msg, msg


def _image_bag(path, images):
    """A ROS2 bag with one ``sensor_msgs/Image`` per ``(encoding, h, w, step, data)`` on ``/cam``,
    header stamps 1, 2, ... s."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    Image, Header, Time = (ts.types[k] for k in ("sensor_msgs/msg/Image", "std_msgs/msg/Header",
                                                  "builtin_interfaces/msg/Time"))
    with Writer(path, version=9) as wr:
        c = wr.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ts)
        for i, (encoding, h, w, step, data) in enumerate(images):
            msg = Image(header=Header(stamp=Time(sec=1 + i, nanosec=0), frame_id="c"), height=h, width=w,
                        encoding=encoding, is_bigendian=0, step=step, data=data)
            wr.write(c, 1 + i, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
    return path


def test_wrong_encoding_in_a_bag_is_one_line(tmp_path, capsys):
    bag = _image_bag(tmp_path / "rgb", [("rgb8", 8, 8, 24, np.zeros(8 * 24, np.uint8))])
    err = _one_line_cli(["denoise-bag", str(bag), str(tmp_path / "o"), "--topic", "/cam"], capsys)
    assert "unexpected image encoding 'rgb8'" in err
    err = _one_line_cli(["run", "vo", "--seq", str(bag), "--out", str(tmp_path / "runs"), "--no-progress"], capsys)
    assert "rgb8" in err


# ------------------------------------------------------------------------ frames in the runner

def test_flat_16bit_frames_run_to_a_clean_fail():
    flat = [np.full((48, 64), 30000, np.uint16) for _ in range(6)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning (division by zero) on the way
        res = run(_tio(), ListSequence(flat), variants=["none", "median"], sinks=False)
    for v in res.variants.values():
        assert v.metrics["failed"] and "never initialised" in v.metrics["reason"]
        assert v.metrics["features_per_frame"] == 0
    from harness.pipeline import TonemapSpec
    from harness.tonemapping import StreamToneMapper

    for method in ("fixed_sequence", "fieldscale_video"):
        m = StreamToneMapper(TonemapSpec(method=method))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            outs = [m(f) for f in flat[:3]]
        assert all(o.dtype == np.uint8 and o.shape == (48, 64) and len(np.unique(o)) == 1 for o in outs)


def test_frame_of_another_size_mid_sequence_names_the_frame():
    imgs = panning(6)
    imgs[3] = imgs[3][:40, :56].copy()
    with pytest.raises(HarnessError, match=r"<memory:bad>: frame 3 is 56x40, earlier frames were 64x48"):
        run(_tio(), ListSequence(imgs), variants=["none"], sinks=False)


def test_zero_size_frame_is_an_error_naming_it():
    imgs = panning(4)
    imgs[2] = np.zeros((0, 64), np.uint16)
    with pytest.raises(HarnessError, match=r"<memory:bad>: frame 2 is empty \(\(0, 64\)\)"):
        run(_tio(), ListSequence(imgs), variants=["none"], sinks=False)
    with pytest.raises(HarnessError, match=r"frame 0 is empty"):
        run(_tio(), ListSequence([np.zeros((0, 0), np.uint16)]), variants=["none"], sinks=False)


def test_frame_of_another_size_mid_bag_in_denoise_bag(tmp_path):
    bag = _image_bag(tmp_path / "sizes", [("mono8", h, w, w, np.full(h * w, 9, np.uint8))
                                          for h, w in [(16, 20), (16, 20), (12, 20), (16, 20)]])
    with pytest.raises(HarnessError, match=r"sizes:/cam frame 2 is 20x12, earlier frames were 20x16"):
        denoise_bag(bag, tmp_path / "o", "/cam", denoiser=lambda x: x)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sizes"]


def test_float_frames_are_refused_by_the_runner():
    imgs = [i.astype(np.float32) for i in panning(3)]
    with pytest.raises(HarnessError, match="frames must be uint8 or uint16, got float32"):
        run(_tio(), ListSequence(imgs), variants=["none"], sinks=False)


def test_time_going_backwards_is_skipped_and_counted(tmp_path):
    imgs = panning(8)
    dt = 33_000_000
    stamps = [0, dt, 2 * dt, 1 * dt, 3 * dt, 3 * dt, 4 * dt, 5 * dt]  # one backwards, one repeated
    res = run(_tio(), ListSequence(imgs, stamps), variants=["none"], sinks=False, out=tmp_path / "runs")
    assert res.n_frames == 6
    assert res.warnings == {"frames_skipped_time_not_increasing": 2}
    metrics = json.loads((res.out_dir / "metrics.json").read_text())
    assert metrics["warnings"] == {"frames_skipped_time_not_increasing": 2} and metrics["frames"] == 6


def test_ground_truth_missing_or_not_overlapping():
    res = run(_tio(), ListSequence(panning(6), gt=None), variants=["none"], sinks=False)
    m = res.variants["none"].metrics
    assert m["evaluated"] is False and m["reason"] == "no ground truth" and not m["failed"]
    assert np.isnan(m["ate_rmse"]) and "Fail" not in res.table()
    # estimates cannot be associated with a ground truth 1000 s away: Fail with the reason
    from harness.eval.trajectory import evaluate_trajectory

    gt = ListSequence(panning(6), gt="far").ground_truth()
    est = Trajectory(np.arange(6) * 33_000_000, np.c_[np.arange(6.0), np.zeros(6), np.zeros(6)],
                     np.tile([1.0, 0, 0, 0], (6, 1)))
    tm = evaluate_trajectory(gt, est)
    assert tm.failed and "association failed" in tm.reason and np.isnan(tm.ate_rmse)


# --------------------------------------------------------------------------- unwritable outputs

def test_unwritable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("a regular file, so nothing can be created below it (root ignores chmod)")
    with pytest.raises(HarnessError, match=r"file\.txt/sub.*cannot create the run folder"):
        run(_tio(), ListSequence(panning(3)), variants=["none"], out=blocker / "sub")
    bag = ros2_image_bag(tmp_path / "b", "sqlite3", n=2)
    err = _one_line_cli(["denoise-bag", str(bag), str(blocker / "sub" / "out"), "--topic", "/cam/thermal"], capsys)
    assert "cannot write" in err
    from harness.regress import SuiteResult, write_baseline

    with pytest.raises(HarnessError, match="cannot write the baseline"):
        write_baseline(SuiteResult("x", rows={}), blocker / "sub" / "x.json")


# --------------------------------------------------------------------------------- weights, NaN

@pytest.fixture
def shipped_lite(tmp_path, monkeypatch):
    """A registry entry 'lite' pointing at a good tiny file with its SHA-256 recorded."""
    from tidy import weights as W

    path = tiny_checkpoint(tmp_path / "lite.pt")
    monkeypatch.setattr(W, "WEIGHTS_DIR", tmp_path)
    monkeypatch.setitem(W.PRETRAINED, "lite", {"file": "lite.pt", "sha256": W.sha256_file(path), "train": "x"})
    return path


def test_corrupt_shipped_weights_fail_the_sha256_check(shipped_lite, tmp_path, capsys):
    from harness.stages.denoiser_registry import make_denoiser
    from tidy.weights import load_pretrained

    load_pretrained("lite")  # the good file loads
    data = bytearray(shipped_lite.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shipped_lite.write_bytes(bytes(data))
    with pytest.raises(TidyError, match=r"lite\.pt: SHA-256 mismatch"):
        load_pretrained("lite")
    with pytest.raises(HarnessError, match=r"variant 'tidy': .*SHA-256 mismatch"):
        make_denoiser("tidy", {"model": "lite", "backend": "torch"})
    bag = ros2_image_bag(tmp_path / "b", "sqlite3", n=2)
    err = _one_line_cli(["denoise-bag", str(bag), str(tmp_path / "o"), "--topic", "/cam/thermal", "--model", "lite"],
                        capsys)
    assert "--model lite: " in err and "SHA-256 mismatch" in err and not (tmp_path / "o").exists()


def test_corrupt_checkpoint_path(tmp_path):
    from tidy.denoiser import Denoiser

    good = tiny_checkpoint(tmp_path / "t.pt")
    bad = tmp_path / "cut.pt"
    bad.write_bytes(good.read_bytes()[:300])
    with pytest.raises(TidyError, match=r"cut\.pt: cannot read as TIDY weights"):
        Denoiser.from_pretrained(str(bad), backend="torch")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file at all")
    with pytest.raises(TidyError, match=r"junk\.pt: cannot read as TIDY weights"):
        Denoiser.from_pretrained(str(junk), backend="torch")


def test_nan_inf_and_empty_input_to_the_denoiser(tmp_path):
    from tidy.denoiser import Denoiser

    den = Denoiser.from_pretrained(str(tiny_checkpoint(tmp_path / "t.pt")), backend="torch", threads=1)
    x = np.full((16, 16), 0.5, np.float32)
    for bad in (np.nan, np.inf, -np.inf):
        y = x.copy()
        y[3, 4] = bad
        with pytest.raises(TidyError, match=r"1 NaN/inf pixel"):
            den(y)
    y = x.copy()
    y[0, 0] = np.nan
    out = Denoiser.from_pretrained(str(tmp_path / "t.pt"), backend="torch", nan_policy="propagate", threads=1)(y)
    assert np.isnan(out[0, 0]) and np.isfinite(np.delete(out.reshape(-1), 0)).all()
    with pytest.raises(TidyError, match="empty input"):
        den(np.zeros((0, 16), np.uint8))
    flat = den(np.full((32, 32), 40000, np.uint16))  # flat 16-bit frame: tone-mapped, finite, uint8
    assert flat.dtype == np.uint8 and flat.shape == (32, 32)


@pytest.mark.parametrize("fn", ["psnr", "ssim", "wavelet_entropy", "wdsi"])
def test_nan_inf_to_tidy_metrics(fn):
    import tidy.metrics as M

    img = np.random.default_rng(0).random((32, 32))
    bad = img.copy()
    bad[5, 5] = np.nan
    f = getattr(M, fn)
    ref = np.clip(img * 0.9 + 0.05, 0, 1)
    call = (lambda a: f(a, ref)) if fn in ("psnr", "ssim") else f
    with pytest.raises(TidyError, match="NaN or infinite"):
        call(bad)
    if fn in ("psnr", "ssim"):  # in the reference too
        with pytest.raises(TidyError, match="NaN or infinite"):
            f(ref, bad)
    bad[5, 5] = np.inf
    with pytest.raises(TidyError, match="NaN or infinite"):
        call(bad)
    assert np.isfinite(call(img))
