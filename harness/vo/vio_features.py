"""The VIO's feature manager: which keyframe of the window saw which track where, and which tracks
are landmarks in the window (the bookkeeping of VINS-Mono's FeatureManager; the geometry, the
triangulation and the factors are :mod:`harness.vo.vio`'s)."""

from __future__ import annotations

import numpy as np


class FeatureManager:
    """Keyframes in the window, oldest first, with their observations; the landmarks among the tracks."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.keyframes: list[tuple[int, int]] = []  # (keyframe index, t_ns)
        self.obs: dict[int, dict[int, np.ndarray]] = {}  # keyframe index -> {track id: uv}
        self.frame_of: dict[int, int] = {}  # keyframe index -> frame index
        self.landmarks: set[int] = set()

    def add_keyframe(self, k: int, t_ns: int, frame: int, obs: dict[int, np.ndarray]) -> None:
        self.keyframes.append((k, int(t_ns)))
        self.frame_of[k] = int(frame)
        self.obs[k] = obs

    def seen_by(self, track: int) -> list[tuple[int, np.ndarray]]:
        """``(keyframe, uv)`` of every keyframe in the window that observed ``track``, oldest first."""
        return [(k, self.obs[k][track]) for k in self.obs if track in self.obs[k]]

    def first_seen(self, tracks) -> dict[int, int]:
        """The oldest keyframe of the window that observed each of ``tracks`` (those seen at all)."""
        first: dict[int, int] = {}
        for k, _t in self.keyframes:
            seen = self.obs.get(k, {})
            for i in tracks:
                if i not in first and i in seen:
                    first[i] = k
        return first

    def prune(self, alive: set[int], x_key, l_key) -> None:
        """Keep the keyframes and landmarks whose keys (``x_key(k)``, ``l_key(i)``) the window still holds."""
        self.landmarks = {i for i in self.landmarks if int(l_key(i)) in alive}
        self.keyframes = [(k, t) for k, t in self.keyframes if int(x_key(k)) in alive]
        for k in set(self.obs) - {k for k, _ in self.keyframes}:
            del self.obs[k]
