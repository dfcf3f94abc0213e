"""The pipeline runner: read a sequence once, feed every variant's branch, collect plain results.

``run(pipeline, seq, ...)`` streams frames from the reader exactly once. Each frame is tone-mapped
(temporally stable, see :mod:`harness.tonemapping`), then every variant denoises it once and feeds
its own branch of stages once per trial (trials differ in their seed, which every stage derives its
randomness from: RANSAC samples and, in the KLT stage, a sub-grey-level dither of its input; a stage
that is ``shared_across_trials`` runs once and hands its output to every trial). When a stage
declares ``needs_right`` (stereo depth), each frame's right image is tone-mapped by its own mapper
sharing the left's range and denoised by the same variant's denoiser (``oracle_clean``: the clean
right frame) into ``FrameData.right8``; otherwise right images are never touched. Sinks see all
variants of each frame. Memory stays constant: nothing keeps frames, only per-frame statistics.

Bad frames: an empty frame, or one whose size differs from the first frame's, is an error naming
the frame; a frame whose stamp is not after the previous frame's (time going backwards, a repeated
stamp) is skipped and counted in ``RunResult.warnings["frames_skipped_time_not_increasing"]`` (and so in
``metrics.json``), so stages and evo only ever see increasing time.

``run`` reads as five phases: :func:`plan_run` (load and validate: no model, file or frame yet),
:func:`build_denoisers` and :func:`build_branches` (a denoiser per variant, stage instances per
variant and trial), :func:`build_sinks`, :class:`FrameStream` (read, tone-map, denoise, feed) and
:func:`summarise` (trials combined per variant).

The library returns a :class:`RunResult`; only the CLI prints. When ``out`` is given the run folder
``<out>/<pipeline>/<dataset>/<seq>/<time>/`` receives the resolved config, ``metrics.json``, one TUM
trajectory per variant plus ground truth, and plots (see :mod:`harness.sinks.report`).
"""

from __future__ import annotations

import datetime as _dt
import math
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from harness.config import from_dict, to_dict
from harness.core.results import RunResult, VariantResult
from harness.core.run_types import FrameData, RunContext
from harness.core.sequence import NO_GT_REASON, Sequence, Trajectory
from harness.errors import HarnessError
from harness.pipeline import PipelineConfig, VariantSpec, load_pipeline
from harness.prefetch import lookahead_map
from harness.sinks.base import Sink
from harness.sinks.registry import get_sink_class
from harness.stages.base import StageContext, combine_trials
from harness.stages.denoiser_registry import make_denoiser
from harness.stages.registry import get_stage_class
from harness.tonemapping import StreamToneMapper
from tidy.fileio import git_revision

DEFAULT_SEQUENCE = "synthetic/corridor_circle"


def _open_sequence(seq: str | Sequence | None, dataset: str | None, root: str | Path | None, **opts: Any) -> Sequence:
    if isinstance(seq, Sequence):
        return seq
    from harness.datasets import open_sequence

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


@dataclass
class RunPlan:
    """Phase 1, what will run: the validated pipeline, variants, trials, sequence and stage configs.

    Made by :func:`plan_run` before any model is loaded, any file is written or any frame is read.
    """

    cfg: PipelineConfig
    variants: list[str]
    vspecs: dict[str, VariantSpec]
    trials: int
    max_frames: int | None
    base_seed: int
    sequence: Sequence
    ground_truth: Trajectory | None
    stage_classes: list[tuple[Any, type]]  # (StageSpec, Stage class) in pipeline order
    stage_cfgs: list[Any]  # each stage's validated Config

    @property
    def where(self) -> str:
        return self.cfg.source or self.cfg.name

    def resolved(self) -> dict[str, Any]:
        """The resolved configuration, as saved in ``config.yaml``."""
        return {
            "pipeline": to_dict(self.cfg),
            "sequence": {"name": self.sequence.name, "dataset": self.sequence.dataset, "source": str(self.sequence.source)},
            "variants": self.variants,
            "trials": self.trials,
            "max_frames": self.max_frames,
            "seed": self.base_seed,
            "version": __import__("harness").__version__,
            "git_revision": git_revision(short=True),
        }


