"""Soft-MDP model of the collaboration human (`docs/domains.md` §4.4, paper App. E.2.2).

The human hand moves on a grid over the table; for every goal a softmax ("log-mean-exp") value
iteration gives Q-values, and each tick the human steers to the centre of the next cell chosen by
the argmax (deterministic, main experiments) or sampled from ``softmax(T·Q)`` (human-policy-search
variant, §4.11).

Reference behaviours kept on purpose (`docs/domains.md` §6):

* Grid dims are computed as ``floor((hi − lo) / cell)`` in floating point: ``[37, 42]`` rather
  than 38 × 43 (surprise 3).
* Two coordinate maps that are not inverse to each other: :meth:`HumanMDP.real_to_grid` uses the
  effective cell width ``(hi − lo) / dims`` (0.05135 × 0.05119 m), :meth:`HumanMDP.center_of_cell`
  the nominal 0.05 m (surprise 3).
* The obstacle "radius" is in metres (surprise 4).
* Two goals in one cell (surprise 16; the MIQP keeps goals 0.05 m apart, the cells are 0.0513 m
  wide). The reference writes the goal cells in goal index order, so the later write wins and one
  grid has no goal cell: its value iteration cannot converge and the scenario is an error. By
  default (``shared_goal_cell="own_goal"``, a named fix: `docs/deviations.md` §14) each goal's
  own cell is its grid's goal cell whatever the other goals mark, so every repaired scenario
  simulates; this changes nothing for scenarios whose goals lie in different cells.
  ``shared_goal_cell="error"`` keeps the reference's outcome, detected up front and raised as
  the same :class:`~sasgen.domains.base.ScenarioError` (see :meth:`HumanMDP._solve`).
* The stochastic policy samples a new action on every call (40 × per second, jittery motion), and
  ``c + Δ_a`` is not bounds-checked. The reference used the unseeded global NumPy RNG; here the
  caller passes a :class:`numpy.random.Generator` (seeded per evaluation).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from sasgen.domains.base import ScenarioError

__all__ = [
    "ACTIONS",
    "DIAGONAL",
    "EMPTY",
    "OBSTACLE",
    "GOAL",
    "HUMAN",
    "MDPParams",
    "HumanMDP",
    "SHARED_GOAL_CELL_RULES",
]

#: What a goal grid's cell is when two goals share it (surprise 16): ``own_goal`` (the grid's
#: goal, the fix) or ``error`` (the reference: the later write wins, the scenario errors).
SHARED_GOAL_CELL_RULES: tuple[str, ...] = ("own_goal", "error")

#: The 8 moves in the reference's index order (§4.4).
ACTIONS: np.ndarray = np.array(
    [(-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1)], dtype=np.int64
)
#: Whether each move is diagonal (T, F, T, F, T, F, T, F).
DIAGONAL: np.ndarray = np.array([True, False] * 4)
_ACTIONS_LIST: list[tuple[int, int]] = [tuple(int(v) for v in a) for a in ACTIONS]

# Cell types.
EMPTY, OBSTACLE, GOAL, HUMAN = 0, 1, 2, 3


@dataclasses.dataclass(frozen=True)
class MDPParams:
    """MDP constants (CSG / ServerScenarioConfig defaults, `docs/domains.md` §4.3, §4.4).

    Attributes:
        grid_lo: Lower corner of the grid (x, y).
        grid_hi: Upper corner of the grid (x, y).
        cell_size: Nominal cell size (x, y).
        discount: γ.
        reward_goal: Fixed value of the goal cell.
        reward_move: Cardinal move reward (×√2 for diagonal moves).
        reward_stay: Reward of an out-of-grid move from a free cell (the agent stays).
        reward_obstacle: Reward of entering (or staying in) an obstacle cell.
        vi_max_iters: Value-iteration iteration limit.
        vi_mean_delta: Convergence threshold on the mean |ΔV| over non-goal cells.
        obstacle_discs: ``(x, y, radius)`` discs (metres): the robot base.
        inaccessible_corner: ``(x, y)``: cells with centre x ≤ x₀ and y ≤ y₀ are obstacles (the
            robot quadrant); None disables it.
        human_start: Human start (x, y); its cell is marked HUMAN (free).
    """

    grid_lo: tuple[float, float] = (0.1, -0.15)
    grid_hi: tuple[float, float] = (2.0, 2.0)
    cell_size: tuple[float, float] = (0.05, 0.05)
    discount: float = 0.9999
    reward_goal: float = 1.0
    reward_move: float = -0.01
    reward_stay: float = -0.01
    reward_obstacle: float = -1.0
    vi_max_iters: int = 5000
    vi_mean_delta: float = 1e-3
    obstacle_discs: tuple[tuple[float, float, float], ...] = ((0.409, 0.338, 0.05),)
    inaccessible_corner: tuple[float, float] | None = (0.409, 0.338)
    human_start: tuple[float, float] = (0.91, 0.05)


class _Grid:
    """Goal-independent grid data: dims, cell centres, static obstacles, transitions."""

    def __init__(self, params: MDPParams) -> None:
        self.lo = np.asarray(params.grid_lo, dtype=np.float64)
        self.hi = np.asarray(params.grid_hi, dtype=np.float64)
        self.cell = np.asarray(params.cell_size, dtype=np.float64)
        # Float floor: 1.9/0.05 and 2.15/0.05 evaluate to 37.999..., 42.999... → [37, 42].
        self.dims = np.floor((self.hi - self.lo) / self.cell).astype(np.int64)
        nx, ny = (int(d) for d in self.dims)
        self.n_states = nx * ny
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        self.cells = np.stack([ix.ravel(), iy.ravel()], axis=1)  # (N, 2), flat = ix * ny + iy
        centres = (self.cells + 0.5) * self.cell + self.lo
        static = np.zeros(self.n_states, dtype=bool)
        for ox, oy, radius in params.obstacle_discs:
            static |= np.hypot(centres[:, 0] - ox, centres[:, 1] - oy) <= radius
        if params.inaccessible_corner is not None:
            cx, cy = params.inaccessible_corner
            static |= (centres[:, 0] <= cx) & (centres[:, 1] <= cy)
        self.static_obstacle = static
        dest = self.cells[:, None, :] + ACTIONS[None, :, :]  # (N, 8, 2)
        self.out_of_grid = np.any((dest < 0) | (dest >= self.dims), axis=2)  # (N, 8)
        flat_dest = dest[..., 0] * ny + dest[..., 1]
        self.next_state = np.where(self.out_of_grid, np.arange(self.n_states)[:, None], flat_dest)
        self.move_reward = np.where(
            DIAGONAL, params.reward_move * math.sqrt(2.0), params.reward_move
        )[None, :].repeat(self.n_states, axis=0)


_GRID_CACHE: dict[MDPParams, _Grid] = {}


def _grid(params: MDPParams) -> _Grid:
    grid = _GRID_CACHE.get(params)
    if grid is None:
        grid = _GRID_CACHE[params] = _Grid(params)
    return grid


class HumanMDP:
    """Per-goal soft value iteration and the grid policy of the simulated human (§4.4).

    Args:
        goals: Goal positions (G, ≥2); only x, y are used.
        inverse_temperature: Softmax inverse temperature T (1000 in the main experiments; the
            paper's "temperature 0.001"); ``10**θ[9]`` in the human-search variant.
        params: Grid / reward / VI constants.
        shared_goal_cell: Two goals in one cell: ``"own_goal"`` (each grid keeps its own goal
            cell, the default) or ``"error"`` (the reference: a grid without a goal cell).

    Raises:
        ScenarioError: a goal outside the grid, two goals in one cell under
            ``shared_goal_cell="error"`` (a grid without a goal cell), or value iteration not
            converged after ``vi_max_iters`` iterations.

    Attributes:
        dims: Grid dims ``[37, 42]``.
        cell_types: Cell types per goal grid (G, nx, ny) (EMPTY, OBSTACLE, GOAL, HUMAN).
        goal_cells: Grid cell of each goal (G, 2).
        values: Converged soft values V (G, nx, ny).
        q_values: Q-values of the last iteration (G, nx, ny, 8).
        best_action: ``argmax_a Q`` (first max) (G, nx, ny).
        iterations: VI iterations per goal (G,).
    """

    def __init__(
        self,
        *,
        goals: np.ndarray,
        inverse_temperature: float = 1000.0,
        params: MDPParams = MDPParams(),
        shared_goal_cell: str = "own_goal",
    ) -> None:
        if shared_goal_cell not in SHARED_GOAL_CELL_RULES:
            raise ValueError(
                f"shared_goal_cell must be one of {', '.join(SHARED_GOAL_CELL_RULES)}, "
                f"got {shared_goal_cell!r}"
            )
        self.shared_goal_cell = shared_goal_cell
        self.params = params
        self._grid = _grid(params)
        self.inverse_temperature = float(inverse_temperature)
        self.goals = np.asarray(goals, dtype=np.float64)[:, :2].copy()
        self.dims = self._grid.dims.copy()
        self.goal_cells = np.array([self.real_to_grid(g) for g in self.goals], dtype=np.int64)
        self.cell_types = self._cell_types()
        self._solve()
        # Cumulative action probabilities for the stochastic mode (softmax(T·Q) per state).
        self._cum_probs: np.ndarray | None = None
        # Plain Python copies for the per-tick policy query.
        g = self._grid
        self._fast = (
            float(g.dims[0]),
            float(g.dims[1]),
            float(g.lo[0]),
            float(g.lo[1]),
            float(g.hi[0] - g.lo[0]),
            float(g.hi[1] - g.lo[1]),
            float(g.cell[0]),
            float(g.cell[1]),
        )
        self._goal_cells_list = [tuple(int(v) for v in c) for c in self.goal_cells]
        self._goals_list = [(float(x), float(y)) for x, y in self.goals]
        self._best_list = self.best_action.tolist()

    # ------------------------------------------------------------------ coordinate maps

    def real_to_grid(self, p: Sequence[float] | np.ndarray) -> tuple[int, int]:
        """``int((dims·(p − lo) + 1e-6) / (hi − lo))`` per axis (§4.4; truncation like ``int``).

        E.g. ``real_to_grid((0.91, 0.05)) == (15, 3)``.
        """
        g = self._grid
        return (
            int((g.dims[0] * (float(p[0]) - g.lo[0]) + 1e-6) / (g.hi[0] - g.lo[0])),
            int((g.dims[1] * (float(p[1]) - g.lo[1]) + 1e-6) / (g.hi[1] - g.lo[1])),
        )

    def center_of_cell(self, c: Sequence[int] | np.ndarray) -> np.ndarray:
        """``(c + 0.5)·cell + lo`` (§4.4), e.g. cell (15, 3) → (0.875, 0.025)."""
        g = self._grid
        return (np.asarray(c, dtype=np.float64) + 0.5) * g.cell + g.lo

    # ------------------------------------------------------------------ construction

    def _cell_types(self) -> np.ndarray:
        g = self._grid
        nx, ny = (int(d) for d in g.dims)
        base = np.where(g.static_obstacle, OBSTACLE, EMPTY).reshape(nx, ny)
        sx, sy = self.real_to_grid(self.params.human_start)
        if 0 <= sx < nx and 0 <= sy < ny:
            base[sx, sy] = HUMAN
        types = np.repeat(base[None], len(self.goals), axis=0)
        for j, (cx, cy) in enumerate(self.goal_cells):
            if not (0 <= cx < nx and 0 <= cy < ny):
                raise ScenarioError(f"goal {j} at {self.goals[j]} is outside the MDP grid")
        for gi in range(len(self.goals)):
            # The reference writes in goal index order: with two goals in one cell the later
            # write wins. Cells no two goals share come out the same either way.
            for j, (cx, cy) in enumerate(self.goal_cells):
                types[gi, cx, cy] = GOAL if j == gi else OBSTACLE
            if self.shared_goal_cell == "own_goal":
                cx, cy = self.goal_cells[gi]
                types[gi, cx, cy] = GOAL
        return types

    def _solve(self) -> None:
        """Soft value iteration for all goals at once (each goal stops at its own iteration).

        Per goal: ``V ← 0``; repeat ``Q = r + γ·V(s′)``, ``V′ = (logsumexp(T·Q) − ln 8) / T``,
        ``V′(goal) = 1``, ``Δ = mean_{non-goal} |V′ − V|``, ``V ← V′`` until ``Δ < 1e-3``.

        A grid without a goal cell (two goals in one cell, ``shared_goal_cell="error"``) is rejected before iterating: all its
        rewards are negative and its values contract by γ = 0.9999 per iteration from 0 towards
        ≤ −100, so ``Δ ≥ ≈0.01·γ^k`` stays above 1e-3 for ~23 000 iterations — the 5000
        iteration limit is always hit, i.e. the reference raises RuntimeError in that case.
        (The reference also runs a hard-max VI only to raise on its non-convergence; with a goal
        cell present it converges in finitely many sweeps, so it is not run.)
        """
        p = self.params
        g = self._grid
        n_goals = len(self.goals)
        n, T = g.n_states, self.inverse_temperature
        flat_types = self.cell_types.reshape(n_goals, n)
        is_goal = flat_types == GOAL
        for gi in range(n_goals):
            if not is_goal[gi].any():
                raise ScenarioError(
                    f"MDP grid of goal {gi} has no goal cell (goal {gi} shares cell "
                    f"{tuple(int(c) for c in self.goal_cells[gi])} with another goal): value iteration cannot "
                    "converge"
                )
        obstacle = flat_types == OBSTACLE  # (G, N)
        nxt = np.ascontiguousarray(g.next_state.T)  # (8, N): reductions over actions contiguous
        # Rewards (G, 8, N): out-of-grid → stay (−1 from an obstacle cell, else reward_stay);
        # otherwise move (−1 into an obstacle, else the cardinal/diagonal move reward).
        rew = np.where(
            np.ascontiguousarray(g.out_of_grid.T)[None],
            np.where(obstacle[:, None, :], p.reward_obstacle, p.reward_stay),
            np.where(obstacle[:, nxt], p.reward_obstacle, g.move_reward.T[None]),
        )
        rew = np.ascontiguousarray(rew)
        goal_idx = np.argmax(is_goal, axis=1)  # one goal cell per grid
        ln8 = math.log(len(ACTIONS))
        n_act = len(ACTIONS)
        Q_final = np.zeros((n_goals, n_act, n))
        V_final = np.zeros((n_goals, n))
        iters = np.zeros(n_goals, dtype=np.int64)
        # State of the goals still iterating, compacted whenever one converges.
        active = np.arange(n_goals)
        rew_a = rew
        weight_a = (~is_goal) / (~is_goal).sum(axis=1, keepdims=True)  # mean over non-goal
        goal_a = goal_idx
        V = np.zeros((n_goals, n))
        # (G, 8, N) flat indices into V.ravel(); C-contiguous (np.take is slow otherwise).
        offsets = np.ascontiguousarray(nxt[None] + (np.arange(n_goals) * n)[:, None, None])
        Q = np.empty((n_goals, n_act, n))
        E = np.empty((n_goals, n_act, n))
        m = np.empty((n_goals, n))
        for k in range(1, p.vi_max_iters + 1):
            a = len(active)
            q, e, mm = Q[:a], E[:a], m[:a]
            np.take(V, offsets[:a], out=q, mode="clip")  # V(s'(s, a)); indices always valid
            q *= p.discount
            q += rew_a
            np.max(q, axis=1, out=mm)
            # log-mean-exp: m + (log Σ_a exp(T·(Q − m)) − ln 8) / T. Arguments below −50
            # contribute < 1e-21 relative to the max term (exp = 1) and are clipped: exp of
            # arguments in the subnormal range is ~20× slower.
            np.subtract(q, mm[:, None, :], out=e)
            e *= T
            np.maximum(e, -50.0, out=e)
            np.exp(e, out=e)
            Vn = mm + (np.log(e.sum(axis=1)) - ln8) / T
            Vn[np.arange(a), goal_a] = p.reward_goal
            delta = np.einsum("an,an->a", np.abs(Vn - V), weight_a)
            V = Vn
            done = delta < p.vi_mean_delta
            if done.any():
                Q_final[active[done]] = q[done]
                V_final[active[done]] = Vn[done]
                iters[active[done]] = k
                keep = ~done
                active, rew_a, weight_a, goal_a = (
                    active[keep],
                    rew_a[keep],
                    weight_a[keep],
                    goal_a[keep],
                )
                if len(active) == 0:
                    break
                V = np.ascontiguousarray(V[keep])
        if len(active):
            raise ScenarioError(
                f"MDP value iteration did not converge in {p.vi_max_iters} iterations "
                f"(goals {active.tolist()})"
            )
        Q_final = Q_final.transpose(0, 2, 1)  # (G, N, 8)
        nx, ny = (int(d) for d in g.dims)
        self.values = V_final.reshape(n_goals, nx, ny)
        self.q_values = Q_final.reshape(n_goals, nx, ny, len(ACTIONS))
        self.best_action = np.argmax(self.q_values, axis=3)
        self.iterations = iters

    # ------------------------------------------------------------------ policy

    def next_location(
        self, p: Sequence[float] | np.ndarray, goal: int, rng: np.random.Generator | None = None
    ) -> tuple[float, float]:
        """Next waypoint (x, y) of the human heading to ``goal`` from real position ``p``.

        Deterministic (``rng is None``): ``a = argmax_a Q(c, a)``; stochastic: ``a`` sampled from
        ``softmax(T·Q(c, ·))`` with ``rng`` (every call draws). Returns the goal position when the
        current cell or the next cell is the goal cell, else the centre of ``c + Δ_a``, as an
        ``(x, y)`` tuple.
        """
        # Plain-float fast path of real_to_grid / center_of_cell (called every tick).
        f = self._fast
        cx = int((f[0] * (p[0] - f[2]) + 1e-6) / f[4])
        cy = int((f[1] * (p[1] - f[3]) + 1e-6) / f[5])
        gx, gy = self._goal_cells_list[goal]
        if cx == gx and cy == gy:
            return self._goals_list[goal]
        if rng is None:
            a = self._best_list[goal][cx][cy]
        else:
            a = self._sample_action(goal, (cx, cy), rng)
        dx, dy = _ACTIONS_LIST[a]
        nx, ny = cx + dx, cy + dy  # no bounds check (§4.4)
        if nx == gx and ny == gy:
            return self._goals_list[goal]
        return ((nx + 0.5) * f[6] + f[2], (ny + 0.5) * f[7] + f[3])

    def action_probabilities(self, goal: int, c: Sequence[int]) -> np.ndarray:
        """``softmax(T·Q(c, ·))`` of the stochastic mode (8,)."""
        q = self.q_values[goal, c[0], c[1]] * self.inverse_temperature
        e = np.exp(q - q.max())
        return e / e.sum()

    def _sample_action(self, goal: int, c: tuple[int, int], rng: np.random.Generator) -> int:
        if self._cum_probs is None:
            q = self.q_values * self.inverse_temperature
            e = np.exp(q - q.max(axis=3, keepdims=True))
            cum = np.cumsum(e / e.sum(axis=3, keepdims=True), axis=3)
            cum[..., -1] = 1.0
            self._cum_probs = cum
        cum = self._cum_probs[goal, c[0], c[1]]
        return min(int(np.searchsorted(cum, rng.random(), side="right")), len(ACTIONS) - 1)

    def greedy_path(self, start: Sequence[float], goal: int, max_steps: int = 500) -> np.ndarray:
        """Cell-to-cell path of the deterministic policy from ``start`` (for tests/plots)."""
        path = [np.asarray(start, dtype=np.float64)[:2]]
        for _ in range(max_steps):
            nxt = np.array(self.next_location(path[-1], goal))
            path.append(nxt)
            if np.allclose(nxt, self.goals[goal]):
                break
        return np.array(path)
