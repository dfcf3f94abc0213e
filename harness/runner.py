"""The pipeline runner: read a sequence once, feed every variant's branch, collect plain results.

``run(pipeline, seq, ...)`` streams frames from the reader exactly once. Each frame is tone-mapped
(temporally stable, see :mod:`harness.tonemapping`), then every variant denoises it once and feeds
its own branch of stages once per trial (trials differ only in their RANSAC seed). When a stage
declares ``needs_right`` (stereo depth), each frame's right image is tone-mapped by its own mapper
sharing the left's range and denoised by the same variant's denoiser (``oracle_clean``: the clean
right frame) into ``FrameData.right8``; otherwise right images are never touched. Sinks see all
variants of each frame. Memory stays constant: nothing keeps frames, only per-frame statistics.

Bad frames: an empty frame, or one whose size differs from the first frame's, is an error naming
the frame; a frame whose stamp is not after the previous frame's (time going backwards, a repeated
stamp) is skipped and counted in ``RunResult.warnings["frames_skipped_time_not_increasing"]`` (and so in
``metrics.json``), so stages and evo only ever see increasing time.

The library returns a :class:`RunResult`; only the CLI prints. When ``out`` is given the run folder
``<out>/<pipeline>/<dataset>/<seq>/<time>/`` receives the resolved config, ``metrics.json``, one TUM
trajectory per variant plus ground truth, and plots (see :mod:`harness.sinks.report`).
"""

from __future__ import annotations

import datetime as _dt
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from harness.config import from_dict, to_dict
from harness.datasets.base import Sequence, Trajectory
from harness.errors import HarnessError
from harness.pipeline import PipelineConfig, load_pipeline
from harness.prefetch import lookahead_map
from harness.stages.base import FrameData, RunContext, StageContext
from harness.stages.denoise import make_denoiser
from harness.stages.registry import get_stage_class
from harness.tonemapping import StreamToneMapper

DEFAULT_SEQUENCE = "synthetic/corridor_circle"


@dataclass
class VariantResult:
    """One variant's outcome: combined metrics over trials plus each trial's own."""

    name: str
    denoiser: str
    metrics: dict[str, Any]
    trials: list[dict[str, Any]]
    artifacts: dict[str, Any] = field(default_factory=dict)  # representative trial: trajectory, per-frame series


@dataclass
class RunResult:
    pipeline: str
    dataset: str
    sequence: str
    n_frames: int
    variants: dict[str, VariantResult]
    ground_truth: Trajectory | None
    out_dir: Path | None = None
    warnings: dict[str, int] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0

    def metrics(self) -> dict[str, Any]:
        """The content of ``metrics.json``."""
        return {
            "pipeline": self.pipeline,
            "dataset": self.dataset,
            "sequence": self.sequence,
            "frames": self.n_frames,
            "gt_length_m": None if self.ground_truth is None else self.ground_truth.length_m,
            "warnings": dict(self.warnings),
            "wall_s": self.wall_s,
            "variants": {k: {"denoiser": v.denoiser, **v.metrics, "trials": v.trials} for k, v in self.variants.items()},
        }

    def table(self) -> str:
        from harness.sinks.report import format_table

        return format_table(self)