@dataclass
class Branches:
    """Phase 2, per variant: its denoiser (``None`` = the oracle's clean frames) and, per trial, its
    stage instances."""

    denoisers: dict[str, Any]
    stages: dict[str, list[list]]  # variant -> trial -> [Stage]
    need_right: bool
    """A stage asks for the right stereo image (``needs_right``: a class attribute, or a property when
    it depends on the stage's config, e.g. stereo vs monocular depth)."""


@dataclass
class Streamed:
    """Phase 4's outcome: how many frames went through, what was skipped, denoise times."""

    n_frames: int
    warnings: dict[str, int]
    denoise_ms: dict[str, list[float]]
    t_span_ns: tuple[int, int] | None = None
    """Stamps of the first and last processed frame."""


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
    require_gt: bool = False,
    compare: list[str] | str | None = None,
) -> RunResult:
    """Run ``pipeline`` on ``seq`` and compare ``variants``; see the module docstring.

    ``sinks``: True for the pipeline's sinks, False for none, or a list of sink names.
    ``progress``: True for a tqdm bar, or a callable ``(frames_done, total)``.
    ``prefetch``: denoise the next frame on a worker thread while the stages work on this one
    (same results; the denoiser's time overlaps the stages' where a second core is free).
    ``compare``: the reference variants the table compares the others with, or ``"all"`` (default:
    the pipeline's ``compare.references``).
    """
    plan = plan_run(pipeline, seq, dataset=dataset, root=root, variants=variants, max_frames=max_frames,
                    trials=trials, seed=seed, sequence_options=sequence_options, require_gt=require_gt,
                    compare=compare)  # fmt: skip
    t_start = time.perf_counter()
    denoisers = build_denoisers(plan)
    out_dir = _run_dir(Path(out), plan.cfg, plan.sequence) if out is not None else None
    branches = build_branches(plan, denoisers, out_dir)
    sink_objs = build_sinks(plan, out_dir, sinks, sink_params) if sinks and out_dir is not None else []
    resolved = plan.resolved()
    if out_dir is not None:
        from harness.sinks.report import write_config

        write_config(out_dir, resolved)
    streamed = FrameStream(plan, branches).run(sink_objs, progress=progress, prefetch=prefetch)
    result = summarise(plan, branches, streamed, out_dir, resolved, wall_s=time.perf_counter() - t_start)
    for s in sink_objs:
        s.close(result)
    if out_dir is not None:
        from harness.sinks.report import write_run_folder

        write_run_folder(result)
    return result


# -- phase 1: plan and validate ----------------------------------------------------------------------
def plan_run(pipeline: str | Path | PipelineConfig, seq: str | Sequence | None, *, dataset: str | None = None,
             root: str | Path | None = None, variants: list[str] | None = None, max_frames: int | None = None,
             trials: int | None = None, seed: int | None = None,
             sequence_options: dict[str, Any] | None = None, require_gt: bool = False,
             compare: list[str] | str | None = None) -> RunPlan:  # fmt: skip
    """Load and check everything a run needs; raises :class:`HarnessError` on the first problem.

    ``require_gt``: fail (naming the reason the reader gives) when the sequence has no ground truth.
    """
    cfg = pipeline if isinstance(pipeline, PipelineConfig) else load_pipeline(pipeline)
    if compare is not None:
        import dataclasses

        if isinstance(compare, str) and compare != "all":
            raise HarnessError(f"compare must be a list of reference variants or 'all', got {compare!r}")
        cfg = dataclasses.replace(cfg, compare=dataclasses.replace(cfg.compare, references=compare))
    variant_names = list(variants) if variants else list(cfg.default_variants)
    if not variant_names:
        raise HarnessError("no variants to run")
    if len(set(variant_names)) != len(variant_names):
        raise HarnessError(f"variants repeat: {', '.join(variant_names)}")
    vspecs = {name: cfg.variant(name) for name in variant_names}
    if isinstance(compare, list):
        unknown = [r for r in compare if r not in variant_names]
        if unknown or not compare:
            raise HarnessError(f"--compare names {', '.join(map(repr, unknown)) or 'nothing'}; the run's variants: "
                               f"{', '.join(variant_names)} (or 'all')")
    n_trials = int(trials or cfg.trials)
    if n_trials < 1:
        raise HarnessError(f"trials must be >= 1, got {n_trials}")
    if max_frames is not None and max_frames < 1:
        raise HarnessError(f"--max-frames must be >= 1, got {max_frames}")
    sequence = _open_sequence(seq, dataset, root, **(sequence_options or {}))
    gt = sequence.ground_truth()
    if require_gt and (gt is None or len(gt) < 2):
        why = sequence.gt_missing_reason or NO_GT_REASON
        raise HarnessError(f"{sequence.dataset}/{sequence.name}: no ground truth ({why}); this run needs it")
    where = cfg.source or cfg.name
    stage_classes = [(spec, get_stage_class(spec.name, where)) for spec in cfg.stages]
    stage_cfgs = [from_dict(cls.Config, spec.params, f"{cfg.name}: stages.{spec.name}.params") for spec, cls in stage_classes]
    return RunPlan(cfg=cfg, variants=variant_names, vspecs=vspecs, trials=n_trials, max_frames=max_frames,
                   base_seed=cfg.seed if seed is None else int(seed), sequence=sequence, ground_truth=gt,
                   stage_classes=stage_classes, stage_cfgs=stage_cfgs)  # fmt: skip


