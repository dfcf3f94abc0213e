"""The run folder's report files: resolved config, ``metrics.json``, TUM trajectories, plots, table.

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


def aligned_paths(result, variants=None) -> dict[str, np.ndarray]:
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


def plot_trajectories(result, path: Path) -> None:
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


def plot_features(result, path: Path) -> None:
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


def write_run_folder(result) -> None:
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


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.{digits}f}"
    return str(v)


# (metrics key, column title, digits) for the Table II-like summary of a tio run.
TIO_COLUMNS = [
    ("ate_rmse", "ATE [m]", 3),
    ("ate_percent", "ATE [%]", 2),
    ("rpe_trans_rmse", "RPE [m/s]", 3),
    ("init_frame", "init", 0),
    ("n_lost", "lost", 0),
    ("features_per_frame", "feat/frame", 1),
    ("mean_track_length", "track len", 1),
    ("inlier_ratio", "inliers", 3),
    ("static_ratio", "static", 3),
    ("flicker", "flicker", 2),
    ("denoise_ms_mean", "denoise ms", 1),
]


# A visual-inertial run's summary: the ATE after the 4-DoF alignment, then what only a metric,
# gravity-aligned estimate can show (the unaligned ATE, the error per distance) and the success rate.
VIO_COLUMNS = [
    ("ate_rmse", "ATE [m]", 3),
    ("ate_percent", "ATE [%]", 2),
    ("ate_se3_rmse", "SE(3) [m]", 3),
    ("ate_unaligned_rmse", "unaligned [m]", 3),
    ("rpe_t_rel_pct", "RPE/dist [%]", 2),
    ("success_rate", "success", 2),
    ("init_frame", "init", 0),
    ("n_lost", "lost", 0),
    ("features_per_frame", "feat/frame", 1),
    ("mean_track_length", "track len", 1),
    ("static_ratio", "static", 3),
    ("flicker", "flicker", 2),
    ("denoise_ms_mean", "denoise ms", 1),
]


# The paper's Table III-like summary of a depth run (MS2/ViViD protocol, harness.eval.depth).
DEPTH_COLUMNS = [
    ("abs_rel", "AbsRel", 3),
    ("sq_rel", "SqRel", 3),
    ("rmse", "RMSE", 3),
    ("rmse_log", "RMSE log", 3),
    ("a1", "d<1.25", 3),
    ("a2", "d<1.25^2", 3),
    ("a3", "d<1.25^3", 3),
    ("density", "density", 3),
    ("flicker", "flicker", 2),
    ("depth_ms", "depth ms", 1),
    ("denoise_ms_mean", "denoise ms", 1),
]


def _default_columns(result) -> list[tuple[str, str, int]]:
    """Depth columns when the run scored depth (``abs_rel`` present) and tracked nothing, else tio's."""
    ms = [v.metrics for v in result.variants.values()]
    if any("abs_rel" in m for m in ms) and not any("ate_rmse" in m or "features_per_frame" in m for m in ms):
        return DEPTH_COLUMNS
    if any(m.get("ate_alignment") == "4dof" for m in ms):
        return VIO_COLUMNS
    return TIO_COLUMNS


TIMING_KEYS = frozenset({"denoise_ms_mean", "depth_ms"})  # the tables' measured-time columns

SUMMARY_KEYS = ("ate_rmse", "ate_percent", "ate_trials", "ate_lo", "ate_hi", "ate_band", "ate_alignment",
                "ate_se3_rmse", "gt_gravity_tilt_deg",
                "ate_unaligned_rmse", "rpe_t_rel_pct", "rpe_r_rel_deg_per_m", "success_rate", "failed", "init_frame",
                "abs_rel", "a1")


def has_metrics(result) -> bool:
    """Whether ``result`` carries per-variant metrics (a finished run, not a bare stand-in)."""
    return all(hasattr(v, "metrics") for v in getattr(result, "variants", {}).values())


