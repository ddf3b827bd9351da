"""Surrogate scoring for the SAS / DSAS inner loop (`docs/algorithms.md` §5, §7).

For a batch of RAW solutions θ (as asked from the emitters):

- model input = ``domain.surrogate_input(θ)`` (collaboration zeroes entries 0, 3, 6);
- ``ŷ = model(input)`` = ``[objective / N, m1, ..., mM]`` (no de-normalization anywhere; the
  ``M`` final-archive measures of the domain, ``M = 2`` for the paper's domains);
- surrogate-archive objective = ``ŷ0 - reg(θ)`` with ``reg = domain.surrogate_regularization``
  (coefficient 1, normalized units);
- surrogate-archive measures = ``[ŷ1, ..., ŷM] + domain.surrogate_extra_measures(θ)`` (the three
  workspace measures for collaboration, none for teleoperation);
- DSAS also needs the Jacobian ``(B, 1 + measure_dim, d)`` of these w.r.t. the raw θ, computed
  here by ONE batched reverse pass (no per-sample loop): the batch is replicated once per output
  row, and each replica back-propagates its own row. The networks run in eval mode (BatchNorm
  running statistics) so rows are independent and the replicas do not interact.

Non-finite rows are never hidden: every result carries a boolean ``finite`` mask (objective,
measures and, for the Jacobian variant, the Jacobian row all finite). The caller counts the
``~finite`` rows and drops them (pyribs archives reject non-finite values, `docs/libraries.md` §3).
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np
import torch

from sasgen.surrogates.model import SurrogateModel

__all__ = ["SurrogateScores", "SurrogateJacobianScores", "SurrogateScorer"]


class SurrogateScores(NamedTuple):
    """Surrogate-archive values of a batch.

    Attributes:
        objective: ``(B,)`` float64, ``ŷ0 - reg(θ)``.
        measures: ``(B, search_measure_dim)`` float64, ``[ŷ1, ..., ŷM, extra...]``.
        finite: ``(B,)`` bool, rows whose objective and measures are all finite.
    """

    objective: np.ndarray
    measures: np.ndarray
    finite: np.ndarray


class SurrogateJacobianScores(NamedTuple):
    """Like :class:`SurrogateScores` plus the Jacobian (DSAS, `docs/algorithms.md` §5).

    Attributes:
        objective: ``(B,)`` float64.
        measures: ``(B, search_measure_dim)`` float64.
        jacobian: ``(B, 1 + search_measure_dim, solution_dim)`` float64; row 0 = objective
            gradient, rows 1.. = measure gradients, w.r.t. the RAW solution.
        finite: ``(B,)`` bool, rows whose values and Jacobian are all finite.
    """

    objective: np.ndarray
    measures: np.ndarray
    jacobian: np.ndarray
    finite: np.ndarray


@functools.lru_cache(maxsize=32)
def _one_hot_blocks(rows: int, batch: int, *, dtype: torch.dtype, device: torch.device):
    """``(rows * batch, rows)`` selector: replica ``k`` (rows ``k*B .. (k+1)*B-1``) -> column k.

    Cached (read-only use: it only serves as ``grad_outputs``).
    """
    eye = torch.eye(rows, dtype=dtype, device=device)
    return eye.repeat_interleave(batch, dim=0)


def _to_host(values: torch.Tensor, jacobian: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``values (B, k)`` and ``jacobian (B, k, d)`` as float64 CPU tensors, in ONE copy.

    Both are packed into one ``(B, k + k d)`` tensor of their common dtype (an exact cast)
    on their device; the copy to the host and the cast to float64 come after, so the values
    are those of two separate ``.double().cpu()`` copies.
    """
    b, k, d = jacobian.shape
    dtype = torch.promote_types(values.dtype, jacobian.dtype)
    packed = torch.cat([values.to(dtype), jacobian.reshape(b, k * d).to(dtype)], dim=1)
    packed = packed.cpu().double()
    return packed[:, :k], packed[:, k:].reshape(b, k, d)


