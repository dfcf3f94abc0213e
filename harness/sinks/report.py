"""The run folder's report files (resolved config, ``metrics.json``, TUM trajectories, plots) and the
summary the recordings end with; the text table itself is :mod:`harness.core.run_table`.

Layout of ``runs/<pipeline>/<dataset>/<seq>/<time>/``::

    config.yaml          resolved pipeline, sequence, variants, trials, version, git revision
    metrics.json         per variant: ATE, RPE, init frame, lost frames, track statistics, flicker, ms/frame
    gt.tum               ground truth (T_world_cam, TUM: t x y z qx qy qz qw)
    <variant>.tum        each variant's estimate (the trial nearest the median ATE), in its own monocular frame
    trajectories.png     top view: ground truth and each variant's estimate, aligned as its ATE was
    features.png         features per frame and static-feature ratio per variant

All files are written to a temporary name and renamed (:func:`tidy.fileio.atomic_write`; the TUM
files by :meth:`Trajectory.write_tum`), so a crash never leaves half a file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from harness.core.results import RunResult
from harness.core.run_table import TIMING_KEYS, default_columns, format_table
from harness.core.sequence import Trajectory
from tidy.fileio import atomic_write


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, Path):
        return str(x)
    return x


def write_config(out_dir: Path, resolved: dict[str, Any]) -> None:
    import yaml

    atomic_write(out_dir / "config.yaml", yaml.safe_dump(_jsonable(resolved), sort_keys=False))


def write_metrics(out_dir: Path, metrics: dict[str, Any]) -> Path:
    path = out_dir / "metrics.json"
    atomic_write(path, json.dumps(_jsonable(metrics), indent=2) + "\n")
    return path


def aligned(gt: Trajectory, est: Trajectory, max_diff_s: float = 0.01, T_align: np.ndarray | None = None
            ) -> np.ndarray | None:
    """``est`` positions in ``gt``'s world: mapped by ``T_align`` (``[4, 4]`` ``[s R | t]``, the
    transform the evaluation used: :attr:`harness.eval.trajectory.TrajectoryMetrics.T_align`) when
    given, all of them; else after a Sim(3) Umeyama alignment to ``gt`` (matched poses only); or None."""
    import copy

    if T_align is not None:
        T = np.asarray(T_align, dtype=np.float64)
        return est.positions @ T[:3, :3].T + T[:3, 3]

    from evo.core import sync

    try:
        ref_m, est_m = sync.associate_trajectories(gt.to_evo(), est.to_evo(), max_diff=max_diff_s)
        est_a = copy.deepcopy(est_m)
        est_a.align(ref_m, correct_scale=True)
    except Exception:  # noqa: BLE001 - evo raises plain exceptions on degenerate input
        return None
    return est_a.positions_xyz


def aligned_paths(result: RunResult, variants: list[str] | None = None) -> dict[str, np.ndarray]:
    """Each variant's estimated positions after :func:`aligned` to the run's ground truth, by the
    transform its ATE was computed with (the artifact ``alignment``: e.g. a 4-DoF alignment to a
    ground truth levelled by the IMU's gravity); a variant whose evaluation aligned nothing (it
    failed first) is drawn Sim(3)-aligned.

    Variants without ground truth, with fewer than 3 poses or whose alignment fails are left out;
    ``variants`` (default: all of the result's) gives the names and their order.
    """
    gt = result.ground_truth
    if gt is None or len(gt) < 2:
        return {}
    out = {}
    for name in result.variants if variants is None else variants:
        vr = result.variants.get(name)
        est = None if vr is None else vr.artifacts.get("trajectory")
        if est is None or len(est) < 3:
            continue
        pts = aligned(gt, est, T_align=vr.artifacts.get("alignment"))
        if pts is not None:
            out[name] = pts
    return out


def _top_axes(gt: Trajectory | None) -> tuple[int, int]:
    """The two world axes with the largest spread (the 'top view' of the motion)."""
    if gt is None or len(gt) < 2:
        return 0, 1
    spread = gt.positions.max(axis=0) - gt.positions.min(axis=0)
    a, b = sorted(np.argsort(spread)[-2:])
    return int(a), int(b)


def _pyplot():
    """matplotlib's pyplot on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save_figure(fig, path: Path) -> None:
    """Save atomically (never half a PNG) and close the figure; the format is the path's suffix
    (the temporary name has none that matplotlib knows)."""
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, format=path.suffix.lstrip(".") or "png"))
    finally:
        _pyplot().close(fig)


