"""The sweep's tables across sequences: ``sweep.md``, ``sweep.csv``, ``sweep.json``, ``sweep.png``.

Like the paper's Table II (odometry: ATE per sequence and variant, with ``Fail`` and the trials'
band) and Table III (depth: AbsRel and delta < 1.25), with the mean and median over the
sequences where a variant did not fail, and how many it failed. A unit that raised is a row with
its error. Plain data in, files out: the numbers come from each unit's metrics.json.

With several trials per sequence the odometry tables are followed by the verdicts: per sequence,
each unit's own comparisons (a rank test per pair, Holm-corrected within the sequence), and pooled
over the sequences, a claim about the method (:func:`harness.eval.compare.pooled_variants`: a
Wilcoxon signed-rank test over the per-sequence Hodges-Lehmann ATE log-ratios, Holm over the pairs,
a hierarchical bootstrap interval of the pooled ratio).
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any

# (metric key, title, digits, lower is better) per table
TIO_TABLES = [("ate_rmse", "ATE [m] (median of trials; trials' band)", 3, True),
              ("static_ratio", "static-feature ratio", 3, True)]
# A visual-inertial run's (ate_alignment 4dof) further tables.
VIO_TABLES = [("ate_unaligned_rmse", "unaligned ATE [m] (first pose on the ground truth's; median of trials)", 3, True),
              ("rpe_t_rel_pct", "relative error per distance [%] (10-50 % of the path)", 2, True),
              ("success_rate", "success rate (share of trials)", 2, False)]
DEPTH_TABLES = [("abs_rel", "depth AbsRel", 3, True), ("a1", "depth delta < 1.25", 3, False)]


def _variants(units: dict[str, dict]) -> list[str]:
    out: list[str] = []
    for u in units.values():
        for v in (u.get("metrics") or {}).get("variants", {}):
            if v not in out:
                out.append(v)
    return out


def _value(m: dict[str, Any], key: str) -> float | None:
    if m.get("failed") and key.startswith("ate"):
        return None
    v = m.get(key)
    return float(v) if isinstance(v, (int, float)) and math.isfinite(float(v)) else None


def _cell(m: dict[str, Any] | None, key: str, digits: int) -> str:
    if m is None:
        return "-"
    if key == "ate_rmse" and m.get("failed"):
        return "Fail"
    v = _value(m, key)
    if v is None:
        return "-"
    s = f"{v:.{digits}f}"
    if key == "ate_rmse" and len(m.get("ate_trials") or []) > 1 and "ate_lo" in m:
        s += f" ({m['ate_lo']:.{digits}f}-{m['ate_hi']:.{digits}f})"
    return s


def label(key: str, unit: dict[str, Any]) -> str:
    """``dataset/sequence`` as the reader named it (a sequence given by path shows its name)."""
    m = unit.get("metrics") or {}
    return f"{m['dataset']}/{m['sequence']}" if m.get("dataset") and m.get("sequence") else key


def table_rows(units: dict[str, dict], key: str, digits: int) -> tuple[list[str], list[list[str]]]:
    """Header and rows of one metric's table: a row per sequence, then mean, median and failures."""
    variants = _variants(units)
    header = ["sequence"] + variants
    rows = []
    vals: dict[str, list[float]] = {v: [] for v in variants}
    fails = {v: 0 for v in variants}
    for k, u in units.items():
        if "error" in u:
            rows.append([k] + [f"error: {u['error']}"] + [""] * (len(variants) - 1))
            continue
        ms = u["metrics"]["variants"]
        row = [label(k, u)]
        for v in variants:
            m = ms.get(v)
            row.append(_cell(m, key, digits))
            if m is not None:
                if key == "ate_rmse" and m.get("failed"):
                    fails[v] += 1
                elif (x := _value(m, key)) is not None:
                    vals[v].append(x)
        rows.append(row)
    rows.append(["mean (where not Fail)"] + [f"{sum(vals[v]) / len(vals[v]):.{digits}f}" if vals[v] else "-" for v in variants])
    rows.append(["median"] + [f"{statistics.median(vals[v]):.{digits}f}" if vals[v] else "-" for v in variants])
    if key == "ate_rmse":
        n = sum(1 for u in units.values() if "error" not in u)
        rows.append(["Fail"] + [f"{fails[v]}/{n}" for v in variants])
    return header, rows