# -- phase 2: build branches -------------------------------------------------------------------------
def build_denoisers(plan: RunPlan) -> dict[str, Any]:
    """One denoiser per variant, shared by its trials (``None`` for ``oracle_clean``)."""
    return {name: None if vs.denoiser == "oracle_clean" else make_denoiser(vs.denoiser, vs.params)
            for name, vs in plan.vspecs.items()}  # fmt: skip


def build_branches(plan: RunPlan, denoisers: dict[str, Any], out_dir: Path | None) -> Branches:
    """Fresh stage instances for every variant and trial; trial ``k`` is seeded ``seed + 1000 k``."""
    stages: dict[str, list[list]] = {}
    for name in plan.variants:
        stages[name] = []
        for trial in range(plan.trials):
            ctx = StageContext(sequence=plan.sequence, variant=name, trial=trial, seed=plan.base_seed + 1000 * trial,
                               ground_truth=plan.ground_truth, out_dir=out_dir)  # fmt: skip
            stages[name].append([
                stages[name][0][j] if trial and cls.shared_across_trials else cls(c, ctx)
                for j, ((_, cls), c) in enumerate(zip(plan.stage_classes, plan.stage_cfgs))
            ])  # a stage shared across trials is trial 0's instance in every trial
    need_right = any(bool(getattr(st, "needs_right", False)) for br in stages.values() for sts in br for st in sts)
    return Branches(denoisers=denoisers, stages=stages, need_right=need_right)


# -- phase 3: build sinks ----------------------------------------------------------------------------
def build_sinks(plan: RunPlan, out_dir: Path, sinks: bool | list[str] = True,
                sink_params: dict[str, dict[str, Any]] | None = None) -> list[Sink]:
    """The pipeline's sinks (``sinks=True``) or the named ones, with ``sink_params`` over their YAML params."""
    cfg = plan.cfg
    wanted = [s.name for s in cfg.sinks] if sinks is True else list(sinks)
    specs = {s.name: s for s in cfg.sinks}
    rctx = RunContext(sequence=plan.sequence, pipeline=cfg.name, variants=plan.variants, out_dir=out_dir,
                      ground_truth=plan.ground_truth, options={})  # fmt: skip
    objs = []
    for sname in wanted:
        spec = specs.get(sname)
        params = dict(spec.params) if spec else {}
        params.update((sink_params or {}).get(sname, {}))
        cls = get_sink_class(sname, plan.where)
        objs.append(cls(from_dict(cls.Config, params, f"{cfg.name}: sinks.{sname}.params"), rctx))
    return objs