def run_summary(result, timing: bool = True) -> dict[str, Any]:
    """Plain data the recordings end with: per variant the headline metrics with the trials' ATE
    band, the comparisons' verdicts, plus the text table (without the timing columns when
    ``timing`` is off, so two runs give identical files)."""
    metrics = {name: v.metrics for name, v in result.variants.items()}
    variants = {name: {k: _jsonable(m[k]) for k in SUMMARY_KEYS if k in m} for name, m in metrics.items()}
    columns = None
    if not timing:
        columns = [c for c in _default_columns(result) if c[0] not in TIMING_KEYS]
    return {"gt_length_m": _jsonable(getattr(result, "gt_length_m", None)), "variants": variants,
            "comparisons": [_jsonable(c.to_dict()) for c in getattr(result, "comparisons", [])],
            "table": format_table(result, columns)}  # fmt: skip


def _ate_band(m: dict[str, Any]) -> str:
    """``lo-hi`` of the trials' ATE, with ``(k/n ok)`` when some trials failed."""
    trials = m.get("ate_trials") or []
    n_ok = sum(a is not None for a in trials)
    band = "-" if "ate_lo" not in m or m.get("failed") else f"{m['ate_lo']:.3f}-{m['ate_hi']:.3f}"
    return band + (f" ({n_ok}/{len(trials)} ok)" if n_ok < len(trials) else "")


def format_table(result, columns: list[tuple[str, str, int]] | None = None) -> str:
    """A plain-text table with one row per variant (the paper's Table II, with more columns).

    With several odometry trials the ATE column is followed by the trials' band (the min-max of the
    working trials, each trial perturbing the whole front-end), and the verdicts of the run's
    comparisons (``result.comparisons``: a rank test per pair, Holm-corrected, with the ATE ratio and
    its interval) follow the table, one line each.
    """
    if columns is None:
        columns = getattr(result, "table_columns", None) or _default_columns(result)
    present = [c for c in columns if any(c[0] in v.metrics for v in result.variants.values())]
    metrics = {name: v.metrics for name, v in result.variants.items()}
    spread = any(len(m.get("ate_trials") or []) > 1 for m in metrics.values())
    header = ["variant"]
    for _, title, _ in present:
        header.append(title)
        if spread and title == "ATE [m]":
            header += ["ATE trials [m]"]
    rows = []
    for name, m in metrics.items():
        row = [name]
        for key, _, digits in present:
            if key in ("ate_rmse", "ate_percent", "ate_se3_rmse", "rpe_trans_rmse", "ate_unaligned_rmse",
                       "rpe_t_rel_pct") and m.get("failed"):
                row.append("Fail")
            else:
                row.append(_fmt(m.get(key), digits))
            if spread and key == "ate_rmse":
                row += [_ate_band(m)]
        rows.append(row)
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    line = lambda r: "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))  # noqa: E731
    gt_len = getattr(result, "gt_length_m", None)
    title = f"{result.pipeline} on {result.dataset}/{result.sequence}: {result.n_frames} frames"
    if gt_len is not None:
        title += f", ground-truth path {gt_len:.2f} m"
    tilts = [float(m["gt_gravity_tilt_deg"]) for m in metrics.values()
             if isinstance(m.get("gt_gravity_tilt_deg"), (int, float)) and math.isfinite(m["gt_gravity_tilt_deg"])]
    if tilts:  # a property of the ground truth and the IMU, the same for every variant
        title += f"; its up {float(np.median(tilts)):.1f} deg from +z (by the IMU)"
    missing = getattr(result, "gt_missing", None)
    if missing:
        title += f"; no GT ({missing}): nothing evaluated against it"
    out = [title, line(header), line(["-" * w for w in widths])] + [line(r) for r in rows]
    if spread:
        out.append(_spread_note(metrics, getattr(result, "comparisons", [])))
    return "\n".join(out)


def _spread_note(metrics: dict[str, dict[str, Any]], comparisons: list) -> str:
    n = max(len(m.get("ate_trials") or []) for m in metrics.values())
    lines = [f"ATE trials: the min-max of the ATE over the working trials (up to {n} perturbation trials: "
             "seeds and a sub-grey-level input dither through the whole front-end, what another CPU or run "
             "may give); ATE [m] is their median."]
    if comparisons:
        c0 = comparisons[0]
        lines.append(f"Verdicts ({c0.test}; Holm over {c0.m} comparison(s) at {c0.alpha:g}; ratio: the "
                     f"Hodges-Lehmann ATE ratio, equivalent within {1 / c0.margin:.2f}-{c0.margin:.2f}):")
        lines += ["  " + c.text() for c in comparisons]
    return "\n".join(lines)
