"""What a sink is: it observes every variant's data of one frame at once (Rerun, MCAP, reports).

Sinks own file formats; the runner never does. Each sink class declares a ``Config`` dataclass;
its YAML ``params`` are validated against it.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

from harness.core.results import RunResult
from harness.core.run_types import FrameData, RunContext
from harness.core.sequence import Frame


class Sink(abc.ABC):
    """A stage that observes all variants of each frame (logging, recording)."""

    name: ClassVar[str]
    Config: ClassVar[type]

    def __init__(self, config: Any, ctx: RunContext) -> None:
        self.config = config
        self.ctx = ctx

    @abc.abstractmethod
    def observe(self, frame: Frame, per_variant: dict[str, FrameData]) -> None:
        """Record one frame (trial 0 of each variant)."""

    def close(self, result: RunResult | None = None) -> None:
        """Flush and close; ``result`` is the run's result when it completed, else None (an
        interrupted run: the sink leaves nothing that looks complete)."""
