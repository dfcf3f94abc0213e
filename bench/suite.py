"""The benchmark suite: one pipeline over the registry's ``bench`` sequences, with the verdicts.

The suite is the synthetic dataset's ``split: bench`` (harness/datasets.yaml): scene x trajectory
x both noise families (tidy.noise's ``indoor_severe``, the independent ``indep_v1``), two of them on
an OBV-like rig the odometry was not tuned on. It runs as a ``harness sweep`` (resumable: finished
sequences are kept under ``--out``), then writes ``docs/results/suite_<pipeline>.json`` (the
sweep's per-sequence metrics and verdicts, the pooled verdicts, the command, commit, machine, CPU
path, date) and renders ``docs/results/suite_<pipeline>.md`` from it.

    .venv/bin/python bench/suite.py --pipeline tio --workers 2
    .venv/bin/python bench/suite.py --pipeline tio --render-only   # the .md again from the .json
    .venv/bin/python bench/suite.py --pipeline tio --rerun tidy,tidy_video   # after a change to those

``--rerun``: the variants whose code changed run again (under ``<out>_rerun``); every other
variant's trials come from the finished sweep under ``<out>`` (which must hold the same request:
this machine's earlier run), each sequence's comparisons are recomputed over the combined trials,
and the tables are written under ``<out>_merged``. The JSON's history says which commit ran which
variants.

BM3D variants are left out of the default variants: at 320x256 it takes about 6 s a frame on one
core, hours for the suite (bench/faint_noise.py compares them on one sequence).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from result import RESULTS, ROOT, provenance  # noqa: E402

from tidy.fileio import atomic_write  # noqa: E402
VARIANTS = "none,destripe,tidy,fpn_video,tidy_video,clean"


def run(pipeline: str, variants: str, trials: int, workers: int, out: Path, previous: dict | None = None,
        rerun: list[str] | None = None) -> dict:
    """Run (or resume) the sweep; ``previous``: the committed JSON, whose ``history`` (which commit
    ran which sequences, how long, how busy) is carried over for the sequences reused; ``rerun``:
    the variants to run again, the others' trials taken from the finished sweep under ``out``."""
    from harness.pipeline import load_pipeline
    from harness.sweep import SweepConfig, dataset_sequences, run_sweep
    from harness.sweep.sweep import replace_variants
    from harness.sweep.tables import write_tables

    seqs = dataset_sequences("synthetic", "bench")
    cfg = SweepConfig(pipeline=pipeline, sequences=seqs, out=str(out), dataset="synthetic", variants=variants.split(","),
                      trials=trials, workers=workers)

    def progress(done, total, key, state):
        print(f"[{done}/{total}] {key}: {state}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    res = run_sweep(cfg, progress=progress)
    if rerun:
        ran_before = [k for k in res.units if k not in res.skipped]
        if ran_before:
            raise SystemExit(f"error: --rerun needs the finished sweep under {out}; it had to run {len(ran_before)} "
                             "sequence(s) now, so nothing is left to reuse: run without --rerun")
        bad = sorted(set(rerun) - set(cfg.variants))
        if bad:
            raise SystemExit(f"error: --rerun {','.join(bad)}: not among the variants {','.join(cfg.variants)}")
        new_cfg = SweepConfig(pipeline=pipeline, sequences=seqs, out=str(out) + "_rerun", dataset="synthetic",
                              variants=rerun, trials=trials, workers=workers)
        new = run_sweep(new_cfg, progress=progress)
        spec = load_pipeline(pipeline).compare
        res = replace_variants(res, new, rerun, spec.references, spec.alpha, spec.margin)
        res.skipped = list(new.skipped)
        out = Path(str(out) + "_merged")
        write_tables(res, out, spec.references, spec.alpha)
        ran = [k for k in new.units if k not in new.skipped]
    else:
        ran = [k for k in res.units if k not in res.skipped]
    sweep = json.loads((out / "sweep.json").read_text())
    wall = time.perf_counter() - t0
    history = previous.get("history", []) if previous else []
    prov = provenance(workers)
    if ran:  # an invocation that reused every sequence adds nothing to how the figures were made
        history.append({"commit": prov["commit"], "date": prov["date"], "wall_s": wall, "ran": ran,
                        "cpu_path": prov["cpu_path"], "loadavg_1_5_15": prov["machine"]["loadavg_1_5_15"],
                        "variants": rerun or cfg.variants})
    return {
        "history": history,
        "command": prov["command"],
        "pipeline": pipeline, "variants": variants.split(","), "trials": trials, "sequences": seqs,
        "commit": prov["commit"], "date": prov["date"], "machine": prov["machine"], "cpu_path": prov["cpu_path"],
        "wall_s": time.perf_counter() - t0, "reused_units": res.skipped,
        "pooled": sweep["pooled"], "sweep_md": (out / "sweep.md").read_text(),
    }


def render(doc: dict) -> str:
    m = doc["machine"]
    head = [f"# Benchmark suite: {doc['pipeline']} over {len(doc['sequences'])} sequences", "",
            "Generated by `bench/suite.py` from `suite_" + doc["pipeline"] + ".json`; do not edit by hand.", "",
            f"- command: `{doc['command']}`",
            f"- tables made at {doc['commit']} on {doc['date']}; machine: {m['cpu']}, {m['logical_cores']} cores, "
            f"{m['threads']} workers",
            f"- sequences: {', '.join(doc['sequences'])} (harness/datasets.yaml, split bench)"]
    for h in doc.get("history", []):
        which = f" ({', '.join(h['variants'])})" if h.get("variants") else ""
        head.append(f"- ran {len(h['ran'])} sequence(s){which} at {h['commit']} on {h['date']}: {h['wall_s'] / 60:.0f} min, "
                    f"CPU path {h['cpu_path']}, load average at the end {h['loadavg_1_5_15']}")
    head += ["", ""]
    body = doc["sweep_md"].split("\n", 1)[1] if doc["sweep_md"].startswith("# ") else doc["sweep_md"]
    return "\n".join(head) + body.lstrip("\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pipeline", default="tio")
    ap.add_argument("--variants", default=VARIANTS)
    ap.add_argument("--trials", type=int, default=7)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="sweep folder (default runs/bench_suite_<pipeline>)")
    ap.add_argument("--render-only", action="store_true", help="render the .md from the committed .json")
    ap.add_argument("--rerun", default=None, help="comma-separated variants to run again (the others reused; see above)")
    args = ap.parse_args(argv)
    js = RESULTS / f"suite_{args.pipeline}.json"
    if args.render_only:
        doc = json.loads(js.read_text())
    else:
        previous = json.loads(js.read_text()) if js.is_file() else None
        doc = run(args.pipeline, args.variants, args.trials, args.workers,
                  args.out or ROOT / "runs" / f"bench_suite_{args.pipeline}", previous,
                  args.rerun.split(",") if args.rerun else None)
        RESULTS.mkdir(parents=True, exist_ok=True)
        atomic_write(js, json.dumps(doc, indent=1) + "\n")
    md = RESULTS / f"suite_{args.pipeline}.md"
    atomic_write(md, render(doc))
    print(md.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
