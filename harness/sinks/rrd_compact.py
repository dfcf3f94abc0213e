"""The ``.rrd`` footer pass: a footer-less recording rewritten with rerun's footer, its chunks merged.

The ``rerun`` sink (:mod:`harness.sinks.rerun_sink`) streams its file without a footer, so that the
file sink does not hold every chunk's manifest entry for the whole run; at the end
:func:`compact_in_child` runs :func:`compact_with_footer` in a child process. That pass copies
every chunk, merging consecutive chunks of an entity up to :data:`COMPACT_MAX_BYTES` /
:data:`COMPACT_MAX_ROWS` (far fewer chunks, a smaller file), writes the footer that ``store()`` and
``rerun rrd verify`` need, and renames the copy over the original; its memory is bounded by one
pending chunk per entity.
"""

from __future__ import annotations

import os
import sys

from harness.errors import HarnessError
from harness.sinks.rerun_blueprint import build_blueprint

COMPACT_MAX_BYTES = 4 << 20
COMPACT_MAX_ROWS = 4096
"""Limits of a merged chunk in the footer pass (:func:`compact_with_footer`)."""
QUIET_FOOTER_LOG = "warn,re_log_encoding::rrd::file_sink=error"
"""``RUST_LOG`` that keeps rerun quiet about the footer-less file the sink streams."""


def compact_in_child(path, blueprint_args: dict, application_id: str, recording_id: str) -> str | None:
    """:func:`compact_with_footer` in a child process (this Python, this ``sys.path``), so the run's
    own memory never holds the pass (its peak is then the streaming run's). Returns ``None`` on
    success, else what went wrong in one line."""
    import pickle
    import subprocess

    job = pickle.dumps((str(path), blueprint_args, application_id, recording_id))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    env.setdefault("RUST_LOG", QUIET_FOOTER_LOG)
    try:
        proc = subprocess.run([sys.executable, "-c", "from harness.sinks.rrd_compact import _compact_job; _compact_job()"],
                              input=job, env=env, capture_output=True, timeout=3600)  # fmt: skip
    except (OSError, subprocess.SubprocessError) as exc:
        return f"{type(exc).__name__}: {exc}"
    if proc.returncode != 0:
        lines = proc.stderr.decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else f"exit status {proc.returncode}"
    return None


def _compact_job() -> None:
    """The child of :func:`compact_in_child`: the job from stdin (pickled by the parent)."""
    import pickle

    path, blueprint_args, application_id, recording_id = pickle.loads(sys.stdin.buffer.read())
    compact_with_footer(path, build_blueprint(**blueprint_args), application_id, recording_id)


def compact_with_footer(path, blueprint, application_id: str, recording_id: str,
                        max_bytes: int = COMPACT_MAX_BYTES, max_rows: int = COMPACT_MAX_ROWS) -> None:
    """Rewrite the footer-less recording at ``path`` with rerun's footer and ``blueprint`` as its
    default, in one streaming pass; the copy is renamed over ``path`` only when complete.

    Every chunk is copied; consecutive chunks of one entity with one schema are merged (rows in
    their order) up to ``max_bytes`` / ``max_rows``, so the footer's manifest (and its memory while
    written) has tens of entries instead of one per batcher tick and entity. Static chunks and the
    recording's properties pass through as they are. Memory: one pending chunk per entity, and
    at most ``4 * max_bytes`` queued for the writer (it is flushed as the pass goes).
    """
    import warnings

    import pyarrow as pa
    import rerun as rr
    from rerun.chunk import Chunk, RrdReader

    from tidy.fileio import atomic_path

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*no footer.*")  # the file being mended has none, by design
        reader = RrdReader(str(path))
        entry = next(iter(reader.recordings()), None)
        if entry is None:
            raise HarnessError(f"{path}: no recording in the file")
        with atomic_path(path) as tmp:
            out = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False)
            out.save(str(tmp), default_blueprint=blueprint)
            pending: dict[tuple, list] = {}  # key -> [record batches, bytes, rows]
            queued = [0]  # bytes handed to the writer since its last flush

            def send(key: tuple) -> None:
                rbs = pending.pop(key)[0]
                for c in Chunk.from_record_batch(rbs[0] if len(rbs) == 1 else pa.concat_batches(rbs)):
                    rr.send_chunks(c, recording=out)
                queued[0] += sum(rb.nbytes for rb in rbs)
                if queued[0] > 4 * max_bytes:  # the writer's queue is unbounded: let it catch up
                    out.flush()
                    queued[0] = 0

            for chunk in reader.stream(store=entry):
                if chunk.is_static:
                    rr.send_chunks(chunk, recording=out)
                    continue
                rb = chunk.to_record_batch()
                # without its chunk id the batch gets a fresh one (and fresh row ids in the same order)
                rb = rb.replace_schema_metadata({k: v for k, v in (rb.schema.metadata or {}).items() if k != b"rerun:id"})
                key = (chunk.entity_path, tuple((f.name, str(f.type), tuple(sorted((f.metadata or {}).items())))
                                                for f in rb.schema))  # fmt: skip
                held = pending.get(key)
                if held is not None and (held[1] + rb.nbytes > max_bytes or held[2] + rb.num_rows > max_rows):
                    send(key)
                    held = None
                if held is None:
                    pending[key] = [[rb], rb.nbytes, rb.num_rows]
                else:  # the same fields in another metadata order: the first batch's schema
                    held[0].append(pa.RecordBatch.from_arrays(rb.columns, schema=held[0][0].schema))
                    held[1] += rb.nbytes
                    held[2] += rb.num_rows
            for key in list(pending):
                send(key)
            out.flush()
            out.disconnect()