def _trials_by_sequence(units: dict[str, dict]) -> dict[str, dict[str, list]]:
    """``{sequence label: {variant: ATE per trial (None: failed)}}`` of the units with 2+ trials."""
    out: dict[str, dict[str, list]] = {}
    for k, u in units.items():
        if "error" in u:
            continue
        tv = {v: list(m["ate_trials"]) for v, m in u["metrics"]["variants"].items()
              if isinstance(m.get("ate_trials"), list) and len(m["ate_trials"]) >= 2}
        if len(tv) >= 2:
            out[label(k, u)] = tv
    return out


def pooled_comparisons(units: dict[str, dict], references, alpha: float = 0.05, n_boot: int = 2000) -> list:
    """The pooled verdict of each pair (:func:`harness.eval.compare.comparison_pairs` of the
    variants with ``references``) over the sequences where both ran with several trials."""
    from harness.eval.compare import comparison_pairs, pooled_variants

    trials = _trials_by_sequence(units)
    if not trials:
        return []
    pairs = comparison_pairs(_variants(units), references)
    pairs = [(a, b) for a, b in pairs if any(a in tv and b in tv for tv in trials.values())]
    return pooled_variants(trials, pairs, alpha, n_boot) if pairs else []


_SHORT = {"a better": "<", "b better": ">", "equivalent": "=", "undecided": "?"}


def verdict_rows(units: dict[str, dict]) -> tuple[list[str], list[list[str]]]:
    """Per sequence, each unit's comparisons: ``<`` the first variant better, ``>`` worse, ``=``
    equivalent, ``?`` undecided, with the Hodges-Lehmann ATE ratio."""
    pairs: list[str] = []
    rows = []
    for k, u in units.items():
        comps = (u.get("metrics") or {}).get("comparisons") or []
        cells = {}
        for c in comps:
            name = f"{c['a']} / {c['b']}"
            if name not in pairs:
                pairs.append(name)
            r = "(a side fails)" if c.get("ratio") is None else f"{c['ratio']:.2f}"
            cells[name] = f"{_SHORT.get(c['verdict'], '?')} {r}"
        if comps:
            rows.append((label(k, u), cells))
    return ["sequence"] + pairs, [[s] + [cells.get(p, "") for p in pairs] for s, cells in rows]


def _pooled_table(comps: list) -> list[str]:
    if not comps:
        return []
    c0 = comps[0]
    lines = [f"## Pooled over sequences ({c0.test}; Holm over {c0.m} pair(s) at {c0.alpha:g}; ratio: the median "
             "per-sequence ATE ratio with a hierarchical bootstrap 95 % interval)", "",
             "| pair | sequences | first lower on | pooled ratio (95 % CI; 0: the second fails on most) | p | Holm p | verdict |",
             "|---|---|---|---|---|---|---|"]
    from harness.eval.compare import ratio_text, verdict_text

    for c in comps:
        r = ratio_text(c.ratio)
        ci = "" if c.ratio_lo is None else f" ({ratio_text(c.ratio_lo)}-{ratio_text(c.ratio_hi)})"
        v = verdict_text(c.verdict, c.a, c.b)
        if c.note:
            v += f" ({c.note})"
        fails = [(c.b, sum(x == -math.inf for x in c.log_ratios)), (c.a, sum(x == math.inf for x in c.log_ratios))]
        lower = f"{c.n_a_better}" + "".join(f"; {who} fails every trial on {k}" for who, k in fails if k)
        lines.append(f"| {c.a} / {c.b} | {len(c.log_ratios)} | {lower} | {r}{ci} | {c.p:.3g} | "
                     f"{c.p_holm:.3g} | {v} |")
    return lines + [""]


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _kind(units: dict[str, dict]) -> list[tuple[str, str, int, bool]]:
    ms = [m for u in units.values() for m in (u.get("metrics") or {}).get("variants", {}).values()]
    tables = []
    if any("ate_rmse" in m for m in ms):
        tables += TIO_TABLES
    if any(m.get("ate_alignment") == "4dof" for m in ms):
        tables += VIO_TABLES
    if any("abs_rel" in m for m in ms):
        tables += DEPTH_TABLES
    return tables or TIO_TABLES


