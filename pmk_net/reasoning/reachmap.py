"""Reachability maps: where an arm has a grasp or place pose, as data from sampled IK. Pure.

The ontology names an arm's map (``pmk:reachabilityMap "yumi-reach.npz"``, a file shipped
beside the ontology's Turtle files, written by ``tools/make_reach.py`` from the robot's URDF
and the world's own grasp recipe). A map holds, for each side of the robot (``right``,
``left``) and each way of handling (``lateral``, ``top``, ``place``), a grid of booleans in the
robot's base frame; a point reaches when the trilinear interpolation of its cell's corners is
at least one half, and never outside the grid.

>>> import numpy as np
>>> m = ReachMap("demo", "right", "lateral", (0.0, 0.0, 0.0), (0.1, 0.1, 0.1),
...              np.array([[[1, 1], [1, 1]], [[1, 1], [0, 0]]], dtype=bool))
>>> [m.reaches(p) for p in ((0.02, 0.02, 0.05), (0.09, 0.09, 0.05), (0.5, 0.0, 0.0))]
[True, False, False]
"""

from __future__ import annotations

import functools
import importlib.resources
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from pmk_net.errors import MissingFact

__all__ = ["ReachMap", "load_map", "KINDS"]

KINDS = ("lateral", "top", "place")


@dataclass(frozen=True)
class ReachMap:
    name: str
    side: str
    kind: str
    origin: tuple[float, float, float]
    step: tuple[float, float, float]
    grid: np.ndarray

    def value(self, p: Sequence[float]) -> float | None:
        """The interpolated share of reached corners around ``p`` (None outside the grid)."""
        f = [(float(p[a]) - self.origin[a]) / self.step[a] for a in range(3)]
        n = self.grid.shape
        if any(v < 0 or v > n[a] - 1 for a, v in enumerate(f)):
            return None
        i = [min(int(v), n[a] - 2) if n[a] > 1 else 0 for a, v in enumerate(f)]
        t = [v - i[a] for a, v in enumerate(f)]
        total = 0.0
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    w = ((t[0] if dx else 1 - t[0]) * (t[1] if dy else 1 - t[1]) * (t[2] if dz else 1 - t[2]))
                    idx = tuple(min(i[a] + d, n[a] - 1) for a, d in enumerate((dx, dy, dz)))
                    total += w * float(self.grid[idx])
        return total

    def reaches(self, p: Sequence[float]) -> bool:
        v = self.value(p)
        return v is not None and v >= 0.5


@functools.lru_cache(maxsize=16)
def _read(name: str) -> dict:
    path = Path(name)
    if not path.is_absolute():
        path = Path(str(importlib.resources.files("pmk_net.ontology") / name))
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise MissingFact(f"reachability map {name}", f"a readable .npz beside the ontology ({exc})") from None
    out["about"] = json.loads(str(out["about"]))
    return out


def load_map(name: str, side: str, kind: str) -> ReachMap:
    """One side's map of one kind from the file ``name`` (beside the ontology, or a path)."""
    data = _read(name)
    about = data["about"]
    key = f"{side}/{kind}"
    if key not in data:
        have = ", ".join(sorted(k for k in data if "/" in k))
        raise MissingFact(f"reachability map {name}", f"a grid {key!r} (it has {have})")
    shape = tuple(about["grid"]["shape"])
    grid = np.unpackbits(data[key])[: int(np.prod(shape))].astype(bool).reshape(shape)
    return ReachMap(name, side, kind, tuple(about["grid"]["origin"][side]), tuple(about["grid"]["step"]), grid)
