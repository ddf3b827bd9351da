"""Axis-aligned rectangular placement regions (`docs/domains.md` §2.1, §4.2, §5).

A :class:`Rect` is a closed axis-aligned rectangle; a :class:`RegionSet` is an ordered tuple of
them. The repair MIQP (:mod:`sasgen.repair.miqp`) constrains object *centres* to lie in one of
the allowed rectangles; the surrogate-side regulariser of the collaboration domain uses the
squared distance of a point to the nearest rectangle (`docs/domains.md` §5). The regions of the
two domains are in :mod:`sasgen.domains.workspace`; nothing here knows a domain.
"""

from __future__ import annotations

import dataclasses
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "Rect",
    "RegionSet",
]


@dataclasses.dataclass(frozen=True)
class Rect:
    """Closed axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]``.

    Attributes:
        xmin: Lower x bound.
        xmax: Upper x bound.
        ymin: Lower y bound.
        ymax: Upper y bound.
    """

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    @classmethod
    def from_center(
        cls, *, center: Sequence[float], half: Sequence[float], shrink: float = 0.0
    ) -> Rect:
        """Builds a rectangle from its centre and half sizes, optionally shrunk by ``shrink``."""
        hx, hy = float(half[0]) - shrink, float(half[1]) - shrink
        cx, cy = float(center[0]), float(center[1])
        return cls(xmin=cx - hx, xmax=cx + hx, ymin=cy - hy, ymax=cy + hy)

    @property
    def center(self) -> np.ndarray:
        return np.array([(self.xmin + self.xmax) / 2, (self.ymin + self.ymax) / 2])

    @property
    def half(self) -> np.ndarray:
        return np.array([(self.xmax - self.xmin) / 2, (self.ymax - self.ymin) / 2])

    @property
    def is_empty(self) -> bool:
        return self.xmin > self.xmax or self.ymin > self.ymax

    def as_array(self) -> np.ndarray:
        """``[xmin, xmax, ymin, ymax]``."""
        return np.array([self.xmin, self.xmax, self.ymin, self.ymax])

    def shrink(self, amount: float) -> Rect:
        """The rectangle with every side moved inwards by ``amount`` (may become empty)."""
        return Rect(
            xmin=self.xmin + amount,
            xmax=self.xmax - amount,
            ymin=self.ymin + amount,
            ymax=self.ymax - amount,
        )

    def intersect(self, other: Rect) -> Rect:
        return Rect(
            xmin=max(self.xmin, other.xmin),
            xmax=min(self.xmax, other.xmax),
            ymin=max(self.ymin, other.ymin),
            ymax=min(self.ymax, other.ymax),
        )

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether each point of ``points`` (..., 2) lies in the rectangle (within ``tol``)."""
        p = np.asarray(points, dtype=np.float64)
        return (
            (p[..., 0] >= self.xmin - tol)
            & (p[..., 0] <= self.xmax + tol)
            & (p[..., 1] >= self.ymin - tol)
            & (p[..., 1] <= self.ymax + tol)
        )

    def sq_distance(self, points: np.ndarray) -> np.ndarray:
        """Squared Euclidean distance of each point (..., 2) to the rectangle (0 inside)."""
        p = np.asarray(points, dtype=np.float64)
        vx = np.maximum(0.0, np.maximum(self.xmin - p[..., 0], p[..., 0] - self.xmax))
        vy = np.maximum(0.0, np.maximum(self.ymin - p[..., 1], p[..., 1] - self.ymax))
        return vx * vx + vy * vy


@dataclasses.dataclass(frozen=True)
class RegionSet:
    """An ordered set of allowed rectangular regions.

    Attributes:
        rects: The regions, in index order.
        names: Optional human-readable names (same length as ``rects``).
    """

    rects: tuple[Rect, ...]
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "rects", tuple(self.rects))
        object.__setattr__(self, "names", tuple(self.names))
        if self.names and len(self.names) != len(self.rects):
            raise ValueError("names must match rects")

    @classmethod
    def of(cls, rects: Iterable[Rect], names: Iterable[str] = ()) -> RegionSet:
        return cls(rects=tuple(rects), names=tuple(names))

    def __len__(self) -> int:
        return len(self.rects)

    def __getitem__(self, index: int) -> Rect:
        return self.rects[index]

    def __iter__(self):
        return iter(self.rects)

    def as_array(self) -> np.ndarray:
        """Array (R, 4) of ``[xmin, xmax, ymin, ymax]`` rows."""
        return np.array([r.as_array() for r in self.rects], dtype=np.float64).reshape(-1, 4)

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Membership matrix (..., R): point in region r (within ``tol``)."""
        return np.stack([r.contains(points, tol) for r in self.rects], axis=-1)

    def region_of(self, points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """First region index containing each point (..., 2), or -1 when in none."""
        inside = self.contains(points, tol)
        idx = np.argmax(inside, axis=-1)
        return np.where(inside.any(axis=-1), idx, -1)

    def sq_distance(self, points: np.ndarray) -> np.ndarray:
        """Squared distance (..., R) of each point to each region."""
        return np.stack([r.sq_distance(points) for r in self.rects], axis=-1)