# -- phase 4: stream frames --------------------------------------------------------------------------
class FrameStream:
    """Reads the sequence once, tone-maps each frame, denoises it per variant and feeds the branches
    and sinks.

    Reading and tone mapping run in the calling thread; the variants' denoisers run on a worker
    thread one frame ahead when ``prefetch`` is on (the stages track frame k while frame k+1 is
    denoised). Both sides keep frame order, so the results are the same either way.
    """

    def __init__(self, plan: RunPlan, branches: Branches) -> None:
        self.plan, self.branches = plan, branches
        tm = plan.cfg.tonemap
        self.mapper_noisy = StreamToneMapper(tm)
        # The oracle's clean frames get their own range: the noisy frames carry the sensor's offset
        # and drift, so their range would clip the clean frames (the dark parts of a clean frame at
        # 0, where the tracker then finds too few features to initialise). Every clean frame goes through it
        # (``FrameData.clean8``, the flicker metric's reference), not only when an oracle runs.
        self.mapper_clean = StreamToneMapper(tm)
        # Right stereo images: own mapper state, the left's fixed range (same 8-bit scale for matching).
        self.mapper_right = StreamToneMapper(tm, share_range_from=self.mapper_noisy)
        self.mapper_clean_right = StreamToneMapper(tm, share_range_from=self.mapper_clean)
        self.need_clean = any(vs.denoiser == "oracle_clean" for vs in plan.vspecs.values())
        # A denoiser that remembers across frames (``stateful``, e.g. a temporal one) gets a second
        # instance for the right camera: each image stream has its own state.
        self.right_denoisers = {
            name: make_denoiser(plan.vspecs[name].denoiser, plan.vspecs[name].params)
            if branches.need_right and getattr(den, "stateful", False) else den
            for name, den in branches.denoisers.items()
        }
        self.warnings: Counter = Counter()
        self.denoise_ms: dict[str, list[float]] = {n: [] for n in plan.variants}
        self._last_t_ns: int | None = None  # the previous frame's stamp, for the gyro's rotation

    def _rotation_px(self, frame) -> float | None:
        """How far the gyro says the view rotated since the previous frame (px), or None (no IMU)."""
        from harness.core.so3 import gyro_rotation, rotation_flow_px

        t0, self._last_t_ns = self._last_t_ns, frame.t_ns
        seq = self.plan.sequence
        if t0 is None or not seq.has_imu:
            return None
        cam = seq.camera
        R = gyro_rotation(frame.imu, t0, frame.t_ns, seq.T_imu_cam)
        return rotation_flow_px(R, cam.fx, cam.fy, cam.width, cam.height)

    def read(self):
        """Frames in increasing time, checked, with their 8-bit input (and clean / right) images."""
        seq, need_right = self.plan.sequence, self.branches.need_right
        shape = last_t = None
        for frame in seq.frames(max_frames=self.plan.max_frames):
            if last_t is not None and frame.t_ns <= last_t:
                # Time going backwards (or a repeated stamp): skip the frame, count it in metrics.json.
                self.warnings["frames_skipped_time_not_increasing"] += 1
                continue
            last_t = frame.t_ns
            shape = _check_frame(seq, frame, shape)
            input8 = self.mapper_noisy(frame.image)
            clean8 = None
            if frame.clean is not None:  # the oracle's input and every variant's flicker reference
                clean8 = self.mapper_clean(frame.clean)
            elif self.need_clean:
                raise HarnessError(f"variant oracle_clean needs clean frames; {seq.name} has none")
            right8 = clean_right8 = None
            if need_right:
                if frame.right is None:
                    raise HarnessError(f"{seq.source or seq.name}: frame {frame.index} has no right stereo image "
                                       f"(a stage of pipeline {self.plan.cfg.name!r} needs stereo)")
                right8 = self.mapper_right(frame.right)
                if self.need_clean:
                    if frame.clean_right is None:
                        raise HarnessError(f"variant oracle_clean needs clean right frames; {seq.name} has none")
                    clean_right8 = self.mapper_clean_right(frame.clean_right)
            yield frame, input8, clean8, right8, clean_right8

    def denoise_all(self, item) -> dict[str, tuple]:
        """Variant -> (denoised 8-bit image, its milliseconds, denoised right image or None)."""
        frame, input8, clean8, right8, clean_right8 = item
        # a temporal denoiser that takes the gyro's rotation (``takes_rotation``) gets it: a still
        # camera then learns nothing from people walking past (both cameras of a rig rotate alike)
        rot = {"rotation_px": self._rotation_px(frame)}
        outputs = {}
        for name in self.plan.variants:
            den = self.branches.denoisers[name]
            kw = rot if getattr(den, "takes_rotation", False) else {}
            t0 = time.perf_counter()
            img8 = clean8 if den is None else den(input8, **kw)
            ms = (time.perf_counter() - t0) * 1e3
            self.denoise_ms[name].append(ms)
            r8 = None
            if self.branches.need_right:
                rden = self.right_denoisers[name]
                r8 = clean_right8 if rden is None else rden(right8, **kw)
            outputs[name] = (img8, ms, r8)
        return outputs

    def feed(self, frame, input8: np.ndarray, outputs: dict[str, tuple], sinks: list[Sink],
             clean8: np.ndarray | None = None) -> None:
        """One frame through every variant's trials, then to the sinks (which see trial 0); ``clean8``
        (the tone-mapped clean frame, or None) reaches every :class:`FrameData`."""
        per_variant: dict[str, FrameData] = {}
        for name in self.plan.variants:
            img8, ms, r8 = outputs[name]
            first = None
            for trial, stages in enumerate(self.branches.stages[name]):
                fd = FrameData(frame=frame, input8=input8, image8=img8, denoise_ms=ms, right8=r8, clean8=clean8)
                for st in stages:
                    if trial and st.shared_across_trials:
                        fd.outputs[st.name] = first.outputs[st.name]  # ran once, in trial 0
                    else:
                        st.process(fd)
                if trial == 0:
                    per_variant[name] = first = fd
        for s in sinks:
            s.observe(frame, per_variant)

    def run(self, sinks: list[Sink], progress: bool | Callable[[int, int | None], None] = False,
            prefetch: bool = True) -> Streamed:
        """Stream the whole sequence; on an error the sinks are closed without a result (no
        half-written recording is left looking complete) and the error propagates."""
        total = _frame_total(self.plan.sequence, self.plan.max_frames)
        bar = _progress_bar(progress, total, f"{self.plan.cfg.name} {self.plan.sequence.name}")
        items = (lookahead_map(self.denoise_all, self.read(), depth=1) if prefetch
                 else ((it, self.denoise_all(it)) for it in self.read()))  # fmt: skip
        n_frames = 0
        completed = False
        span = None
        try:
            for (frame, input8, clean8, *_), outputs in items:
                self.feed(frame, input8, outputs, sinks, clean8=clean8)
                span = (int(frame.t_ns), int(frame.t_ns)) if span is None else (span[0], int(frame.t_ns))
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
                _close_quietly(sinks)
        if n_frames == 0:
            seq = self.plan.sequence
            raise HarnessError(f"{seq.source or seq.name}: no frames to process")
        return Streamed(n_frames=n_frames, warnings=dict(self.warnings), denoise_ms=self.denoise_ms, t_span_ns=span)


