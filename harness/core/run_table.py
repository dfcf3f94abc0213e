"""The run's plain-text table: one row per variant, the columns a pipeline's metrics call for.

:func:`format_table` is what ``harness run`` prints (:meth:`harness.core.results.RunResult.table`)
and what the recordings end with (:func:`harness.sinks.report.run_summary`). It only formats text:
the report files are written by :mod:`harness.sinks.report`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from harness.core.results import RunResult

Column = tuple[str, str, int]
"""``(metrics key, column title, digits)``."""


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.{digits}f}"
    return str(v)


# The Table II-like summary of a tio run.
TIO_COLUMNS: list[Column] = [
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
VIO_COLUMNS: list[Column] = [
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
DEPTH_COLUMNS: list[Column] = [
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


def default_columns(result: RunResult) -> list[Column]:
    """Depth columns when the run scored depth (``abs_rel`` present) and tracked nothing, else tio's."""
    ms = [v.metrics for v in result.variants.values()]
    if any("abs_rel" in m for m in ms) and not any("ate_rmse" in m or "features_per_frame" in m for m in ms):
        return DEPTH_COLUMNS
    if any(m.get("ate_alignment") == "4dof" for m in ms):
        return VIO_COLUMNS
    return TIO_COLUMNS


TIMING_KEYS = frozenset({"denoise_ms_mean", "depth_ms"})  # the tables' measured-time columns


def _ate_band(m: dict[str, Any]) -> str:
    """``lo-hi`` of the trials' ATE, with ``(k/n ok)`` when some trials failed."""
    trials = m.get("ate_trials") or []
    n_ok = sum(a is not None for a in trials)
    band = "-" if "ate_lo" not in m or m.get("failed") else f"{m['ate_lo']:.3f}-{m['ate_hi']:.3f}"
    return band + (f" ({n_ok}/{len(trials)} ok)" if n_ok < len(trials) else "")


def format_table(result: RunResult, columns: list[Column] | None = None) -> str:
    """A plain-text table with one row per variant (the paper's Table II, with more columns).

    With several odometry trials the ATE column is followed by the trials' band (the min-max of the
    working trials, each trial perturbing the whole front-end), and the verdicts of the run's
    comparisons (``result.comparisons``: a rank test per pair, Holm-corrected, with the ATE ratio and
    its interval) follow the table, one line each.
    """
    if columns is None:
        columns = getattr(result, "table_columns", None) or default_columns(result)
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