def write_tables(res, out: Path, references=("none", "tidy"), alpha: float = 0.05) -> dict[str, Path]:
    """Write the four files at the top of ``out``; returns their paths. ``references`` and
    ``alpha``: the pooled comparisons' (the pipeline's ``compare:``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    units = res.units
    cfg = res.config
    parts = [f"# Sweep: {cfg.pipeline} over {len(units)} sequences",
             "",
             f"variants {', '.join(_variants(units)) or '-'}; trials {cfg.trials or 'the pipeline default'}; "
             f"{len(res.skipped)} unit(s) reused from an earlier run, {len(res.failed())} failed; {res.wall_s:.0f} s", ""]
    for key, title, digits, lower in _kind(units):
        header, rows = table_rows(units, key, digits)
        parts += [f"## {title} ({'lower' if lower else 'higher'} is better)", "", markdown(header, rows), ""]
    vh, vr = verdict_rows(units)
    if vr:
        parts += ["## Verdicts per sequence (each unit's comparisons, Holm within the sequence: "
                  "< first better, > second better, = equivalent, ? undecided; the ATE ratio first/second)", "",
                  markdown(vh, vr), ""]
    pooled = pooled_comparisons(units, references, alpha)
    parts += _pooled_table(pooled)
    md = out / "sweep.md"
    md.write_text("\n".join(parts))
    # long CSV: one row per sequence x variant x metric
    keys = ["ate_rmse", "ate_lo", "ate_hi", "failed", "static_ratio", "init_frame", "abs_rel", "a1", "density", "flicker"]
    csv_path = out / "sweep.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["sequence", "variant", "metric", "value"])
        for k, u in units.items():
            if "error" in u:
                w.writerow([k, "", "error", u["error"]])
                continue
            for v, m in u["metrics"]["variants"].items():
                for key in keys:
                    if key in m:
                        w.writerow([k, v, key, m[key]])
    js = out / "sweep.json"
    from harness.sinks.report import _jsonable

    js.write_text(json.dumps({"config": {k: getattr(cfg, k) for k in vars(cfg)}, "skipped": res.skipped,
                              "wall_s": res.wall_s, "pooled": [_jsonable(c.to_dict()) for c in pooled],
                              "units": units}, indent=1, default=str))  # fmt: skip
    png = out / "sweep.png"
    plot(units, _kind(units)[0], png)
    return {"md": md, "csv": csv_path, "json": js, "png": png}


def plot(units: dict[str, dict], table: tuple[str, str, int, bool], path: Path) -> None:
    """Grouped bars: the first table's metric per sequence and variant (Fail as an x at the top)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    key, title, _digits, _lower = table
    variants = _variants(units)
    seqs = [k for k, u in units.items() if "error" not in u]
    names = [label(k, units[k]) for k in seqs]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(seqs) * max(1, len(variants)) / 2), 4.0), dpi=110)
    width = 0.8 / max(1, len(variants))
    top = 0.0
    for j, v in enumerate(variants):
        xs, ys, fx = [], [], []
        for i, k in enumerate(seqs):
            m = units[k]["metrics"]["variants"].get(v)
            if m is None:
                continue
            x = i + (j - (len(variants) - 1) / 2) * width
            val = _value(m, key)
            if key == "ate_rmse" and m.get("failed"):
                fx.append(x)
            elif val is not None:
                xs.append(x)
                ys.append(val)
                top = max(top, val)
        bars = ax.bar(xs, ys, width=width, label=v)
        if fx:
            ax.plot(fx, [0.0] * len(fx), "x", color=bars.patches[0].get_facecolor() if bars.patches else "k", markersize=8)
    ax.set_xticks(np.arange(len(seqs)))
    ax.set_xticklabels(names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(title)
    ax.set_title(f"{title} per sequence (x at 0: Fail)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