def _check_frame(seq: Sequence, frame, shape: tuple | None) -> tuple:
    """The frame's shape; an empty frame or one whose size changed is an error naming the frame."""
    if frame.image.size == 0:
        raise HarnessError(f"{seq.source}: frame {frame.index} is empty ({frame.image.shape})")
    if shape is not None and frame.image.shape != shape:
        raise HarnessError(
            f"{seq.source}: frame {frame.index} is {frame.image.shape[1]}x{frame.image.shape[0]}, "
            f"earlier frames were {shape[1]}x{shape[0]}"
        )
    return frame.image.shape


def _frame_total(seq: Sequence, max_frames: int | None) -> int | None:
    total = seq.n_frames
    if total is not None and max_frames is not None:
        total = min(total, max_frames)
    return total


def _progress_bar(progress, total: int | None, desc: str):
    if progress is not True:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc=desc, leave=False)


def _close_quietly(sinks: list[Sink]) -> None:
    for s in sinks:
        try:
            s.close(None)
        except Exception:  # noqa: BLE001 - keep the original error
            pass


# -- phase 5: summarise ------------------------------------------------------------------------------
def summarise(plan: RunPlan, branches: Branches, streamed: Streamed, out_dir: Path | None,
              resolved: dict[str, Any], wall_s: float = 0.0) -> RunResult:
    """Every variant's trials combined into one :class:`RunResult`."""
    results = {name: summarise_variant(plan, name, branches.stages[name], streamed.denoise_ms[name])
               for name in plan.variants}  # fmt: skip
    warnings = Counter(streamed.warnings)
    for v in results.values():  # the stages' own counts, summed over variants and trials
        warnings.update(v.metrics.get("warnings", {}))
    gt = plan.ground_truth
    gt_len = None
    if gt is not None and streamed.t_span_ns is not None:
        gt_len = gt.between(*streamed.t_span_ns).length_m
    return RunResult(
        pipeline=plan.cfg.name, dataset=plan.sequence.dataset, sequence=plan.sequence.name,
        n_frames=streamed.n_frames, variants=results, ground_truth=gt, out_dir=out_dir,
        warnings=dict(warnings), config=resolved, wall_s=wall_s, gt_length_m=gt_len,
        image_size=(int(plan.sequence.camera.width), int(plan.sequence.camera.height)),
        comparisons=compare_results(results, plan.cfg.compare),
        gt_missing=None if gt is not None and len(gt) >= 2 else (
            plan.sequence.gt_missing_reason or NO_GT_REASON),
    )  # fmt: skip


