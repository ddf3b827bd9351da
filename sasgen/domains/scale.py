"""Per-entry scales of θ: the coordinates the CMA-ES based emitters search in.

pyribs' CMA-ES emitters (CMA-MAE, SAS; CMA-MAEGA of DSAS) take one step size ``sigma0`` for all
of θ. When θ's entries have ranges of different sizes (a share of 0-1 next to a distance of
0-60 m), ``domain.theta_scale: range`` makes them search in units of each entry's nominal range
instead: the emitters see ``x = θ / scale`` with ``scale`` each entry's ``upper - lower``
(:class:`~sasgen.domains.base.Parameter`), so ``sigma0`` is a share of every range at once
(`docs/extending.md` §3). ``none`` (the default, and the paper's domains) searches θ itself.

What is stored where. The emitters and their scheduler archive (CMA-MAE's search archive, the
surrogate archive of SAS and DSAS) hold search coordinates ``x``; everything else holds θ in the
domain's units: each solution is mapped to θ once, by :meth:`ThetaScale.to_theta`, before it is
evaluated (the domain, the final archive, the failure records, the surrogate's dataset and its
inputs, hence the explorer and the replay) or written out (``archive/search_archive.parquet``,
:meth:`ThetaScale.frame_to_theta`). A checkpoint holds the emitters' state in ``x``, resumed
under the same config, and the rest in θ.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from sasgen.config.schemas import Choice

__all__ = ["ThetaScale", "ThetaScaleRule"]


class ThetaScaleRule(Choice):
    """``domain.theta_scale``: the coordinates of the CMA-ES based emitters."""

    none = "none"  # θ itself (the paper)
    range = "range"  # each entry in units of its nominal range (upper - lower)


class ThetaScale:
    """The map between θ and the search coordinates ``x = θ / scale`` (one scale per entry).

    Without a scale (:meth:`identity`) every method returns its argument itself, so a search
    in θ runs bit for bit as without this class. With one, :meth:`to_theta` is the one way
    from ``x`` to θ, and ``to_theta(to_search(θ))`` is θ within 1 ulp.

    Args:
        scale: Positive finite scale per θ entry, or None for θ itself.
    """

    def __init__(self, scale: Sequence[float] | np.ndarray | None = None) -> None:
        if scale is None:
            self.scale = None
            return
        scale = np.array(scale, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"every scale must be finite and > 0, got {scale.tolist()}")
        scale.flags.writeable = False
        self.scale = scale

    @classmethod
    def identity(cls) -> ThetaScale:
        return cls(None)

    @classmethod
    def from_rule(cls, rule: Any, lower: np.ndarray, upper: np.ndarray) -> ThetaScale:
        """The scale of ``domain.theta_scale`` for θ's nominal bounds: ``range`` gives each
        entry its ``upper - lower``, and 1 to an entry whose range is 0 (a fixed or unused
        entry stays in its own units).

        Raises:
            ValueError: An unknown rule, or bounds that are not finite with lower <= upper.
        """
        rule = ThetaScaleRule(str(rule))
        if rule is ThetaScaleRule.none:
            return cls.identity()
        span = np.asarray(upper, dtype=np.float64) - np.asarray(lower, dtype=np.float64)
        if not np.all(np.isfinite(span) & (span >= 0)):
            raise ValueError(f"needs finite bounds with lower <= upper, got ranges {span.tolist()}")
        return cls(np.where(span > 0, span, 1.0))

    @property
    def is_identity(self) -> bool:
        return self.scale is None

    def to_search(self, theta: np.ndarray) -> np.ndarray:
        """Search coordinates of θ (``(..., solution_dim)``): a start point ``x0``."""
        return theta if self.scale is None else np.asarray(theta, dtype=np.float64) / self.scale

    def to_theta(self, x: np.ndarray) -> np.ndarray:
        """θ in the domain's units of search coordinates ``x`` (``(..., solution_dim)``)."""
        return x if self.scale is None else np.asarray(x, dtype=np.float64) * self.scale

    def jacobian(self, jacobian: np.ndarray) -> np.ndarray:
        """A Jacobian w.r.t. θ (``(..., solution_dim)``, e.g. ``(B, 1 + M, d)``) as one w.r.t.
        the search coordinates: the chain rule, ``d/dx_j = scale_j d/dθ_j``."""
        return jacobian if self.scale is None else np.asarray(jacobian) * self.scale

    def frame_to_theta(self, frame: Any) -> Any:
        """A pyribs archive's pandas frame (columns ``solution_0``, ...) with its solutions
        mapped to θ by :meth:`to_theta` (the frame itself when there is no scale)."""
        if self.scale is None:
            return frame
        columns = [f"solution_{j}" for j in range(len(self.scale))]
        frame = frame.copy()
        frame[columns] = self.to_theta(frame[columns].to_numpy(dtype=np.float64))
        return frame

    def __repr__(self) -> str:
        return "ThetaScale(None)" if self.scale is None else f"ThetaScale({self.scale.tolist()})"
