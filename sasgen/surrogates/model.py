"""The surrogate model: two-stage networks, their training and fast inference (`docs/surrogate.md`).

:class:`SurrogateModel` owns the networks (:mod:`sasgen.surrogates.networks`), one optimizer per
network (created once; warm start across outer iterations, `docs/surrogate.md` §3), the seeded torch
generator that shuffles the training batches, and a BatchNorm-folded inference copy
(:class:`~sasgen.surrogates.fast_infer.FastSurrogateNet`) that is rebuilt after every training round.

Training (`docs/surrogate.md` §3, App. B): the occupancy net for ``occ_epochs`` epochs with
``KLDivLoss(reduction="batchmean")`` against each scenario's true grids; then, with the occupancy
net frozen (eval mode, no gradients), the downstream net for ``pred_epochs`` epochs with
``MSELoss`` on ``[objective / N, m1, ..., mM]`` (the objective and the domain's ``M`` final-archive
measures; ``M = 2`` in the paper), fed with the occupancy net's PREDICTED log-probabilities.
"""

from __future__ import annotations

import copy
import functools
import itertools
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np
import torch
from torch import nn

from sasgen.config import surrogate_settings
from sasgen.surrogates.dataset import SurrogateDataset
from sasgen.surrogates.device import (
    DeviceError,
    bf16_conv_supported,
    resolve_device,
    set_cuda_float32_precision,
)
from sasgen.surrogates.fast_infer import FastSurrogateNet
from sasgen.surrogates.fast_train import occupancy_forward, predict_forward
from sasgen.surrogates.networks import (
    PAPER_MEASURES,
    MLPNet,
    OccupancyNet,
    PredictNet,
    outputs_for,
)

__all__ = [
    "SurrogateError",
    "SurrogateModel",
    "state_measures",
    "bf16_conv_supported",
    "resolve_device",
]

logger = logging.getLogger(__name__)

#: Optimizer steps per loss check of a fixed-step round (``training.steps``).
STEP_CHUNK = 50


class SurrogateError(RuntimeError):
    """The surrogate cannot be trained or used (divergence, non-finite weights, bad device)."""


def _resolve(device: str | torch.device) -> torch.device:
    try:
        return resolve_device(device)
    except DeviceError as exc:
        raise SurrogateError(str(exc)) from exc


_DTYPES = {"float32": torch.float32, "float64": torch.float64, "bfloat16": torch.bfloat16}


def _conv_dtype(name: str, device: torch.device) -> torch.dtype:
    if name == "auto":
        return torch.bfloat16 if bf16_conv_supported(device) else torch.float32
    if name == "bfloat16" and not bf16_conv_supported(device):
        raise SurrogateError(
            f"surrogate.inference.dtype=bfloat16: this {device.type.upper()} has no bfloat16 "
            "convolutions (oneDNN needs AMX or AVX512-BF16); use auto (bfloat16 where "
            "supported) or float32"
        )
    return _DTYPES[name]


