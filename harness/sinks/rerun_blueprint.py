"""The ``rerun`` sink's default layout (:func:`build_blueprint`) and the entity names it and the sink share.

The variants' 2D views side by side in one row with identical fixed bounds, the 3D view (framed on
the ground truth), a 3x2 grid of plots and the status/results text below. The plots carry no
legends (a legend inside a plot covers its lines): the status panel names each variant's colour.
On a sequence without clean frames (a real recording) the flicker plot is replaced by a text saying
why there is none. The sink (:mod:`harness.sinks.rerun_sink`) sends it with the recording; the
footer pass (:mod:`harness.sinks.rrd_compact`) writes it again as the file's default.
"""

from __future__ import annotations

import re

import numpy as np

METRIC_SERIES: tuple[tuple[str, str], ...] = (
    ("features", "features [count]"),
    ("static_ratio", "static ratio"),
    ("we", "WE (random noise)"),
    ("wdsi", "WDSI (stripes)"),
    ("flicker", "flicker [grey]"),
    ("denoise_ms", "denoise [ms]"),
)
"""The plots: ``(key, title)``, each variant's series logged under ``/metrics/<key>/<variant>``."""
DEPTH_SERIES = ("abs_rel", "depth AbsRel")
"""The plot a depth run adds."""
TRACK_SERIES = ("features", "static_ratio")
"""The plots of tracking, left out of a depth run's grid (it tracks nothing)."""


def entity_name(name: str) -> str:
    """A variant name as one entity-path part (letters, digits, ``_ - .``)."""
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", str(name)) or "_"


def _eye(positions: np.ndarray | None):
    """A 3D camera that frames the ground-truth path: above and behind its centre, looking at it."""
    import rerun.blueprint as rrb

    if positions is None or len(positions) < 2:
        return None
    p = np.asarray(positions, dtype=np.float64)
    lo, hi = p.min(axis=0), p.max(axis=0)
    c = 0.5 * (lo + hi)
    r = max(float(np.linalg.norm(hi - lo)), 1.0)
    return rrb.EyeControls3D(position=(c + np.array([-0.6, -0.9, 0.8]) * r).tolist(), look_target=c.tolist(),
                             eye_up=[0.0, 0.0, 1.0])  # fmt: skip


def build_blueprint(variants: list[str], depth: bool = False, size: tuple[int, int] | None = None,
                    gt_positions: np.ndarray | None = None, play_state: str | None = None, flicker: bool = True):
    """The default layout, readable at 1920x1080.

    - One row of 2D views, one per variant (the noisy input first), every one with the same fixed
      visual bounds, the image's ``size`` (W, H), so the frames are pixel-comparable at any instant.
    - With depth, a second row: each variant's depth map (one colour map and range) and, beside
      the row, the ground-truth depth.
    - Below: the 3D view framed on the ground-truth path, the metrics as a 3x2 grid of plots
      (short titles with units, no legends: a legend inside a plot covers data, and the status
      panel beside the grid names each variant's colour), and the status and results text.
    - ``flicker=False`` (a sequence without clean frames): the flicker cell of the grid shows the
      text ``/metrics/flicker_note`` (why there is no flicker) instead of an empty plot.

    ``play_state`` (e.g. ``"following"``: the time cursor on the latest frame) sets the time panel;
    None leaves the viewer's default.
    """
    import rerun.blueprint as rrb

    bounds = None if size is None else rrb.VisualBounds2D(x_range=[0.0, float(size[0])], y_range=[0.0, float(size[1])])
    views2d = [rrb.Spatial2DView(origin=f"/{entity_name(v)}/image", name=v, visual_bounds=bounds) for v in variants]
    # a depth run tracks no features: its plots are the image metrics and AbsRel
    keyed = [ks for ks in METRIC_SERIES if not depth or ks[0] not in TRACK_SERIES] + ([DEPTH_SERIES] if depth else [])
    series = [rrb.TimeSeriesView(origin=f"/metrics/{key}", name=title, plot_legend=rrb.PlotLegend(visible=False))
              if flicker or key != "flicker" else rrb.TextDocumentView(origin="/metrics/flicker_note", name=title)
              for key, title in keyed]  # fmt: skip
    rows = [rrb.Horizontal(*views2d, name="frames")]
    if depth:
        dviews = [rrb.Spatial2DView(origin=f"/{entity_name(v)}/depth", name=f"{v} depth", visual_bounds=bounds)
                  for v in variants]  # fmt: skip
        dviews.append(rrb.Spatial2DView(origin="/depth_gt", name="ground-truth depth", visual_bounds=bounds))
        rows.append(rrb.Horizontal(*dviews, name="depth"))
        rows.append(rrb.Horizontal(*[rrb.Spatial2DView(origin=f"/{entity_name(v)}/depth_error",
                                                       name=f"{v} |error|/depth", visual_bounds=bounds)
                                     for v in variants], name="depth error"))  # fmt: skip
    eye = _eye(gt_positions)
    view3d = rrb.Spatial3DView(origin="/world", name="trajectories", eye_controls=eye) if eye is not None else \
        rrb.Spatial3DView(origin="/world", name="trajectories")
    return rrb.Blueprint(
        rrb.Vertical(
            *rows,
            rrb.Horizontal(
                view3d,
                rrb.Grid(*series, name="metrics", grid_columns=3),
                rrb.Vertical(rrb.TextDocumentView(origin="/status", name="status"),
                             rrb.TextDocumentView(origin="/summary", name="results"), row_shares=[1, 1]),
                column_shares=[2, 4, 3],
            ),
            row_shares=([3] if not depth else [3, 2, 2]) + [3],
        ),
        *([rrb.TimePanel(state="collapsed", play_state=play_state)] if play_state else []),
        collapse_panels=True,
    )
