"""Scenario repair as a mixed-integer quadratic program solved by SCIP (paper App. C).

Objects are axis-aligned squares (half size ``a``, default ``0.025 + 1e-6``) whose *centres* must
lie in one of their allowed rectangular regions and which must not overlap pairwise; the repaired
configuration minimises the sum of squared displacements (`docs/domains.md` §4.2, App. C eqs. 2-13).

Formulation (one binary family per choice):

* ``z[i, r]`` = object ``i`` placed in allowed region ``r``; ``Σ_r z[i, r] ≥ 1`` (eq. 8) and
  ``z[i, r] = 1`` ⇒ ``xmin_r ≤ x_i ≤ xmax_r``, ``ymin_r ≤ y_i ≤ ymax_r``. In the paper each side
  has its own indicator (eqs. 3-6) tied to ``z`` by eq. 7; since eq. 7 forces all four side
  indicators to 1 when ``z = 1`` and leaves them free otherwise, the side indicators can be
  eliminated without changing the feasible set ("compact" formulation, the default).
  ``formulation="paper"`` keeps them (for cross-checks).
* One disjunction per *unordered* pair ``i < j`` with ``c_lt, c_rt, c_dn, c_up`` (eqs. 9-13); the
  reference encodes each unordered pair twice, which is redundant.
* The objective is linear (SCIP objectives must be, `docs/libraries.md` §5): ``min t`` subject to the
  convex epigraph ``t ≥ Σ_i dx_i² + dy_i²`` with ``x_i − dx_i = x'_i``; only the right-hand sides
  of the latter change between solves, so one model per (object count, allowed mask) is built
  once and re-solved after ``freeTransform``.
* Big-M: every big-M is the smallest valid value given the variable bounds (the reference uses
  1000, which weakens the LP relaxation). Variable bounds: the global bounding rect ``[−1, 1]²``
  shrunk by ``a`` (§4.2), intersected with the bounding box of the object's allowed regions (a
  valid tightening: the centre lies in one of them). Disjuncts that are impossible or always
  satisfied under these bounds are dropped.

SCIP's convex quadratic handling is accurate to its feasibility tolerance (~1e-6 in the cost), so
the combinatorial choice of SCIP's solution (region per object, separating direction per pair) is
*polished*: with it fixed the problem is a Euclidean projection onto a polyhedron, solved exactly
by least-distance programming (Lawson & Hanson, NNLS). The reported cost is the exact sum of
squared displacements of the returned positions.

Speed: SCIP heuristics and separators are switched off and presolving is off (3 objects, 2
regions: median ≈ 5 ms per solve, see ``benchmarks/collab_throughput.py``); the very first solve
in a process pays SCIP's one-time initialisation (~0.4 s). Inputs that are already valid are
returned unchanged at zero cost without calling SCIP.

Limits (`docs/deviations.md` §15): the reference stops SCIP after 2 s of wall time and uses its
incumbent, so a loaded machine returns other goals. Here the work limit is SCIP's node count
(``node_limit``, ``limits/nodes``), which a single-threaded SCIP with fixed parameters and seed
reaches at the same point of the same search on every machine and under any load; the wall-clock
limit (``time_limit_s``) is only a safety net whose hit is a failed repair, never a result.
Nothing else in these settings reads the clock: heuristics (some of which are timed) are off,
presolving is off and with it restarts (``presolving/maxrestarts`` = 0, so ``limits/nodes``
counts the nodes of the one run), and there is no concurrent or multi-threaded solve.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from typing import Any, Literal, Sequence

import numpy as np
from scipy.optimize import nnls

from sasgen.repair.regions import Rect, RegionSet

__all__ = [
    "DEFAULT_HALF_SIZE",
    "DEFAULT_NODE_LIMIT",
    "DEFAULT_SAFETY_TIME_LIMIT_S",
    "GLOBAL_BOUNDS",
    "RepairResult",
    "MIQPRepair",
    "check_configuration",
    "repair_by_enumeration",
]

#: Half size of a goal square in the collaboration MIQP (§4.2).
DEFAULT_HALF_SIZE: float = 0.025 + 1e-6
#: Global bounding rectangle of the MIQP variables (§4.2).
GLOBAL_BOUNDS: Rect = Rect(xmin=-1.0, xmax=1.0, ymin=-1.0, ymax=1.0)
#: Default SCIP node limit per solve (``domain.repair.node_limit``, `docs/deviations.md` §15).
DEFAULT_NODE_LIMIT: int = 10_000
#: Default wall-clock safety limit per solve (``domain.repair.safety_time_limit_s``).
DEFAULT_SAFETY_TIME_LIMIT_S: float = 30.0

# Separating directions of a pair (i, j): i left of j, i right of j, i below j, i above j.
_DIRECTIONS = ("lt", "rt", "dn", "up")
_TOL = 1e-9  # feasibility tolerance of the checks on returned configurations


@dataclasses.dataclass
class RepairResult:
    """Outcome of one repair.

    Attributes:
        ok: True when ``positions`` is a valid configuration.
        positions: Repaired centres (n, 2) (a copy of the input when not ok).
        cost: Σ_i ‖p_i − p'_i‖² of the returned positions (NaN when not ok).
        regions: Index of the region each object ended in (n,) (-1 when not ok).
        status: ``"valid_input"`` (no solve needed), or SCIP's status (``"optimal"``,
            ``"nodelimit"``, ``"timelimit"``, ``"infeasible"``, ...), or ``"error"`` /
            ``"invalid_input"``.
        solve_time_s: Wall-clock time of the repair (model update, solve, polish).
        reason: Why the repair failed ("" when ok).
        time_limit_hit: SCIP stopped at the wall-clock safety limit; always a failure (``ok``
            False), since where a wall-clock limit stops the search depends on the machine's
            load (`docs/deviations.md` §15).
        node_limit_hit: SCIP stopped at the node limit with a feasible, possibly suboptimal
            solution (``ok`` True, ``status == "nodelimit"``); deterministic.
        solver_objective: SCIP's objective value (NaN when SCIP was not called or found none).
        polished: Positions come from the exact projection for SCIP's combinatorial choice.
        nodes: SCIP's branch-and-bound nodes of the solve (``getNTotalNodes``, equal to
            ``getNNodes`` without restarts; 0 without a solve).
        lp_iterations: SCIP's LP iterations of the solve (0 without a solve).
        solver_time_s: SCIP's own solving time (``getSolvingTime``; 0 without a solve).
    """

    ok: bool
    positions: np.ndarray
    cost: float
    regions: np.ndarray
    status: str
    solve_time_s: float
    reason: str = ""
    time_limit_hit: bool = False
    node_limit_hit: bool = False
    solver_objective: float = math.nan
    polished: bool = False
    nodes: int = 0
    lp_iterations: int = 0
    solver_time_s: float = 0.0

    def as_info(self, prefix: str = "repair_") -> dict[str, Any]:
        """Scalars for logging / ``ScenarioResult.info``."""
        return {
            f"{prefix}ok": self.ok,
            f"{prefix}status": self.status,
            f"{prefix}time_s": self.solve_time_s,
            f"{prefix}cost": self.cost,
            f"{prefix}time_limit_hit": self.time_limit_hit,
            f"{prefix}node_limit_hit": self.node_limit_hit,
            f"{prefix}nodes": self.nodes,
            f"{prefix}reason": self.reason,
        }


# --------------------------------------------------------------------------------- helpers


def _as_half_sizes(half_size: float | Sequence[float] | np.ndarray, n: int) -> np.ndarray:
    hs = np.asarray(half_size, dtype=np.float64)
    if hs.ndim == 0:
        return np.full(n, float(hs))
    if hs.shape != (n,):
        raise ValueError(f"half sizes must be a scalar or have shape ({n},), got {hs.shape}")
    return hs.copy()


def _as_mask(allowed: np.ndarray | None, n: int, n_regions: int) -> np.ndarray:
    if allowed is None:
        return np.ones((n, n_regions), dtype=bool)
    mask = np.asarray(allowed, dtype=bool)
    if mask.ndim == 1:  # one mask shared by all objects
        mask = np.broadcast_to(mask, (n, n_regions))
    if mask.shape != (n, n_regions):
        raise ValueError(f"allowed mask must have shape ({n}, {n_regions}), got {mask.shape}")
    return np.array(mask, dtype=bool)


def _object_bounds(
    regions: RegionSet, mask: np.ndarray, half: np.ndarray, bounds: Rect
) -> list[Rect]:
    """Variable box of each object: shrunk global rect ∩ hull of its allowed regions."""
    out = []
    for i in range(len(half)):
        allowed = [regions[r] for r in range(len(regions)) if mask[i, r]]
        box = bounds.shrink(float(half[i]))
        if allowed:
            hull = Rect(
                xmin=min(r.xmin for r in allowed),
                xmax=max(r.xmax for r in allowed),
                ymin=min(r.ymin for r in allowed),
                ymax=max(r.ymax for r in allowed),
            )
            box = box.intersect(hull)
        out.append(box)
    return out


def check_configuration(
    positions: np.ndarray,
    *,
    regions: RegionSet,
    half_size: float | Sequence[float] | np.ndarray = DEFAULT_HALF_SIZE,
    bounds: Rect = GLOBAL_BOUNDS,
    allowed: np.ndarray | None = None,
    tol: float = _TOL,
) -> tuple[bool, str]:
    """Checks the MIQP constraints on a configuration.

    Args:
        positions: Object centres (n, 2).
        regions: Allowed regions.
        half_size: Half side of each square (scalar or (n,)).
        bounds: Global bounding rectangle (centres within it shrunk by the half size).
        allowed: Per-object allowed-region mask (n, R) (default: all allowed).
        tol: Tolerance of every inequality.

    Returns:
        ``(valid, reason)``; ``reason`` names the first violated constraint.
    """
    p = np.asarray(positions, dtype=np.float64)
    n = len(p)
    half = _as_half_sizes(half_size, n)
    mask = _as_mask(allowed, n, len(regions))
    for i in range(n):
        if not bounds.shrink(float(half[i])).contains(p[i], tol):
            return False, f"object {i} outside the global bounds"
        inside = regions.contains(p[i], tol) & mask[i] if len(regions) else np.zeros(0, bool)
        if not np.any(inside):
            return False, f"object {i} not in any allowed region"
    for i, j in itertools.combinations(range(n), 2):
        cheb = np.max(np.abs(p[i] - p[j]))
        if cheb < half[i] + half[j] - tol:
            return False, f"objects {i} and {j} overlap"
    return True, ""


def _ldp_project(p: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """Exact ``argmin ‖v − p‖²`` s.t. ``G v ≤ h`` (least-distance programming via NNLS).

    Lawson & Hanson (1974), ch. 23: with ``y = v − p`` the constraints read ``E y ≥ f`` with
    ``E = −G``, ``f = G p − h``; solve ``min_{u ≥ 0} ‖[Eᵀ; fᵀ] u − e_{n+1}‖`` and recover
    ``y = −r_{1..n} / r_{n+1}`` from the residual ``r``. Returns None when infeasible.
    """
    if len(h) == 0:
        return p.copy()
    E = -G
    f = G @ p - h
    if np.all(f <= 0.0):  # p itself is feasible
        return p.copy()
    A = np.vstack([E.T, f[None, :]])
    b = np.zeros(A.shape[0])
    b[-1] = 1.0
    u, _ = nnls(A, b, maxiter=50 * A.shape[1])
    r = A @ u - b
    if abs(r[-1]) < 1e-14:
        return None
    return p - r[:-1] / r[-1]


def _assignment_constraints(
    n: int,
    region_of: Sequence[int],
    directions: dict[tuple[int, int], str],
    regions: RegionSet,
    half: np.ndarray,
    boxes: Sequence[Rect],
) -> tuple[np.ndarray, np.ndarray]:
    """Linear constraints ``G v ≤ h`` (v = [x_0, y_0, x_1, y_1, ...]) of one assignment."""
    rows, rhs = [], []

    def add(coefs: dict[int, float], bound: float) -> None:
        row = np.zeros(2 * n)
        for k, c in coefs.items():
            row[k] = c
        rows.append(row)
        rhs.append(bound)

    for i in range(n):
        rect = regions[region_of[i]].intersect(boxes[i])
        add({2 * i: -1.0}, -rect.xmin)
        add({2 * i: 1.0}, rect.xmax)
        add({2 * i + 1: -1.0}, -rect.ymin)
        add({2 * i + 1: 1.0}, rect.ymax)
    for (i, j), d in directions.items():
        s = half[i] + half[j]
        if d == "lt":  # x_i + a_i ≤ x_j − a_j
            add({2 * i: 1.0, 2 * j: -1.0}, -s)
        elif d == "rt":  # x_j + a_j ≤ x_i − a_i
            add({2 * j: 1.0, 2 * i: -1.0}, -s)
        elif d == "dn":  # y_i + a_i ≤ y_j − a_j
            add({2 * i + 1: 1.0, 2 * j + 1: -1.0}, -s)
        else:  # "up": y_j + a_j ≤ y_i − a_i
            add({2 * j + 1: 1.0, 2 * i + 1: -1.0}, -s)
    return np.array(rows).reshape(-1, 2 * n), np.array(rhs)


def _slack(p: np.ndarray, i: int, j: int, d: str, s: float) -> float:
    if d == "lt":
        return p[j, 0] - p[i, 0] - s
    if d == "rt":
        return p[i, 0] - p[j, 0] - s
    if d == "dn":
        return p[j, 1] - p[i, 1] - s
    return p[i, 1] - p[j, 1] - s


def repair_by_enumeration(
    points: np.ndarray,
    *,
    regions: RegionSet,
    half_size: float | Sequence[float] | np.ndarray = DEFAULT_HALF_SIZE,
    bounds: Rect = GLOBAL_BOUNDS,
    allowed: np.ndarray | None = None,
) -> tuple[np.ndarray | None, float]:
    """Reference solver: exact optimum by enumerating all assignments (§4.2 last bullet).

    Enumerates a region per object and a separating direction per unordered pair
    (``R^n · 4^(n(n−1)/2)`` convex projections; 512 for the collaboration case) — exponential,
    meant for cross-checking :class:`MIQPRepair` on small instances.

    Returns:
        ``(positions, cost)``; ``(None, inf)`` when infeasible.
    """
    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    half = _as_half_sizes(half_size, n)
    mask = _as_mask(allowed, n, len(regions))
    boxes = _object_bounds(regions, mask, half, bounds)
    pairs = list(itertools.combinations(range(n), 2))
    best, best_cost = None, math.inf
    region_choices = [[r for r in range(len(regions)) if mask[i, r]] for i in range(n)]
    for regs in itertools.product(*region_choices):
        for dirs in itertools.product(_DIRECTIONS, repeat=len(pairs)):
            G, h = _assignment_constraints(n, regs, dict(zip(pairs, dirs)), regions, half, boxes)
            v = _ldp_project(p.reshape(-1), G, h)
            if v is None or np.any(G @ v - h > _TOL):
                continue
            cost = float(np.sum((v - p.reshape(-1)) ** 2))
            if cost < best_cost - 1e-15:
                best, best_cost = v.reshape(n, 2), cost
    return best, best_cost


# --------------------------------------------------------------------------------- SCIP model


@dataclasses.dataclass
class _Model:
    """A built SCIP model for one (n, mask, half sizes) key, re-solved with new targets."""

    scip: Any
    x: list
    y: list
    eq_x: list
    eq_y: list
    z: dict  # (i, r) -> var
    c: dict  # (i, j) -> {direction: var}
    boxes: list
    trivially_separated: list  # pairs whose disjunction always holds


class MIQPRepair:
    """MIQP scenario repair with SCIP (App. C, `docs/domains.md` §4.2).

    Not thread-safe; one instance per process/worker. Picklable (SCIP models are rebuilt
    lazily after unpickling).

    Args:
        regions: Allowed rectangular regions (e.g. the domains' goal regions,
            :func:`~sasgen.domains.workspace.placement_regions`).
        half_size: Half side of every object square (scalar or one per object).
        bounds: Global bounding rectangle of the centres (shrunk by the half size).
        time_limit_s: Wall-clock safety limit per solve (SCIP ``limits/time``). Hitting it is a
            failed repair (``time_limit_hit=True``, ``ok=False``), never a result: where a
            wall-clock limit stops the search depends on the machine's load. Meant to be far
            above what ``node_limit`` allows (`docs/deviations.md` §15).
        node_limit: Deterministic work limit per solve (SCIP ``limits/nodes``; ``None``: none).
            At the limit the best feasible solution is returned (``status="nodelimit"``,
            ``node_limit_hit=True``); without one the repair fails. The same input gives the
            same result whatever the load.
        seed: SCIP ``randomization/randomseedshift`` (determinism).
        formulation: ``"compact"`` (default) or ``"paper"`` (keeps the side indicators of eqs.
            3-7); both have the same optimum.
        skip_valid: Return already-valid inputs unchanged (cost 0) without calling SCIP.
        reuse_models: Cache one SCIP model per (n, allowed mask, half sizes) and re-solve it.
    """

    def __init__(
        self,
        *,
        regions: RegionSet,
        half_size: float | Sequence[float] = DEFAULT_HALF_SIZE,
        bounds: Rect = GLOBAL_BOUNDS,
        time_limit_s: float = DEFAULT_SAFETY_TIME_LIMIT_S,
        node_limit: int | None = DEFAULT_NODE_LIMIT,
        seed: int = 0,
        formulation: Literal["compact", "paper"] = "compact",
        skip_valid: bool = True,
        reuse_models: bool = True,
    ) -> None:
        if formulation not in ("compact", "paper"):
            raise ValueError(f"unknown formulation {formulation!r}")
        self.regions = regions
        self.half_size = half_size
        self.bounds = bounds
        self.time_limit_s = float(time_limit_s)
        if not self.time_limit_s > 0:
            raise ValueError(f"time_limit_s must be > 0, got {time_limit_s}")
        if node_limit is not None:
            if (
                isinstance(node_limit, bool)
                or not isinstance(node_limit, (int, np.integer))
                or node_limit < 1
            ):
                raise ValueError(
                    f"node_limit must be a positive integer or None, got {node_limit!r}"
                )
            node_limit = int(node_limit)
        self.node_limit = node_limit
        self.seed = int(seed)
        self.formulation = formulation
        self.skip_valid = skip_valid
        self.reuse_models = reuse_models
        self._cache: dict[tuple, _Model] = {}

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_cache"] = {}
        return state

    # ------------------------------------------------------------------ public API

    def repair(
        self,
        points: np.ndarray,
        *,
        allowed: np.ndarray | None = None,
        time_limit_s: float | None = None,
        node_limit: int | None = None,
    ) -> RepairResult:
        """Repairs one configuration; never raises for infeasible or failed solves.

        Args:
            points: Raw object centres (n, 2).
            allowed: Allowed-region mask (n, R) or (R,) (default: every region allowed).
            time_limit_s: Overrides the instance's safety time limit for this solve.
            node_limit: Overrides the instance's node limit for this solve.

        Returns:
            A :class:`RepairResult`.
        """
        start = time.perf_counter()
        p = np.array(points, dtype=np.float64).reshape(-1, 2)
        n = len(p)

        stats = (0, 0, 0.0)  # SCIP's nodes, LP iterations, solving time

        def fail(status: str, reason: str, objective: float = math.nan) -> RepairResult:
            return RepairResult(
                ok=False,
                positions=p.copy(),
                cost=math.nan,
                regions=np.full(n, -1, dtype=np.int64),
                status=status,
                solve_time_s=time.perf_counter() - start,
                reason=reason,
                time_limit_hit=status == "timelimit",
                solver_objective=objective,
                nodes=stats[0],
                lp_iterations=stats[1],
                solver_time_s=stats[2],
            )

        if not np.all(np.isfinite(p)):
            return fail("invalid_input", "non-finite input positions")
        try:
            half = _as_half_sizes(self.half_size, n)
            mask = _as_mask(allowed, n, len(self.regions))
        except ValueError as exc:
            return fail("invalid_input", str(exc))
        for i in range(n):
            if not mask[i].any():
                return fail("infeasible", f"object {i} has no allowed region")
        boxes = _object_bounds(self.regions, mask, half, self.bounds)
        for i in range(n):
            usable = [
                r
                for r in range(len(self.regions))
                if mask[i, r] and not self.regions[r].intersect(boxes[i]).is_empty
            ]
            if not usable:
                return fail("infeasible", f"no allowed region of object {i} fits the bounds")
        if n == 0:
            return RepairResult(True, p, 0.0, np.zeros(0, np.int64), "valid_input", 0.0)

        if self.skip_valid:
            valid, _ = check_configuration(
                p, regions=self.regions, half_size=half, bounds=self.bounds, allowed=mask, tol=0.0
            )
            if valid:
                return RepairResult(
                    ok=True,
                    positions=p.copy(),
                    cost=0.0,
                    regions=self._regions_of(p, mask),
                    status="valid_input",
                    solve_time_s=time.perf_counter() - start,
                )

        t_lim = self.time_limit_s if time_limit_s is None else float(time_limit_s)
        n_lim = self.node_limit if node_limit is None else int(node_limit)
        try:
            model = self._model(n, mask, half, boxes)
            status, sol_p, assignment, objective, stats = self._solve(model, p, t_lim, n_lim)
        except Exception as exc:  # noqa: BLE001 - a solver crash is a failed repair
            self._cache.clear()
            return fail("error", f"SCIP error: {type(exc).__name__}: {exc}")
        if status == "timelimit":
            # Even with an incumbent: where the clock stopped the search depends on the load.
            return fail(
                status,
                f"safety time limit of {t_lim:g} s hit after {stats[0]} nodes "
                f"(node limit {n_lim}); the result would depend on the machine's load",
                objective,
            )
        if sol_p is None:
            if status == "infeasible":
                return fail(status, "MIQP infeasible: no valid placement of the objects")
            if status == "nodelimit":
                return fail(status, f"no feasible solution within the node limit {n_lim}")
            return fail(status, f"SCIP found no solution (status {status})", objective)

        positions, polished = self._polish(p, sol_p, assignment, model, half)
        valid, why = check_configuration(
            positions,
            regions=self.regions,
            half_size=half,
            bounds=self.bounds,
            allowed=mask,
            tol=1e-6,
        )
        if not valid:
            return fail(status, f"solver returned an invalid configuration: {why}", objective)
        return RepairResult(
            ok=True,
            positions=positions,
            cost=float(np.sum((positions - p) ** 2)),
            regions=self._regions_of(positions, mask),
            status=status,
            solve_time_s=time.perf_counter() - start,
            node_limit_hit=status == "nodelimit",
            solver_objective=objective,
            polished=polished,
            nodes=stats[0],
            lp_iterations=stats[1],
            solver_time_s=stats[2],
        )

    # ------------------------------------------------------------------ internals

    def _regions_of(self, p: np.ndarray, mask: np.ndarray) -> np.ndarray:
        inside = self.regions.contains(p, 1e-6) & mask
        return np.where(inside.any(axis=1), np.argmax(inside, axis=1), -1).astype(np.int64)

    def _model(self, n: int, mask: np.ndarray, half: np.ndarray, boxes: list[Rect]) -> _Model:
        key = (n, mask.tobytes(), half.tobytes(), self.formulation)
        model = self._cache.get(key) if self.reuse_models else None
        if model is None:
            model = self._build(n, mask, half, boxes)
            if self.reuse_models:
                self._cache[key] = model
        return model

    def _build(self, n: int, mask: np.ndarray, half: np.ndarray, boxes: list[Rect]) -> _Model:
        from pyscipopt import SCIP_PARAMSETTING, Model, quicksum

        m = Model("repair")
        m.hideOutput()
        m.setParam("randomization/randomseedshift", self.seed)
        m.setParam("parallel/maxnthreads", 1)
        m.setParam("lp/threads", 1)
        # Do not seed a re-solve with the solutions of earlier solves: with symmetric optima
        # that would make the tie-break depend on the history of this cached model.
        m.setParam("misc/transorigsols", False)
        m.setParam("limits/maxorigsol", 0)
        m.setPresolve(SCIP_PARAMSETTING.OFF)
        m.setHeuristics(SCIP_PARAMSETTING.OFF)
        m.setSeparating(SCIP_PARAMSETTING.OFF)
        # No restarts (presolving off already sets 0): the node limit counts one search tree.
        m.setParam("presolving/maxrestarts", 0)

        x = [m.addVar(f"x{i}", lb=boxes[i].xmin, ub=boxes[i].xmax) for i in range(n)]
        y = [m.addVar(f"y{i}", lb=boxes[i].ymin, ub=boxes[i].ymax) for i in range(n)]
        dx = [m.addVar(f"dx{i}", lb=None) for i in range(n)]
        dy = [m.addVar(f"dy{i}", lb=None) for i in range(n)]
        eq_x = [m.addCons(x[i] - dx[i] == 0.0, name=f"ex{i}") for i in range(n)]
        eq_y = [m.addCons(y[i] - dy[i] == 0.0, name=f"ey{i}") for i in range(n)]

        z: dict[tuple[int, int], Any] = {}
        for i in range(n):
            b = boxes[i]
            for r, rect in enumerate(self.regions):
                if not mask[i, r] or rect.intersect(b).is_empty:
                    continue
                zi = m.addVar(f"z{i}_{r}", vtype="B")
                z[i, r] = zi
                # Smallest valid big-M of each side: distance from the variable bound to the
                # region side (side constraints that the bounds already imply are skipped).
                sides = (
                    (x[i], rect.xmin - b.xmin, ">=", rect.xmin),
                    (x[i], b.xmax - rect.xmax, "<=", rect.xmax),
                    (y[i], rect.ymin - b.ymin, ">=", rect.ymin),
                    (y[i], b.ymax - rect.ymax, "<=", rect.ymax),
                )
                if self.formulation == "paper":  # eqs. 3-7 with side indicators
                    ind = []
                    for k, (var, big_m, sense, val) in enumerate(sides):
                        s = m.addVar(f"s{i}_{r}_{k}", vtype="B")
                        ind.append(s)
                        big_m = max(big_m, 0.0)
                        if sense == ">=":
                            m.addCons(var >= val - big_m * (1 - s))
                        else:
                            m.addCons(var <= val + big_m * (1 - s))
                    m.addCons(quicksum(ind) >= 4 * zi)
                else:
                    for var, big_m, sense, val in sides:
                        if big_m <= 0.0:
                            continue
                        if sense == ">=":
                            m.addCons(var >= val - big_m * (1 - zi))
                        else:
                            m.addCons(var <= val + big_m * (1 - zi))
            m.addCons(quicksum(z[i, r] for r in range(len(self.regions)) if (i, r) in z) >= 1)

        c: dict[tuple[int, int], dict[str, Any]] = {}
        trivial = []
        for i, j in itertools.combinations(range(n), 2):
            s = float(half[i] + half[j])
            bi, bj = boxes[i], boxes[j]
            # (lhs variable expression, big-M = max of lhs over the boxes + s, min of lhs + s)
            cand = {
                "lt": (x[i] - x[j], bi.xmax - bj.xmin + s, bi.xmin - bj.xmax + s),
                "rt": (x[j] - x[i], bj.xmax - bi.xmin + s, bj.xmin - bi.xmax + s),
                "dn": (y[i] - y[j], bi.ymax - bj.ymin + s, bi.ymin - bj.ymax + s),
                "up": (y[j] - y[i], bj.ymax - bi.ymin + s, bj.ymin - bi.ymax + s),
            }
            if any(big_m <= 0.0 for _, big_m, _ in cand.values()):
                trivial.append((i, j))  # always separated under the bounds
                continue
            vars_ij = {}
            for d, (expr, big_m, min_lhs) in cand.items():
                if min_lhs > 0.0:
                    continue  # this direction is impossible under the bounds
                cv = m.addVar(f"c{i}_{j}_{d}", vtype="B")
                vars_ij[d] = cv
                m.addCons(expr + s <= big_m * (1 - cv))
            c[i, j] = vars_ij
            m.addCons(quicksum(vars_ij.values()) >= 1)

        t = m.addVar("t", lb=0.0)
        m.addCons(t >= quicksum(dx[i] * dx[i] + dy[i] * dy[i] for i in range(n)))
        m.setObjective(t, "minimize")
        return _Model(m, x, y, eq_x, eq_y, z, c, boxes, trivial)

    def _solve(
        self, model: _Model, p: np.ndarray, time_limit_s: float, node_limit: int | None
    ) -> tuple[str, np.ndarray | None, tuple | None, float, tuple[int, int, float]]:
        m = model.scip
        m.freeTransform()
        m.setParam("limits/time", min(max(float(time_limit_s), 0.0), 1e20))  # SCIP max
        m.setParam("limits/nodes", -1 if node_limit is None else int(node_limit))
        for i in range(len(p)):
            m.chgLhs(model.eq_x[i], float(p[i, 0]))
            m.chgRhs(model.eq_x[i], float(p[i, 0]))
            m.chgLhs(model.eq_y[i], float(p[i, 1]))
            m.chgRhs(model.eq_y[i], float(p[i, 1]))
        m.optimize()
        status = m.getStatus()
        stats = (int(m.getNTotalNodes()), int(m.getNLPIterations()), float(m.getSolvingTime()))
        if m.getNSols() == 0:
            return status, None, None, math.nan, stats
        sol = m.getBestSol()
        objective = float(m.getSolObjVal(sol))
        pos = np.array(
            [[m.getSolVal(sol, model.x[i]), m.getSolVal(sol, model.y[i])] for i in range(len(p))]
        )
        zval = {k: m.getSolVal(sol, v) for k, v in model.z.items()}
        cval = {k: {d: m.getSolVal(sol, v) for d, v in ds.items()} for k, ds in model.c.items()}
        return status, pos, (zval, cval), objective, stats

    def _polish(
        self,
        p: np.ndarray,
        sol_p: np.ndarray,
        assignment: tuple,
        model: _Model,
        half: np.ndarray,
    ) -> tuple[np.ndarray, bool]:
        """Exact projection for SCIP's combinatorial choice (falls back to SCIP's point)."""
        n = len(p)
        zval, cval = assignment
        region_of = []
        for i in range(n):
            cands = [r for (k, r) in zval if k == i]
            chosen = [r for r in cands if zval[i, r] > 0.5] or cands
            dist = [float(self.regions[r].sq_distance(sol_p[i])) for r in chosen]
            region_of.append(chosen[int(np.argmin(dist))])
        directions: dict[tuple[int, int], str] = {}
        for i, j in itertools.combinations(range(n), 2):
            if (i, j) in model.trivially_separated:
                continue
            vals = cval[i, j]
            chosen = [d for d, v in vals.items() if v > 0.5] or list(vals)
            s = float(half[i] + half[j])
            directions[i, j] = max(chosen, key=lambda d: _slack(sol_p, i, j, d, s))
        G, h = _assignment_constraints(n, region_of, directions, self.regions, half, model.boxes)
        v = _ldp_project(p.reshape(-1), G, h)
        if v is None or np.any(G @ v - h > _TOL):
            return sol_p, False
        v = v.reshape(n, 2)
        if np.sum((v - p) ** 2) > np.sum((sol_p - p) ** 2) + 1e-7:
            return sol_p, False
        return v, True