class SurrogateModel:
    """Two-stage surrogate (or the MLP ablation) with training, prediction and checkpoints.

    Args:
        solution_dim: Model input size (9 teleop / collaboration, 11 human search).
        occupancy_channels: Occupancy grids (1 teleop, 2 collaboration).
        objective_norm: N; targets are ``search_objective / N`` (kept for bookkeeping).
        cfg: Surrogate config (``conf/surrogate/*.yaml``), whole or partial: structured by
            :func:`sasgen.config.surrogate_settings` (schema defaults, the model's YAML
            architecture, then ``cfg``), which also checks it.
        device: ``"auto"`` | ``"cpu"`` | ``"cuda"``.
        seed: Seeds the weight initialization (without touching the global torch RNG) and the
            batch-shuffling generator (the reference uses ``seed + 420``, `docs/surrogate.md` §3).
        num_measures: Final-archive measures ``M`` of the domain (``len(domain.measures)``):
            the downstream net predicts ``1 + M`` outputs ``[objective / N, m1, ..., mM]``.
            Default: the paper's 2 (teleoperation and collaboration).
    """

    def __init__(
        self,
        *,
        solution_dim: int,
        occupancy_channels: int,
        objective_norm: float,
        cfg: Mapping[str, Any] | None = None,
        device: str | torch.device = "auto",
        seed: int = 0,
        num_measures: int = PAPER_MEASURES,
    ):
        self.cfg = surrogate_settings(cfg)
        self.kind = self.cfg["model"]
        self.solution_dim = int(solution_dim)
        self.occupancy_channels = int(occupancy_channels)
        self.num_outputs = outputs_for(num_measures)  # raises below one measure
        self.num_measures = int(num_measures)
        if self.kind == "occupancy" and self.occupancy_channels < 1:
            raise ValueError("the occupancy surrogate needs occupancy_channels >= 1")
        self.objective_norm = float(objective_norm)
        self.device = _resolve(device)
        self.seed = int(seed)
        train = self.cfg["training"]
        self.occ_epochs = int(
            train["occ_epochs"] if train["occ_epochs"] is not None else train["epochs"]
        )
        self.pred_epochs = int(
            train["pred_epochs"] if train["pred_epochs"] is not None else train["epochs"]
        )
        self.batch_size = int(train["batch_size"])
        inf = self.cfg["inference"]
        if inf["num_threads"]:
            torch.set_num_threads(int(inf["num_threads"]))
        self.conv_dtype = _conv_dtype(inf["dtype"], self.device)
        self.jacobian_dtype = _DTYPES[inf["jacobian_dtype"]]
        self._set_precision()
        self.generator = torch.Generator(device="cpu")
        self.generator.manual_seed(self.seed)
        self.rounds = 0  # completed train() calls
        self.trained_rows = 0  # dataset rows at the end of the last train() call
        # Output de-standardization (training.standardize_targets); None = raw targets.
        self.target_shift: torch.Tensor | None = None
        self.target_scale: torch.Tensor | None = None
        self._build(self.seed)
        self._fast: FastSurrogateNet | None = None
        self._grad_net: nn.Module | None = None

    # -------------------------------------------------------------------------------- building

    def _build(self, init_seed: int) -> None:
        arch = self.cfg["architecture"]
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(init_seed)
            if self.kind == "occupancy":
                self.occ_net: OccupancyNet | None = OccupancyNet.from_config(
                    arch["occupancy"],
                    solution_dim=self.solution_dim,
                    channels=self.occupancy_channels,
                )
                self.pred_net: PredictNet | MLPNet = PredictNet.from_config(
                    arch["predictor"],
                    solution_dim=self.solution_dim,
                    channels=self.occupancy_channels,
                    num_outputs=self.num_outputs,
                )
            else:
                self.occ_net = None
                self.pred_net = MLPNet.from_config(
                    arch["mlp"], solution_dim=self.solution_dim, num_outputs=self.num_outputs
                )
        if self.occ_net is not None:
            self.occ_net.to(self.device)
        self.pred_net.to(self.device)
        train = self.cfg["training"]
        lr = float(train["lr"])
        occ_lr = float(train["occ_lr"]) if train["occ_lr"] is not None else lr
        pred_lr = float(train["pred_lr"]) if train["pred_lr"] is not None else lr
        self.occ_opt = self._optimizer(self.occ_net, occ_lr) if self.occ_net is not None else None
        self.pred_opt = self._optimizer(self.pred_net, pred_lr)
        self._fast = None
        self._grad_net = None

    def _optimizer(self, net: nn.Module, lr: float) -> torch.optim.Optimizer:
        train = self.cfg["training"]
        betas = tuple(float(b) for b in train["betas"])
        if train["optimizer"] == "adamw":
            return torch.optim.AdamW(
                net.parameters(), lr=lr, betas=betas, weight_decay=float(train["weight_decay"])
            )
        return torch.optim.Adam(net.parameters(), lr=lr, betas=betas)

    def _set_precision(self) -> None:
        """float32 on a GPU: IEEE unless ``inference.tf32`` (`docs/surrogate.md` §2.5).

        The switches are process-wide, so they are set again before every use of the GPU (a
        flag write: no device work); on the CPU nothing is set.
        """
        if self.device.type == "cuda":
            set_cuda_float32_precision(tf32=bool(self.cfg["inference"]["tf32"]))

    @property
    def input_dtype(self) -> torch.dtype:
        """dtype that the inference path (:meth:`forward_tensor`) casts its input to first.

        Callers convert on the host and send that (float32, not float64) to the device.
        """
        fast64 = self.cfg["inference"]["fast"] and self.conv_dtype == torch.float64
        return torch.float64 if fast64 else torch.float32

    def _nets(self) -> list[nn.Module]:
        return [n for n in (self.occ_net, self.pred_net) if n is not None]

    def _eval(self) -> None:
        for net in self._nets():
            net.eval()

    def rebuild_fast(self) -> None:
        """Re-folds the inference copies from the current weights (done after each train())."""
        self._fast = None
        self._grad_net = None

    @property
    def fast_net(self) -> FastSurrogateNet:
        """BatchNorm-folded inference net (conv dtype / layout from the config)."""
        if self._fast is None:
            self._eval()
            self._fast = FastSurrogateNet.from_eager(
                occ=self.occ_net,
                pred=self.pred_net,
                conv_dtype=self.conv_dtype if self.conv_dtype != torch.float64 else None,
                dtype=torch.float64 if self.conv_dtype == torch.float64 else torch.float32,
                channels_last=bool(self.cfg["inference"]["channels_last"]),
            ).to(self.device)
        return self._fast

    @property
    def grad_net(self) -> nn.Module:
        """Differentiable net for Jacobians: folded copy in ``jacobian_dtype`` (or the eager nets)."""
        if self._grad_net is None:
            self._eval()
            if self.cfg["inference"]["fast"] or self.jacobian_dtype == torch.float64:
                self._grad_net = FastSurrogateNet.from_eager(
                    occ=self.occ_net,
                    pred=self.pred_net,
                    dtype=self.jacobian_dtype,
                    channels_last=bool(self.cfg["inference"]["channels_last"]),
                ).to(self.device)
            else:
                self._grad_net = _EagerWrapper(self.occ_net, self.pred_net)
        return self._grad_net

    # -------------------------------------------------------------------------------- inference

    def forward_tensor(self, x: torch.Tensor, *, differentiable: bool = False) -> torch.Tensor:
        """Predicts ``(B, 1 + M)`` for model inputs ``x`` (a tensor on :attr:`device`).

        Args:
            x: ``(B, solution_dim)`` model inputs (after ``domain.surrogate_input``).
            differentiable: Use :attr:`grad_net` (autograd-friendly, ``jacobian_dtype``);
                otherwise the fast inference path (call inside ``torch.inference_mode``).
        """
        self._set_precision()
        if differentiable:
            y = self.grad_net(x)
        elif self.cfg["inference"]["fast"]:
            y = self.fast_net(x)
        else:
            self._eval()
            y = _EagerWrapper(self.occ_net, self.pred_net)(x.float())
        return self._destandardize(y)

    def _destandardize(self, y: torch.Tensor) -> torch.Tensor:
        if self.target_scale is None:
            return y
        scale = self.target_scale.to(device=y.device, dtype=y.dtype)
        return y * scale + self.target_shift.to(device=y.device, dtype=y.dtype)

    def _predict_chunks(self, fn, solutions: np.ndarray) -> np.ndarray:
        x = np.asarray(solutions, dtype=np.float64)  # the nets cast to their own dtype
        if x.ndim != 2 or x.shape[1] != self.solution_dim:
            raise ValueError(f"solutions must have shape (B, {self.solution_dim}), got {x.shape}")
        step = int(self.cfg["inference"]["max_batch"])
        outs = []
        self._set_precision()
        with torch.inference_mode():
            for i in range(0, max(len(x), 1), step):
                # Cast on the host (the nets' first op), then an asynchronous copy: the one
                # synchronization of a chunk is the copy of its outputs back.
                xt = torch.as_tensor(x[i : i + step]).to(self.input_dtype)
                if len(xt) == 0:
                    break
                xt = xt.to(self.device, non_blocking=True)
                outs.append(fn(xt).cpu().double().numpy())
        if not outs:
            return np.zeros((0, self.num_outputs))
        return np.concatenate(outs, axis=0)

    def predict(self, solutions: np.ndarray) -> np.ndarray:
        """``[objective / N, m1, ..., mM]`` ``(B, 1 + M)`` float64 for model inputs ``(B, d)``
        (eval mode).

        Rows are independent. Non-finite outputs are returned as they are (see
        :class:`~sasgen.surrogates.scoring.SurrogateScorer` for the masking).
        """
        return self._predict_chunks(lambda xt: self.forward_tensor(xt), solutions)

    def predict_eager(self, solutions: np.ndarray) -> np.ndarray:
        """Reference prediction with the eager (unfolded, float32) nets in eval mode."""
        self._eval()
        wrapper = _EagerWrapper(self.occ_net, self.pred_net)
        return self._predict_chunks(lambda xt: self._destandardize(wrapper(xt.float())), solutions)

    # -------------------------------------------------------------------------------- training

    def _batches(self, n: int) -> Iterator[torch.Tensor]:
        """One epoch of shuffled index batches (DataLoader semantics, `docs/surrogate.md` §3)."""
        perm = torch.randperm(n, generator=self.generator).to(self.device, non_blocking=True)
        if n <= self.batch_size:
            yield perm  # smaller than one batch: one batch of all data
            return
        stop = n - n % self.batch_size if self.cfg["training"]["drop_last"] else n
        for i in range(0, stop, self.batch_size):
            idx = perm[i : i + self.batch_size]
            if len(idx) >= 2:  # BatchNorm cannot train on one row
                yield idx

    def _snapshot(self) -> dict[str, Any]:
        return copy.deepcopy(self.state_dict(include_config=False))

    def _check_losses(
        self, losses: list[torch.Tensor], stage: str, epoch: int, good: dict
    ) -> list[float]:
        """The batch losses of one epoch as floats, read from the device at once.

        One host-device synchronization per epoch instead of one per batch (`docs/surrogate.md`
        §3.3). A non-finite batch loss or one above ``training.max_loss`` restores the weights
        from before this training round (``good``) and raises, naming the first such batch.
        The batches after it in the same epoch have trained on; the restore undoes them too.
        """
        values = torch.stack(losses).cpu().tolist() if losses else []
        limit = float(self.cfg["training"]["max_loss"])
        for value in values:
            if not math.isfinite(value) or value > limit:
                self.load_state_dict(good)
                raise SurrogateError(
                    f"surrogate {stage} training diverged (loss={value!r} at epoch {epoch}); "
                    "restored the weights from before this training round"
                )
        return values

    def train(self, dataset: SurrogateDataset,
              on_step: Callable[[int, int], None] | None = None) -> dict[str, Any]:
        """Trains on the WHOLE dataset (`docs/surrogate.md` §3); warm start unless configured off.

        Args:
            dataset: All successful evaluations so far.
            on_step: Called after each optimizer step with ``(steps done, steps this round)``,
                both networks together (the progress bar's training phase); no effect on the
                training itself.

        Returns:
            Losses and counts: ``occ_loss`` / ``pred_loss`` (mean batch loss of the last epoch),
            ``occ_loss_first`` / ``pred_loss_first`` (first epoch), ``n_samples``,
            ``batches_per_epoch``, ``time_s``; ``skipped`` is True with fewer than 2 samples.

        Raises:
            SurrogateError: On a non-finite / exploding loss or non-finite weights; the model is
                then restored to its state before this call.
        """
        n = len(dataset)
        if n < 2:
            logger.warning("surrogate training skipped: %d sample(s) (BatchNorm needs 2)", n)
            return {"skipped": True, "n_samples": n}
        if dataset.solution_dim != self.solution_dim:
            raise ValueError("dataset solution_dim does not match the model")
        if self.kind == "occupancy" and dataset.occupancy_channels != self.occupancy_channels:
            raise ValueError("dataset occupancy_channels does not match the model")
        if dataset.num_measures != self.num_measures:
            raise ValueError(
                f"the dataset has {dataset.num_measures} measures, the model predicts "
                f"{self.num_measures}"
            )
        t0 = time.perf_counter()
        self._set_precision()
        if not self.cfg["training"]["warm_start"] and self.rounds > 0:
            gen_state = self.generator.get_state()
            self._build(self.seed + 7919 * self.rounds)
            self.generator.set_state(gen_state)
        good = self._snapshot()
        x = torch.as_tensor(dataset.inputs, device=self.device)
        y = torch.as_tensor(dataset.targets, device=self.device)
        out: dict[str, Any] = {"skipped": False, "n_samples": n}
        occ_epochs, pred_epochs = self._epochs(n)
        if self.cfg["training"]["standardize_targets"]:
            # Per-output z-scores: the measures' variances are orders of magnitude below
            # objective/N's, so an unweighted MSE on raw targets barely trains them. The
            # network learns z-scores; forward_tensor maps them back (README, "CPU preset").
            shift = y.mean(dim=0)
            scale = y.std(dim=0, unbiased=False).clamp_min(1e-6)
            self.target_shift, self.target_scale = shift.float(), scale.float()
            y = (y - shift) / scale

        fast = bool(self.cfg["training"]["fast_layers"])
        occ_fwd = functools.partial(occupancy_forward, self.occ_net) if fast else self.occ_net
        pred_fwd = (functools.partial(predict_forward, self.pred_net)
                    if fast and isinstance(self.pred_net, PredictNet) else self.pred_net)
        grid_pred = None
        # Early stopping (training.holdout): rows held out of this round's batches.
        split = self._holdout_split(n)
        rows, held = split if split is not None else (None, None)
        if held is not None:
            out["holdout_rows"] = float(len(held))
        occ_steps, pred_steps = self._round_steps(n)
        steps_total = pred_steps + (occ_steps if self.occ_net is not None else 0)
        steps = 0
        if self.occ_net is not None:
            grids = torch.as_tensor(dataset.grids, device=self.device)
            kl = nn.KLDivLoss(reduction="batchmean")
            self.occ_net.train()
            stop = _EarlyStop(self.occ_net, self.cfg["training"]) if held is not None else None
            for epoch, batches in enumerate(self._passes(n, "occ", occ_epochs, rows), start=1):
                losses = []
                for idx in batches:
                    loss = kl(occ_fwd(x[idx]), grids[idx])
                    losses.append(loss.detach())
                    self.occ_opt.zero_grad(set_to_none=True)
                    loss.backward()
                    self.occ_opt.step()
                    steps += 1
                    if on_step is not None:
                        on_step(steps, steps_total)
                self._record(out, "occ", epoch,
                             self._check_losses(losses, "occupancy", epoch, good))
                if stop is not None and stop.check(lambda: kl(occ_fwd(x[held]), grids[held])):
                    break
            if stop is not None:
                out["occ_holdout_loss"], out["occ_steps_taken"] = stop.finish(), float(steps)
            self.occ_net.eval()
            # The frozen (eval-mode) occupancy net is row-independent, so its predictions can be
            # computed once instead of once per batch and epoch (same values).
            with torch.no_grad():
                grid_pred = torch.cat(
                    [self.occ_net(x[i : i + 4096]) for i in range(0, n, 4096)], dim=0
                )

        mse = nn.MSELoss()
        self.pred_net.train()
        stop = _EarlyStop(self.pred_net, self.cfg["training"]) if held is not None else None
        steps_before = steps
        for epoch, batches in enumerate(self._passes(n, "pred", pred_epochs, rows), start=1):
            losses = []
            for idx in batches:
                if grid_pred is not None:
                    pred = pred_fwd(x[idx], grid_pred[idx])
                else:
                    pred = pred_fwd(x[idx])
                loss = mse(pred, y[idx])
                losses.append(loss.detach())
                self.pred_opt.zero_grad(set_to_none=True)
                loss.backward()
                self.pred_opt.step()
                steps += 1
                if on_step is not None:
                    on_step(steps, steps_total)
            self._record(out, "pred", epoch, self._check_losses(losses, "downstream", epoch, good))
            if stop is not None and stop.check(lambda: mse(
                    pred_fwd(x[held], grid_pred[held]) if grid_pred is not None
                    else pred_fwd(x[held]), y[held])):
                break
        if stop is not None:
            out["pred_holdout_loss"] = stop.finish()
            out["pred_steps_taken"] = float(steps - steps_before)
        self._eval()

        if not self._all_finite():
            self.load_state_dict(good)
            raise SurrogateError(
                "surrogate weights became non-finite; restored the weights from before this round"
            )
        self.rounds += 1
        self.trained_rows = n
        self.rebuild_fast()
        out["batches_per_epoch"] = len(self._batch_sizes(n))
        out["steps"] = float(steps)
        out["time_s"] = time.perf_counter() - t0
        return out

    def training_rows(self, n: int) -> int:
        """Rows one :meth:`train` call on ``n`` samples visits, both networks together (its
        cost grows with it under the epoch rule: the ETA of :mod:`sasgen.algorithms.projection`)."""
        if self.cfg["training"]["steps"] is not None:
            occ, pred = self._round_steps(n)
            return min(self.batch_size, n) * (pred + (occ if self.occ_net is not None else 0))
        occ, pred = self._epochs(n)
        return n * (pred + (occ if self.occ_net is not None else 0))

    def _round_steps(self, n: int) -> tuple[int, int]:
        """Optimizer steps of the occupancy net and the predictor in one :meth:`train` call."""
        train = self.cfg["training"]
        if train["steps"] is not None:
            occ = train["occ_steps"] if train["occ_steps"] is not None else train["steps"]
            return int(occ), int(train["steps"])
        occ, pred = self._epochs(n)
        per_epoch = len(self._batch_sizes(n))
        return per_epoch * occ, per_epoch * pred

    def _passes(self, n: int, stage: str, epochs: int,
                rows: torch.Tensor | None = None) -> Iterator[Iterator[torch.Tensor]]:
        """One network's index batches of this round, in passes (one loss check each): the
        ``epochs`` shuffled epochs of :meth:`_batches`; under ``training.steps``, chunks of
        :data:`STEP_CHUNK` batches of :meth:`_sampled_batches` (``stage``: occ | pred), or of
        ``training.holdout_every`` batches of the training ``rows`` under early stopping."""
        if self.cfg["training"]["steps"] is None:
            for _ in range(epochs):
                yield self._batches(n)
            return
        occ, pred = self._round_steps(n)
        steps = occ if stage == "occ" else pred
        chunk = STEP_CHUNK if rows is None else int(self.cfg["training"]["holdout_every"])
        sampler = self._sampled_batches(n, rows)
        for start in range(0, steps, chunk):
            yield itertools.islice(sampler, min(chunk, steps - start))

    def _sampled_batches(self, n: int,
                         rows: torch.Tensor | None = None) -> Iterator[torch.Tensor]:
        """Endless index batches of a fixed-step round (``training.steps``).

        Each batch has ``min(batch_size, m)`` rows: ``new_share`` of them drawn with
        replacement from the rows added since the last round (the new evaluations,
        oversampled), the rest taken in order from shuffled passes over all ``m`` rows. The
        ``m`` rows are all ``n``, or the training ``rows`` when early stopping holds some out
        (:meth:`_holdout_split`). Every draw comes from the model's generator.
        """
        m = n if rows is None else len(rows)
        bs = min(self.batch_size, m)
        new = n - min(self.trained_rows, n)
        fresh = None if rows is None else rows[rows >= n - new]
        n_new = new if fresh is None else len(fresh)
        k_new = min(bs, round(float(self.cfg["training"]["new_share"]) * bs)) if n_new else 0
        k_all = bs - k_new
        perm, pos = torch.randperm(m, generator=self.generator), 0
        while True:
            parts = []
            if k_all:
                if pos + k_all > m:
                    perm, pos = torch.randperm(m, generator=self.generator), 0
                parts.append(perm[pos : pos + k_all] if rows is None
                             else rows[perm[pos : pos + k_all]])
                pos += k_all
            if k_new:
                draw = torch.randint(n_new, (k_new,), generator=self.generator)
                parts.append(n - new + draw if fresh is None else fresh[draw])
            yield torch.cat(parts).to(self.device, non_blocking=True)

    def _holdout_split(self, n: int) -> tuple[torch.Tensor, torch.Tensor] | None:
        """Training rows and held-out rows of this round (``training.holdout``), or None.

        ``round(holdout · new)`` of the rows added since the last round, drawn from the model's
        generator, are held out; None (train on all rows, no early stopping) when
        ``holdout`` is 0, no step budget is set, or fewer than one row would be held out. The
        held-out rows are trained on from the next round, as old rows.
        """
        train = self.cfg["training"]
        share = float(train.get("holdout", 0.0))
        if share <= 0 or train["steps"] is None:
            return None
        new = n - min(self.trained_rows, n)
        k = int(round(share * new))
        if k < 1 or n - k < 2:
            return None
        held = torch.sort(n - new + torch.randperm(new, generator=self.generator)[:k]).values
        keep = torch.ones(n, dtype=torch.bool)
        keep[held] = False
        return (torch.nonzero(keep).flatten().to(self.device),
                held.to(self.device))

    def _epochs(self, n: int) -> tuple[int, int]:
        """Epochs of the two networks this round: the configured ones, raised to whole epochs
        that reach ``training.min_steps`` optimizer steps (0 = the configured epochs)."""
        min_steps = int(self.cfg["training"]["min_steps"])
        if min_steps <= 0:
            return self.occ_epochs, self.pred_epochs
        per_epoch = len(self._batch_sizes(n))
        need = -(-min_steps // per_epoch)
        return max(self.occ_epochs, need), max(self.pred_epochs, need)

    def _batch_sizes(self, n: int) -> list[int]:
        if n <= self.batch_size:
            return [n]
        full, rest = divmod(n, self.batch_size)
        keep_rest = rest >= 2 and not self.cfg["training"]["drop_last"]
        return [self.batch_size] * full + ([rest] if keep_rest else [])

    @staticmethod
    def _record(out: dict[str, Any], stage: str, epoch: int, losses: list[float]) -> None:
        mean = float(np.mean(losses)) if losses else math.nan
        if epoch == 1:
            out[f"{stage}_loss_first"] = mean
        out[f"{stage}_loss"] = mean
        out[f"{stage}_epochs"] = epoch

    def _all_finite(self) -> bool:
        """Whether every floating-point weight and buffer is finite (one device read)."""
        flags = [torch.isfinite(t).all() for net in self._nets()
                 for t in list(net.parameters()) + list(net.buffers()) if t.is_floating_point()]
        return bool(torch.stack(flags).all()) if flags else True

    # -------------------------------------------------------------------------------- state

    def state_dict(self, *, include_config: bool = True) -> dict[str, Any]:
        """Networks, optimizers, generator state and counters (`docs/algorithms.md` §8 ``reload_em.pth``)."""
        state: dict[str, Any] = {
            "kind": self.kind,
            "solution_dim": self.solution_dim,
            "occupancy_channels": self.occupancy_channels,
            "num_measures": self.num_measures,
            "objective_norm": self.objective_norm,
            "seed": self.seed,
            "rounds": self.rounds,
            "trained_rows": self.trained_rows,
            "pred_net": self.pred_net.state_dict(),
            "pred_opt": self.pred_opt.state_dict(),
            "generator": self.generator.get_state(),
        }
        if self.target_scale is not None:
            state["target_shift"] = self.target_shift.detach().cpu().clone()
            state["target_scale"] = self.target_scale.detach().cpu().clone()
        if self.occ_net is not None:
            state["occ_net"] = self.occ_net.state_dict()
            state["occ_opt"] = self.occ_opt.state_dict()
        if include_config:
            state["config"] = copy.deepcopy(self.cfg)
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restores :meth:`state_dict` output (same architecture required).

        Raises:
            SurrogateError: The state's layout (kind, solution_dim, occupancy_channels,
                num_measures) differs from the model's, e.g. a model of a domain with another
                number of measures. A state without ``num_measures`` (written before it was
                recorded) has its head's width minus one.
        """
        for key in ("kind", "solution_dim", "occupancy_channels"):
            if key in state and state[key] != getattr(self, key):
                raise SurrogateError(
                    f"checkpoint {key}={state[key]!r} does not match the model ({getattr(self, key)!r})"
                )
        measures = state_measures(state)
        if measures != self.num_measures:
            raise SurrogateError(
                f"checkpoint predicts {measures} measure(s), this model {self.num_measures} "
                "(the domain's final-archive measures): a surrogate of another domain"
            )
        self.pred_net.load_state_dict(state["pred_net"])
        self.pred_opt.load_state_dict(state["pred_opt"])
        if self.occ_net is not None:
            self.occ_net.load_state_dict(state["occ_net"])
            self.occ_opt.load_state_dict(state["occ_opt"])
        self.generator.set_state(state["generator"].clone().cpu())
        self.rounds = int(state.get("rounds", self.rounds))
        self.trained_rows = int(state.get("trained_rows", 0))
        if state.get("target_scale") is not None:
            self.target_shift = state["target_shift"].to(self.device).float()
            self.target_scale = state["target_scale"].to(self.device).float()
        else:
            self.target_shift = self.target_scale = None
        self._eval()
        self.rebuild_fast()

    def to(self, device: str | torch.device) -> SurrogateModel:
        """Moves the networks, optimizer states and target scaling to ``device``; returns self.

        Used when a checkpoint resumes on another device (``device=`` of the resumed run).
        Parameters move in place, so the optimizers keep their references; their state
        tensors follow (Adam's ``step`` counters stay on the CPU, as torch keeps them).
        """
        dev = _resolve(device)
        if dev == self.device:
            self._set_precision()
            return self
        for net, opt in ((self.occ_net, self.occ_opt), (self.pred_net, self.pred_opt)):
            if net is None:
                continue
            net.to(dev)
            for slot in opt.state.values():
                for key, value in slot.items():
                    if torch.is_tensor(value) and key != "step":
                        slot[key] = value.to(dev)
        if self.target_scale is not None:
            self.target_shift = self.target_shift.to(dev)
            self.target_scale = self.target_scale.to(dev)
        self.device = dev
        self.conv_dtype = _conv_dtype(str(self.cfg["inference"]["dtype"]), dev)
        self._set_precision()
        self.rebuild_fast()
        return self

    def __getstate__(self) -> dict[str, Any]:
        # Pickled (in checkpoints) as constructor arguments plus a CPU copy of the state, never
        # as device tensors: a checkpoint written on a GPU unpickles on a CPU-only machine, and
        # the resumed run then moves the model to its own device (:meth:`to`).
        init = {"solution_dim": self.solution_dim, "occupancy_channels": self.occupancy_channels,
                "objective_norm": self.objective_norm, "cfg": copy.deepcopy(self.cfg),
                "seed": self.seed, "num_measures": self.num_measures}
        return {"init": init, "device": str(self.device),
                "state": _to_cpu(self.state_dict(include_config=False))}

    def __setstate__(self, data: dict[str, Any]) -> None:
        device = data["device"]
        if torch.device(device).type == "cuda" and not torch.cuda.is_available():
            device = "cpu"  # written on a GPU; the resumed run moves it where it runs
        self.__init__(**data["init"], device=device)
        self.load_state_dict(data["state"])

    def save(self, path: str | os.PathLike) -> None:
        """Writes :meth:`state_dict` with ``torch.save`` (atomically: temporary file + rename)."""
        path = os.fspath(path)
        tmp = f"{path}.tmp"
        torch.save(self.state_dict(), tmp)
        os.replace(tmp, path)

    def load(self, path: str | os.PathLike) -> SurrogateModel:
        """Loads a file written by :meth:`save` into this model; returns self.

        Read onto the CPU, whatever device wrote it: :meth:`load_state_dict` copies the weights
        into the nets on :attr:`device`, and the optimizers move their moments to their
        parameters' device while Adam's ``step`` counters stay on the CPU, as in :meth:`to`
        (a ``step`` on the GPU would cost a synchronization per optimizer step).
        """
        state = torch.load(os.fspath(path), map_location="cpu", weights_only=True)
        self.load_state_dict(state)
        return self


class _EarlyStop:
    """Early stopping of one network on the held-out rows (``training.holdout``).

    :meth:`check` evaluates the held-out loss in eval mode (BatchNorm's running statistics)
    and says whether to stop: after ``holdout_patience`` checks in a row without a new best.
    :meth:`finish` puts the best weights back and returns the best held-out loss. The
    optimizer's state is not put back: AdamW's moments and step count stay those of the last
    step taken, and the next round starts from them. That is deterministic and resumes
    exactly, since :meth:`SurrogateModel.state_dict` holds the weights and the optimizers.
    """

    def __init__(self, net: nn.Module, train: Mapping[str, Any]) -> None:
        self.net, self.patience = net, int(train["holdout_patience"])
        self.best, self.bad = math.inf, 0
        self.best_state: dict[str, torch.Tensor] | None = None
        self.last_is_best = False

    def check(self, loss_fn: Callable[[], torch.Tensor]) -> bool:
        self.net.eval()
        with torch.no_grad():
            loss = float(loss_fn())
        self.net.train()
        if loss < self.best:
            self.best, self.bad, self.last_is_best = loss, 0, True
            self.best_state = {k: v.detach().clone() for k, v in self.net.state_dict().items()}
            return False
        self.bad, self.last_is_best = self.bad + 1, False
        return self.bad >= self.patience

    def finish(self) -> float:
        if self.best_state is not None and not self.last_is_best:
            self.net.load_state_dict(self.best_state)
        return self.best


def state_measures(state: Mapping[str, Any]) -> int:
    """Measures ``M`` of a :meth:`SurrogateModel.state_dict` (a ``model.pt`` file's contents).

    Recorded as ``num_measures``; in a state written before that, the head's width minus one.
    """
    if "num_measures" in state:
        return int(state["num_measures"])
    head = state.get("pred_net", {}).get("head.weight")
    return int(head.shape[0]) - 1 if head is not None else PAPER_MEASURES


def _to_cpu(value: Any) -> Any:
    """``value`` with every tensor in it (nested dicts, lists, tuples) copied to the CPU."""
    if torch.is_tensor(value):
        return value.detach().cpu()
    if isinstance(value, dict):
        return {k: _to_cpu(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_to_cpu(v) for v in value)
    return value


class _EagerWrapper(nn.Module):
    """``pred(x, occ(x))`` (or ``mlp(x)``) as one module; the nets must be in eval mode."""

    def __init__(self, occ: OccupancyNet | None, pred: PredictNet | MLPNet):
        super().__init__()
        self.occ = occ
        self.pred = pred

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.float()
        if self.occ is None:
            return self.pred(x)
        return self.pred(x, self.occ(x))