def compare_results(results: dict[str, VariantResult], spec) -> list:
    """The variants' ATE trials compared as ``spec`` (the pipeline's ``compare:``) says: each pair
    by :func:`harness.eval.compare.compare_variants`, Holm's correction over all of them. Only
    variants with two or more trials take part; fewer than two such variants compare nothing."""
    from harness.eval.compare import compare_variants, comparison_pairs

    trials = {k: v.metrics.get("ate_trials") for k, v in results.items()}
    trials = {k: list(t) for k, t in trials.items() if isinstance(t, list) and len(t) >= 2}
    if len(trials) < 2:
        return []
    pairs = comparison_pairs(list(trials), spec.references)
    return compare_variants(trials, pairs, spec.alpha, spec.margin) if pairs else []


def summarise_variant(plan: RunPlan, name: str, trials: list[list], denoise_ms: list[float]) -> VariantResult:
    """One variant: each trial's stage summaries, their combination, and the files of one trial.

    Files (trajectory, per-frame series) come from one representative trial: the first stage that
    names one decides (the odometry: the non-failed trial nearest the median ATE). A stage may
    combine its own keys (e.g. ATE median over non-failed trials); the rest are combined generically.
    """
    summaries = []
    for stages in trials:
        s: dict[str, Any] = {}
        for st in stages:
            s.update(st.summary())
        summaries.append(s)
    classes = [cls for _, cls in plan.stage_classes]
    picks = (cls.representative_trial(summaries) for cls in classes)
    rep = next((int(r) for r in picks if r is not None), 0)
    arts: dict[str, Any] = {"representative_trial": rep}
    for st in trials[rep]:
        arts.update(st.artifacts())
    combined: dict[str, Any] = {}
    for cls in classes:
        combined.update(cls.combine(summaries))
    for k, v in combine_trials(summaries).items():
        combined.setdefault(k, v)
    warned: Counter = Counter()
    for st in {id(st): st for stages in trials for st in stages}.values():  # a shared stage counts once
        warned.update({f"{st.name}.{k}": int(v) for k, v in st.warnings().items() if v})
    combined["warnings"] = dict(warned)
    ms = np.asarray(denoise_ms)
    combined["representative_trial"] = rep
    combined["denoise_ms_mean"] = float(ms.mean()) if ms.size else math.nan
    combined["denoise_ms_median"] = float(np.median(ms)) if ms.size else math.nan
    return VariantResult(name=name, denoiser=plan.vspecs[name].denoiser, metrics=combined, trials=summaries,
                         artifacts=arts)
