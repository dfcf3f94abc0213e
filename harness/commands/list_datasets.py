"""``harness list``: registered datasets and sequences, and which are on disk."""

from __future__ import annotations

import argparse
import json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", help="only this dataset")
    p.add_argument("--root", help="look for the data under DIR instead of the configured roots")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--no-gt-check", action="store_true",
                   help="do not open present sequences to check their ground truth (faster on big bags)")


def run(args: argparse.Namespace) -> int:
    from harness.datasets import load_registry, present as on_disk

    reg = load_registry()
    names = [args.dataset] if args.dataset else list(reg.datasets)
    rows = []
    for n in names:
        ds = reg.dataset(n)
        aliases = {}
        for a, ts in ds.aliases.items():
            for t in ts:
                aliases.setdefault(t, []).append(a)
        for s in ds.sequences.values():
            present = on_disk(ds, s, args.root)
            rows.append({
                "dataset": ds.name, "sequence": s.name, "aliases": aliases.get(s.name, []),
                "present": present, "split": s.split, "file": s.file[0] if s.file else None,
                "gt": _gt_status(reg, ds, s, args.root) if present and not args.no_gt_check else None,
            })
    if args.json:
        out = {"registry": [str(f) for f in reg.files], "datasets": {
            n: {"reader": reg.datasets[n].reader, "roots": [str(r) for r in reg.datasets[n].search_roots(args.root)],
                "url": reg.datasets[n].url} for n in names}, "sequences": rows}
        print(json.dumps(out, indent=1))
        return 0
    print(f"registry: {', '.join(map(str, reg.files))}")
    for n in names:
        ds = reg.datasets[n]
        roots = ds.search_roots(args.root)
        there = sum(r["present"] for r in rows if r["dataset"] == n)
        state = "exists" if any(r.is_dir() for r in roots) else "missing"
        print(f"\n{n} ({ds.reader}): {ds.description}")
        print(f"  root: {', '.join(map(str, roots))} [{state}]; {there}/{len(ds.sequences)} sequences present")
        for r in rows:
            if r["dataset"] != n:
                continue
            extra = []
            if r["aliases"]:
                extra.append("alias " + ", ".join(r["aliases"]))
            if r["file"]:
                extra.append(r["file"])
            if r["split"]:
                extra.append(r["split"])
            if r["gt"] is not None:
                extra.append(r["gt"])
            mark = "x" if r["present"] else " "
            cached = " (generated on first use)" if ds.reader == "synthetic" and not r["present"] else ""
            print(f"  [{mark}] {r['sequence']:<34} {'; '.join(extra)}{cached}")
    return 0


def _gt_status(reg, ds, seq, root) -> str:
    """``"GT"`` or ``"no GT: <why>"`` for a sequence on disk (synthetic ones always carry GT)."""
    from harness.core.sequence import NO_GT_REASON
    from harness.datasets import open_sequence
    from harness.errors import HarnessError

    if ds.reader == "synthetic":
        return "GT"
    try:
        s = open_sequence(seq.name, dataset=ds.name, root=root, registry=reg)
        gt = s.ground_truth()
    except HarnessError as exc:
        return f"unreadable: {exc}"
    if gt is not None and len(gt) >= 2:
        return "GT"
    return f"no GT: {s.gt_missing_reason or NO_GT_REASON}"