def _git_revision() -> str | None:
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).resolve().parent,
            capture_output=True, text=True, timeout=5,
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def combine_trials(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Generic combination: numbers -> median of finite values (ints that are None in some trials:
    median of the others), bools -> majority, else trial 0."""
    if not summaries:
        return {}
    out: dict[str, Any] = {}
    for key in summaries[0]:
        vals = [s.get(key) for s in summaries]
        if all(isinstance(v, bool) for v in vals):
            out[key] = sum(vals) * 2 > len(vals)
        elif all(v is None or (isinstance(v, int) and not isinstance(v, bool)) for v in vals) and any(
            v is not None for v in vals
        ):  # e.g. init_frame: None where a trial never initialised
            ints = [v for v in vals if v is not None]
            out[key] = int(round(float(np.median(ints))))
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            finite = [float(v) for v in vals if math.isfinite(float(v))]
            med = float(np.median(finite)) if finite else math.nan
            out[key] = int(round(med)) if all(isinstance(v, int) for v in vals) and finite else med
        else:
            out[key] = vals[0]
    return out


def _open_sequence(seq: str | Sequence | None, dataset: str | None, root: str | Path | None, **opts: Any) -> Sequence:
    if isinstance(seq, Sequence):
        return seq
    from harness.datasets.registry import open_sequence

    return open_sequence(seq or DEFAULT_SEQUENCE, dataset=dataset, root=root, **opts)


def _run_dir(out: Path, cfg: PipelineConfig, sequence: Sequence) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    safe = lambda s: str(s).replace("/", "_").replace(" ", "_")  # noqa: E731
    base = out / safe(cfg.name) / safe(sequence.dataset) / safe(sequence.name)
    d = base / stamp
    k = 1
    while d.exists():
        d = base / f"{stamp}-{k}"
        k += 1
    try:
        d.mkdir(parents=True)
    except OSError as exc:
        raise HarnessError(f"{d}: cannot create the run folder ({exc.strerror or exc})") from None
    return d


def run(
    pipeline: str | Path | PipelineConfig = "tio",
    seq: str | Sequence | None = None,
    *,
    dataset: str | None = None,
    root: str | Path | None = None,
    variants: list[str] | None = None,
    max_frames: int | None = None,
    trials: int | None = None,
    out: str | Path | None = None,
    sinks: bool | list[str] = True,
    sink_params: dict[str, dict[str, Any]] | None = None,
    progress: bool | Callable[[int, int | None], None] = False,
    seed: int | None = None,
    sequence_options: dict[str, Any] | None = None,
    prefetch: bool = True,
) -> RunResult:
    """Run ``pipeline`` on ``seq`` and compare ``variants``; see the module docstring.

    ``sinks``: True for the pipeline's sinks, False for none, or a list of sink names.
    ``progress``: True for a tqdm bar, or a callable ``(frames_done, total)``.
    ``prefetch``: denoise the next frame on a worker thread while the stages work on this one
    (same results; about 1.3x the frames/s on 2 cores, bench/README.md).
    """
    cfg = pipeline if isinstance(pipeline, PipelineConfig) else load_pipeline(pipeline)
    variant_names = list(variants) if variants else list(cfg.default_variants)
    if not variant_names:
        raise HarnessError("no variants to run")
    if len(set(variant_names)) != len(variant_names):
        raise HarnessError(f"variants repeat: {', '.join(variant_names)}")
    vspecs = {name: cfg.variant(name) for name in variant_names}
    n_trials = int(trials or cfg.trials)
    if n_trials < 1:
        raise HarnessError(f"trials must be >= 1, got {n_trials}")
    if max_frames is not None and max_frames < 1:
        raise HarnessError(f"--max-frames must be >= 1, got {max_frames}")
    base_seed = cfg.seed if seed is None else int(seed)

    sequence = _open_sequence(seq, dataset, root, **(sequence_options or {}))
    gt = sequence.ground_truth()
    t_start = time.perf_counter()

    # Stage classes and configs, validated before any frame is read.
    stage_classes = [(spec, get_stage_class(spec.name, cfg.source or cfg.name)) for spec in cfg.stages]
    stage_cfgs = [from_dict(cls.Config, spec.params, f"{cfg.name}: stages.{spec.name}.params") for spec, cls in stage_classes]

    # Denoisers (one per variant, shared by its trials).
    denoisers = {}
    for name, vs in vspecs.items():
        denoisers[name] = None if vs.denoiser == "oracle_clean" else make_denoiser(vs.denoiser, vs.params)

    out_dir = None
    if out is not None:
        out_dir = _run_dir(Path(out), cfg, sequence)

    # Branches: variant -> trial -> [stage instances]
    branches: dict[str, list[list]] = {}
    for name in variant_names:
        branches[name] = []
        for trial in range(n_trials):
            ctx = StageContext(sequence=sequence, variant=name, trial=trial, seed=base_seed + 1000 * trial,
                               ground_truth=gt, out_dir=out_dir)
            branches[name].append([cls(c, ctx) for (spec, cls), c in zip(stage_classes, stage_cfgs)])
    # A stage asks for the right stereo image with ``needs_right`` (a class attribute, or a property
    # when it depends on the stage's config, e.g. stereo vs monocular depth).
    need_right = any(bool(getattr(st, "needs_right", False)) for br in branches.values() for sts in br for st in sts)

    # Sinks.
    sink_objs = []
    if sinks and out_dir is not None:
        wanted = [s.name for s in cfg.sinks] if sinks is True else list(sinks)
        specs = {s.name: s for s in cfg.sinks}
        rctx = RunContext(sequence=sequence, pipeline=cfg.name, variants=variant_names, out_dir=out_dir,
                          ground_truth=gt, options={})
        for sname in wanted:
            spec = specs.get(sname)
            params = dict(spec.params) if spec else {}
            params.update((sink_params or {}).get(sname, {}))
            cls = get_stage_class(sname, cfg.source or cfg.name)
            sink_objs.append(cls(from_dict(cls.Config, params, f"{cfg.name}: sinks.{sname}.params"), rctx))

    resolved = {
        "pipeline": to_dict(cfg),
        "sequence": {"name": sequence.name, "dataset": sequence.dataset, "source": str(sequence.source)},
        "variants": variant_names,
        "trials": n_trials,
        "max_frames": max_frames,
        "seed": base_seed,
        "version": __import__("harness").__version__,
        "git_revision": _git_revision(),
    }
    if out_dir is not None:
        from harness.sinks.report import write_config

        write_config(out_dir, resolved)

    mapper_noisy = StreamToneMapper(cfg.tonemap)
    mapper_clean = StreamToneMapper(cfg.tonemap, share_range_from=mapper_noisy)
    need_clean = any(vs.denoiser == "oracle_clean" for vs in vspecs.values())
    # Right stereo images: own mapper state, the left's fixed range (same 8-bit scale for matching).
    mapper_right = StreamToneMapper(cfg.tonemap, share_range_from=mapper_noisy)
    mapper_clean_right = StreamToneMapper(cfg.tonemap, share_range_from=mapper_noisy)
    warnings: Counter = Counter()
    denoise_ms: dict[str, list[float]] = {n: [] for n in variant_names}

    total = len(sequence) if _has_len(sequence) else None
    if total is not None and max_frames is not None:
        total = min(total, max_frames)
    bar = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="frame", desc=f"{cfg.name} {sequence.name}", leave=False)

    # Reading and tone mapping run here; the variants' denoisers run on a worker thread one frame
    # ahead when ``prefetch`` is on (the stages track frame k while frame k+1 is denoised). Both
    # sides keep frame order, so the results are the same either way.
    def read():
        shape = last_t = None
        for frame in sequence.frames(max_frames=max_frames):
            if last_t is not None and frame.t_ns <= last_t:
                # Time going backwards (or a repeated stamp): skip the frame, count it in metrics.json.
                warnings["frames_skipped_time_not_increasing"] += 1
                continue
            last_t = frame.t_ns
            if frame.image.size == 0:
                raise HarnessError(f"{sequence.source}: frame {frame.index} is empty ({frame.image.shape})")
            if shape is None:
                shape = frame.image.shape
            elif frame.image.shape != shape:
                raise HarnessError(
                    f"{sequence.source}: frame {frame.index} is {frame.image.shape[1]}x{frame.image.shape[0]}, "
                    f"earlier frames were {shape[1]}x{shape[0]}"
                )
            input8 = mapper_noisy(frame.image)
            clean8 = None
            if need_clean:
                if frame.clean is None:
                    raise HarnessError(f"variant oracle_clean needs clean frames; {sequence.name} has none")
                clean8 = mapper_clean(frame.clean)
            right8 = clean_right8 = None
            if need_right:
                if frame.right is None:
                    raise HarnessError(f"{sequence.source or sequence.name}: frame {frame.index} has no right stereo image "
                                       f"(a stage of pipeline {cfg.name!r} needs stereo)")
                right8 = mapper_right(frame.right)
                if need_clean:
                    if frame.clean_right is None:
                        raise HarnessError(f"variant oracle_clean needs clean right frames; {sequence.name} has none")
                    clean_right8 = mapper_clean_right(frame.clean_right)
            yield frame, input8, clean8, right8, clean_right8

    def denoise_all(item):
        _, input8, clean8, right8, clean_right8 = item
        outputs = {}
        for name in variant_names:
            t0 = time.perf_counter()
            img8 = clean8 if denoisers[name] is None else denoisers[name](input8)
            ms = (time.perf_counter() - t0) * 1e3
            denoise_ms[name].append(ms)
            r8 = None
            if need_right:
                r8 = clean_right8 if denoisers[name] is None else denoisers[name](right8)
            outputs[name] = (img8, ms, r8)
        return outputs

    n_frames = 0
    completed = False
    items = lookahead_map(denoise_all, read(), depth=1) if prefetch else ((it, denoise_all(it)) for it in read())
    try:
        for (frame, input8, *_), outputs in items:
            per_variant: dict[str, FrameData] = {}
            for name in variant_names:
                img8, ms, r8 = outputs[name]
                for trial, stages in enumerate(branches[name]):
                    fd = FrameData(frame=frame, input8=input8, image8=img8, denoise_ms=ms, right8=r8)
                    for st in stages:
                        st.process(fd)
                    if trial == 0:
                        per_variant[name] = fd
            for s in sink_objs:
                s.observe(frame, per_variant)
            n_frames += 1
            if bar is not None:
                bar.update(1)
            elif callable(progress):
                progress(n_frames, total)
        completed = True
    finally:
        items.close()
        if bar is not None:
            bar.close()
        if not completed:
            for s in sink_objs:
                try:
                    s.close(None)
                except Exception:  # noqa: BLE001 - keep the original error
                    pass

    if n_frames == 0:
        raise HarnessError(f"{sequence.source or sequence.name}: no frames to process")

    results: dict[str, VariantResult] = {}
    for name in variant_names:
        summaries = []
        for stages in branches[name]:
            s: dict[str, Any] = {}
            for st in stages:
                s.update(st.summary())
            summaries.append(s)
        # Files (trajectory, per-frame series) come from one representative trial: the first
        # stage that names one decides (the odometry: the non-failed trial nearest the median ATE).
        rep = 0
        for (spec, cls) in stage_classes:
            if hasattr(cls, "representative_trial"):
                rep = int(cls.representative_trial(summaries))
                break
        arts: dict[str, Any] = {"representative_trial": rep}
        for st in branches[name][rep]:
            arts.update(st.artifacts())
        combined: dict[str, Any] = {}
        # A stage may combine its own keys (e.g. ATE median over non-failed trials).
        for (spec, cls) in stage_classes:
            if hasattr(cls, "combine"):
                combined.update(cls.combine(summaries))
        generic = combine_trials(summaries)
        for k, v in generic.items():
            combined.setdefault(k, v)
        ms = np.asarray(denoise_ms[name])
        combined["representative_trial"] = rep
        combined["denoise_ms_mean"] = float(ms.mean()) if ms.size else math.nan
        combined["denoise_ms_median"] = float(np.median(ms)) if ms.size else math.nan
        results[name] = VariantResult(name=name, denoiser=vspecs[name].denoiser, metrics=combined,
                                      trials=summaries, artifacts=arts)

    result = RunResult(
        pipeline=cfg.name, dataset=sequence.dataset, sequence=sequence.name, n_frames=n_frames,
        variants=results, ground_truth=gt, out_dir=out_dir, warnings=dict(warnings), config=resolved,
        wall_s=time.perf_counter() - t_start,
    )
    for s in sink_objs:
        s.close(result)
    if out_dir is not None:
        from harness.sinks.report import write_run_folder

        write_run_folder(result)
    return result


def _has_len(seq: Sequence) -> bool:
    try:
        len(seq)
        return True
    except TypeError:
        return False