class SurrogateScorer:
    """Scores raw solutions with a trained :class:`SurrogateModel` for a domain.

    Args:
        model: The surrogate (any device; the analytic terms run on CPU in float64).
        domain: Provides ``surrogate_input``, ``surrogate_regularization`` and
            ``surrogate_extra_measures`` (torch, batch-row independent; `docs/algorithms.md` §7).
        reg_coeff: Coefficient of ``reg(θ)`` (1 in the paper's inner loop).
    """

    def __init__(self, model: SurrogateModel, domain: Any, *, reg_coeff: float = 1.0):
        self.model = model
        self.domain = domain
        self.reg_coeff = float(reg_coeff)
        self.solution_dim = int(model.solution_dim)
        probe = torch.zeros(1, self.solution_dim, dtype=torch.float64)
        with torch.no_grad():
            extra = torch.as_tensor(domain.surrogate_extra_measures(probe))
        self.extra_dim = int(extra.reshape(1, -1).shape[1])
        self.num_outputs = int(model.num_outputs)  # 1 + M: objective, final measures
        self.measure_dim = model.num_measures + self.extra_dim

    # -------------------------------------------------------------------------------- helpers

    def _raw(self, raw_solutions: np.ndarray) -> torch.Tensor:
        raw = np.asarray(raw_solutions, dtype=np.float64)
        if raw.ndim != 2 or raw.shape[1] != self.solution_dim:
            raise ValueError(f"solutions must have shape (B, {self.solution_dim}), got {raw.shape}")
        return torch.from_numpy(np.ascontiguousarray(raw))

    def _analytic(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``reg (B,)`` and extra measures ``(B, E)``; inputs are cloned (domains may write)."""
        reg = torch.as_tensor(self.domain.surrogate_regularization(x.clone())).reshape(-1)
        extra = torch.as_tensor(self.domain.surrogate_extra_measures(x.clone()))
        return reg.to(x.dtype), extra.reshape(x.shape[0], self.extra_dim).to(x.dtype)

    def _model_input(self, x: torch.Tensor) -> torch.Tensor:
        return torch.as_tensor(self.domain.surrogate_input(x.clone()))

    def _assemble(self, y: np.ndarray, reg: np.ndarray, extra: np.ndarray):
        objective = y[:, 0] - self.reg_coeff * reg
        measures = np.concatenate([y[:, 1 : self.num_outputs], extra], axis=1)
        finite = np.isfinite(objective) & np.isfinite(measures).all(axis=1)
        return objective, measures, finite

    # -------------------------------------------------------------------------------- API

    def score(self, raw_solutions: np.ndarray) -> SurrogateScores:
        """Surrogate-archive objective and measures of raw solutions ``(B, d)``.

        Uses the model's fast inference path (see ``inference`` in the surrogate config). On a
        GPU the input is cast on the host (float32 crosses, not float64) and copied without
        waiting; the copy of the outputs back is the call's one synchronization.
        """
        x = self._raw(raw_solutions)
        if x.shape[0] == 0:
            return SurrogateScores(np.zeros(0), np.zeros((0, self.measure_dim)), np.zeros(0, bool))
        model = self.model
        with torch.inference_mode():
            reg, extra = self._analytic(x)
            inp = self._model_input(x).to(model.input_dtype)  # the net's own first cast
            inp = inp.to(model.device, non_blocking=True)
            y = model.forward_tensor(inp).cpu().double().numpy()
        return SurrogateScores(*self._assemble(y, reg.numpy(), extra.numpy()))

    def score_with_jacobian(self, raw_solutions: np.ndarray) -> SurrogateJacobianScores:
        """Values and Jacobian ``(B, 1 + measure_dim, d)`` w.r.t. the raw solutions.

        One forward + one backward pass over ``(1 + M) B`` rows for the network (replica ``k``
        back-propagates output ``k``), and one over ``(1 + E) B`` rows for the analytic
        ``reg`` / extra measures (float64). The network runs in ``inference.jacobian_dtype``.
        On a GPU the input crosses in that dtype without waiting, and the values and the
        Jacobian come back in one copy: the call's one synchronization.
        """
        x = self._raw(raw_solutions)
        b, d = x.shape
        if b == 0:
            return SurrogateJacobianScores(
                np.zeros(0),
                np.zeros((0, self.measure_dim)),
                np.zeros((0, 1 + self.measure_dim, d)),
                np.zeros(0, bool),
            )
        model = self.model
        dev, dt = model.device, model.jacobian_dtype
        n_out = self.num_outputs
        with torch.inference_mode(False), torch.enable_grad():
            xr = x.to(dt).to(dev, non_blocking=True).repeat(n_out, 1).requires_grad_(True)
            y = model.forward_tensor(self._model_input(xr * 1.0), differentiable=True)
            sel = _one_hot_blocks(n_out, b, dtype=y.dtype, device=dev)
            (g_net,) = torch.autograd.grad(y, xr, grad_outputs=sel)
            y0, j_net = _to_host(y.detach()[:b], g_net.reshape(n_out, b, d).transpose(0, 1))

            n_aux = 1 + self.extra_dim
            xa = x.repeat(n_aux, 1).requires_grad_(True)
            reg_a, extra_a = self._analytic(xa * 1.0)
            aux = torch.cat([reg_a.reshape(-1, 1), extra_a], dim=1)  # (n_aux * B, n_aux)
            if aux.requires_grad:
                sel_a = _one_hot_blocks(n_aux, b, dtype=aux.dtype, device=aux.device)
                (g_aux,) = torch.autograd.grad(aux, xa, grad_outputs=sel_a, allow_unused=True)
            else:
                g_aux = None
            if g_aux is None:
                g_aux = torch.zeros_like(xa)
            j_aux = g_aux.detach().reshape(n_aux, b, d).transpose(0, 1).double()
            reg = aux.detach()[:b, 0].numpy()
            extra = aux.detach()[:b, 1:].numpy()

        objective, measures, finite = self._assemble(y0.numpy(), reg, extra)
        jac = np.empty((b, 1 + self.measure_dim, d), dtype=np.float64)
        jac[:, 0] = (j_net[:, 0] - self.reg_coeff * j_aux[:, 0]).numpy()
        jac[:, 1:n_out] = j_net[:, 1:n_out].numpy()
        jac[:, n_out:] = j_aux[:, 1:].numpy()
        finite &= np.isfinite(jac).reshape(b, -1).all(axis=1)
        return SurrogateJacobianScores(objective, measures, jac, finite)
