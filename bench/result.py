"""A benchmark's result as plain data: its tables plus where they came from, written as JSON.

Every benchmark that answers a question of ``docs/results`` ends with :func:`write_result`: the
figures (tables of rows), the command that made them, the commit, the machine, the CPU code path
(``OPENCV_CPU_DISABLE``) and the date go to ``docs/results/<name>.json``; ``bench/report.py``
(``make results``) renders ``docs/results/<name>.md`` from it. A page is never edited by hand, and
``tests/test_results_pages.py`` fails when a page no longer matches its JSON.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from machine import machine_info

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


@dataclass
class Table:
    """One table of a result: a title, its column names and its rows (numbers, strings or None)."""

    title: str
    columns: list[str]
    rows: list[list[Any]]
    note: str = ""
    digits: dict[str, int] = field(default_factory=dict)  # column -> decimals shown (default 3)

    def __post_init__(self) -> None:
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(f"table {self.title!r}: row {i} has {len(row)} cells for {len(self.columns)} columns")


def _plain(value: Any) -> Any:
    """JSON-safe: numpy scalars to Python numbers, NaN/inf to None."""
    if hasattr(value, "item") and not isinstance(value, (list, dict, str)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def provenance(threads: int | None) -> dict[str, Any]:
    """The command, commit, machine, CPU code path and date of a run of this process (``threads``:
    what the benchmark used, None where its printed report says)."""
    from tidy.fileio import git_revision

    argv = [Path(sys.argv[0]).as_posix()] if sys.argv and sys.argv[0] else []
    if argv and Path(argv[0]).is_absolute():
        try:
            argv = [Path(argv[0]).relative_to(ROOT).as_posix()]
        except ValueError:
            pass
    return {
        "command": " ".join(["python", *argv, *sys.argv[1:]]),
        "commit": git_revision(short=True),
        "machine": machine_info(threads),
        "cpu_path": os.environ.get("OPENCV_CPU_DISABLE") or "default",
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
    }


def write_result(name: str, question: str, tables: list[Table], *, threads: int | None = 1, notes: list[str] | None = None,
                 method: str = "", output: str = "", out_dir: Path | None = None) -> Path:
    """Write ``<out_dir or docs/results>/<name>.json`` (atomically) and return its path.

    ``question``: the one question the page answers, as its title. ``method``: how the figures are
    made, in a paragraph (what the benchmark's docstring says, shortened). ``notes``: lines printed
    under the tables (what a reader needs to read them; no figures that the tables do not hold).
    ``output``: a script's printed report verbatim, for one that prints no markdown table."""
    doc = {"kind": "tables", "name": name, "question": question, "method": method, **provenance(threads),
           "tables": [_plain(asdict(t)) for t in tables], "notes": list(notes or []), "output": output}
    from tidy.fileio import atomic_write

    out = (out_dir or RESULTS) / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out} (render it with: python bench/report.py)", file=sys.stderr)
    return out


def parse_markdown_tables(text: str) -> tuple[list[Table], list[str]]:
    """The markdown tables in a script's printed ``text`` and its other non-empty lines, in order.
    A table is titled by the last heading (``#`` line) printed since the previous table, else by
    the last line printed before it."""
    tables: list[Table] = []
    rest: list[str] = []
    lines = text.splitlines()
    i, heading, last = 0, "", ""
    while i < len(lines):
        line = lines[i].rstrip()
        if line.startswith("|") and i + 1 < len(lines) and set(lines[i + 1].replace("|", "").strip()) <= set("-: "):
            cols = [c.strip() for c in line.strip("|").split("|")]
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].rstrip().strip("|").split("|")]
                rows.append((cells + [""] * len(cols))[: len(cols)])
                i += 1
            title = heading or last or f"table {len(tables) + 1}"
            if title in rest:
                rest.remove(title)
            tables.append(Table(title.lstrip("#").strip(), cols, rows))
            heading = last = ""
            continue
        if line.strip():
            if line.startswith("#"):
                heading = line
            last = line
            rest.append(line)
        i += 1
    return tables, [r.lstrip("#").strip() for r in rest]


class _Tee:
    def __init__(self, stream):
        self.stream, self.parts = stream, []

    def write(self, s: str) -> int:
        self.parts.append(s)
        return self.stream.write(s)

    def flush(self) -> None:
        self.stream.flush()

    def __getattr__(self, name):
        return getattr(self.stream, name)


def recorded(name: str, question: str, method: str = "", threads: int | None = None):
    """Wrap a benchmark's ``main``: what it prints goes to the terminal as before, and on success its
    markdown tables (and the lines printed beside them), or else its whole printed report, become
    ``docs/results/<name>.json``.
    ``--no-result`` on the command line (removed before ``main`` sees it) writes nothing."""

    def wrap(main):
        def run(*args, **kwargs):
            write = "--no-result" not in sys.argv
            if not write:
                sys.argv.remove("--no-result")
            tee = _Tee(sys.stdout)
            sys.stdout = tee
            try:
                rc = main(*args, **kwargs)
            finally:
                sys.stdout = tee.stream
            if write and not rc:
                tables, lines = parse_markdown_tables("".join(tee.parts))
                title = question.replace("``", "`").replace(":mod:", "").replace(":class:", "").replace(":func:", "")
                if tables:
                    write_result(name, title, tables, threads=threads, notes=lines, method=method)
                else:  # a fixed-width report: kept as printed
                    write_result(name, title, [], threads=threads, method=method, output="".join(tee.parts))
            return rc

        return run

    return wrap