def plot_trajectories(result: RunResult, path: Path) -> None:
    plt = _pyplot()

    gt = result.ground_truth
    a, b = _top_axes(gt)
    fig, ax = plt.subplots(figsize=(6.4, 5.6), dpi=110)
    if gt is not None and len(gt):
        ax.plot(gt.positions[:, a], gt.positions[:, b], "k-", lw=2, label="ground truth")
    for name, v in result.variants.items():
        est = v.artifacts.get("trajectory")
        label = f"{name}: {_ate_label(v.metrics)}"
        if est is None or len(est) < 3 or gt is None:
            ax.plot([], [], label=label)
            continue
        p = aligned(gt, est, T_align=v.artifacts.get("alignment"))
        if p is None:
            ax.plot([], [], label=label)
            continue
        ax.plot(p[:, a], p[:, b], lw=1.2, label=label)
    ax.set_xlabel("xyz"[a] + " [m]")
    ax.set_ylabel("xyz"[b] + " [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    how = sorted({str(v.metrics.get("ate_alignment") or "sim3") for v in result.variants.values()
                  if hasattr(v, "metrics")}) or ["sim3"]
    ax.set_title(f"{result.sequence}: estimates aligned as their ATE ({', '.join(how)}; top view)")
    fig.tight_layout()
    _save_figure(fig, path)


def plot_features(result: RunResult, path: Path) -> None:
    plt = _pyplot()

    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.0), dpi=110, sharex=True)
    for name, v in result.variants.items():
        series = v.artifacts.get("features_per_frame")
        if series is not None:
            axes[0].plot(np.arange(len(series)), series, lw=1, label=name)
        static = v.artifacts.get("static_ratio_per_frame")
        if static is not None:
            axes[1].plot(np.arange(len(static)), static, lw=1, label=name)
    axes[0].set_ylabel("features / frame")
    axes[1].set_ylabel("static-feature ratio")
    axes[1].set_xlabel("frame")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{result.sequence}: tracking per variant")
    fig.tight_layout()
    _save_figure(fig, path)


def write_run_folder(result: RunResult) -> None:
    out = result.out_dir
    if out is None:
        return
    write_metrics(out, result.metrics())
    if result.ground_truth is not None and len(result.ground_truth):
        result.ground_truth.write_tum(out / "gt.tum")
    for name, v in result.variants.items():
        est = v.artifacts.get("trajectory")
        if est is not None and len(est):
            est.write_tum(out / f"{name}.tum")
    if any(v.artifacts.get("trajectory") is not None for v in result.variants.values()):
        plot_trajectories(result, out / "trajectories.png")
    if any(v.artifacts.get("features_per_frame") is not None for v in result.variants.values()):
        plot_features(result, out / "features.png")


def _ate_label(m: dict[str, Any]) -> str:
    if "ate_rmse" not in m:
        return "-"
    if m.get("failed"):
        return "Fail"
    return f"{m['ate_rmse']:.3f} m"


SUMMARY_KEYS = ("ate_rmse", "ate_percent", "ate_trials", "ate_lo", "ate_hi", "ate_band", "ate_alignment",
                "ate_se3_rmse", "gt_gravity_tilt_deg",
                "ate_unaligned_rmse", "rpe_t_rel_pct", "rpe_r_rel_deg_per_m", "success_rate", "failed", "init_frame",
                "abs_rel", "a1")


def has_metrics(result: RunResult) -> bool:
    """Whether ``result`` carries per-variant metrics (a finished run, not a bare stand-in)."""
    return all(hasattr(v, "metrics") for v in getattr(result, "variants", {}).values())


def run_summary(result: RunResult, timing: bool = True) -> dict[str, Any]:
    """Plain data the recordings end with: per variant the headline metrics with the trials' ATE
    band, the comparisons' verdicts, plus the text table (without the timing columns when
    ``timing`` is off, so two runs give identical files)."""
    metrics = {name: v.metrics for name, v in result.variants.items()}
    variants = {name: {k: _jsonable(m[k]) for k in SUMMARY_KEYS if k in m} for name, m in metrics.items()}
    columns = None
    if not timing:
        columns = [c for c in default_columns(result) if c[0] not in TIMING_KEYS]
    return {"gt_length_m": _jsonable(getattr(result, "gt_length_m", None)), "variants": variants,
            "comparisons": [_jsonable(c.to_dict()) for c in getattr(result, "comparisons", [])],
            "table": format_table(result, columns)}  # fmt: skip


