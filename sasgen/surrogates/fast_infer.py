"""Inference compiler of the surrogate nets: :class:`FastSurrogateNet` and its folding code.

The eager nets of :mod:`sasgen.surrogates.networks` in eval mode, rewritten as the same function
with fewer, cheaper operations: every BatchNorm folded into the preceding linear layer or
convolution, the stride-2 transposed convolutions as sub-pixel (phase) convolutions, optional
bfloat16 convolutions and a channels-last layout. ``SurrogateModel`` rebuilds one after every
training round (``surrogate.inference.fast``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

from sasgen.surrogates.networks import GRID_SIZE, MLPNet, OccupancyNet, PredictNet

__all__ = [
    "FastSurrogateNet",
    "fold_linear",
    "fold_conv",
    "fold_convT_subpixel",
    "fold_conv_phase",
    "shuffle_phase_major",
]

# For ConvTranspose2d(k=4, s=2, p=1), output row 2i+a reads input rows i+dy with kernel row
# _SUBPIXEL_TAP[(a, dy)] (the other offsets of the 3x3 window contribute nothing).
_SUBPIXEL_TAP = {(0, -1): 3, (0, 0): 1, (1, 0): 2, (1, 1): 0}


def _bn_scale_shift(bn: nn.BatchNorm1d | nn.BatchNorm2d) -> tuple[torch.Tensor, torch.Tensor]:
    """Eval-mode BatchNorm as ``y = scale * x + shift`` (running statistics)."""
    scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    shift = bn.bias - bn.running_mean * scale
    return scale, shift


def fold_linear(linear: nn.Linear, bn: nn.BatchNorm1d | None) -> tuple[torch.Tensor, torch.Tensor]:
    """Weight ``(out, in)`` and bias of ``bn(linear(x))`` as a single affine map."""
    w, b = linear.weight.detach().clone(), linear.bias.detach().clone()
    if bn is not None:
        scale, shift = _bn_scale_shift(bn)
        w, b = w * scale[:, None], b * scale + shift
    return w.detach(), b.detach()


def fold_conv(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> tuple[torch.Tensor, torch.Tensor]:
    """Weight ``(out, in, k, k)`` and bias of ``bn(conv(x))`` as one convolution."""
    scale, shift = _bn_scale_shift(bn)
    w = conv.weight * scale[:, None, None, None]
    b = conv.bias * scale + shift
    return w.detach(), b.detach()


def fold_convT_subpixel(
    convt: nn.ConvTranspose2d, bn: nn.BatchNorm2d, *, phase_major: bool = False
) -> tuple[torch.Tensor, torch.Tensor]:
    """``bn(ConvT(k4, s2, p1)(x))`` as ``pixel_shuffle(conv3x3(x, W, b, padding=1), 2)``.

    Output channel ``4 * o + 2 * a + b`` of the 3x3 convolution holds phase ``(a, b)`` of output
    channel ``o``, which is the channel order :func:`torch.nn.functional.pixel_shuffle` expects.
    With ``phase_major`` the order is ``(2 * a + b) * C_out + o`` instead, which makes the
    shuffle of a ``channels_last`` tensor a copy of contiguous ``C_out``-float chunks
    (:func:`shuffle_phase_major`). This replaces oneDNN's slow transposed-convolution kernel by
    a dense convolution.
    """
    if convt.kernel_size != (4, 4) or convt.stride != (2, 2) or convt.padding != (1, 1):
        raise ValueError("sub-pixel folding needs ConvTranspose2d(k=4, s=2, p=1)")
    scale, shift = _bn_scale_shift(bn)
    w = convt.weight.detach() * scale[None, :, None, None]  # (in, out, 4, 4)
    c_in, c_out = w.shape[:2]
    w3 = torch.zeros(c_out, 2, 2, c_in, 3, 3, dtype=w.dtype, device=w.device)
    for (a, dy), kh in _SUBPIXEL_TAP.items():
        for (b, dx), kw in _SUBPIXEL_TAP.items():
            w3[:, a, b, :, dy + 1, dx + 1] = w[:, :, kh, kw].T
    bias = (convt.bias.detach() * scale + shift).detach()
    if phase_major:
        return w3.permute(1, 2, 0, 3, 4, 5).reshape(4 * c_out, c_in, 3, 3), bias.repeat(4)
    return w3.reshape(4 * c_out, c_in, 3, 3), bias.repeat_interleave(4)


def shuffle_phase_major(y: torch.Tensor) -> torch.Tensor:
    """``pixel_shuffle(·, 2)`` for a ``channels_last`` tensor in phase-major channel order.

    Args:
        y: ``(B, 4C, H, W)`` in ``channels_last`` memory, channel ``(2a + b) * C + c``.

    Returns:
        ``(B, C, 2H, 2W)`` in ``channels_last`` memory, cell ``(2i + a, 2j + b)`` of channel c.
    """
    bsz, c4, h, w = y.shape
    c = c4 // 4
    t = y.permute(0, 2, 3, 1).reshape(bsz, h, w, 2, 2, c).permute(0, 1, 3, 2, 4, 5)
    return t.reshape(bsz, 2 * h, 2 * w, c).permute(0, 3, 1, 2)


# For Conv2d(k=4, s=2, p=1) on a grid stored as 2x2 phases (pixel_shuffle channel order), fine
# kernel row kh reads phase a at coarse offset dy: _PHASE_TAP[(a, dy)] = kh.
_PHASE_TAP = {(1, -1): 0, (0, 0): 1, (1, 0): 2, (0, 1): 3}


def fold_conv_phase(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> tuple[torch.Tensor, torch.Tensor]:
    """``bn(Conv(k4, s2, p1)(pixel_shuffle(p, 2)))`` as ``conv3x3(p, W, b, padding=1)``.

    Lets the downstream conv branch read the occupancy net's last layer in its sub-pixel
    (phase) layout, so that the 32x32 grids are never shuffled. Exact, zero padding included.
    """
    if conv.kernel_size != (4, 4) or conv.stride != (2, 2) or conv.padding != (1, 1):
        raise ValueError("phase folding needs Conv2d(k=4, s=2, p=1)")
    w, bias = fold_conv(conv, bn)  # (out, in, 4, 4)
    c_out, c_in = w.shape[:2]
    w3 = torch.zeros(c_out, c_in, 2, 2, 3, 3, dtype=w.dtype, device=w.device)
    for (a, dy), kh in _PHASE_TAP.items():
        for (b, dx), kw in _PHASE_TAP.items():
            w3[:, :, a, b, dy + 1, dx + 1] = w[:, :, kh, kw]
    return w3.reshape(c_out, 4 * c_in, 3, 3), bias


class FastSurrogateNet(nn.Module):
    """Inference-only, BatchNorm-folded copy of a surrogate network (eval-mode semantics).

    Built from trained eager networks by :meth:`from_eager`; it is a snapshot, so rebuild it after
    every training round. It computes the same function as ``pred(x, occ(x))`` (or ``mlp(x)``)
    with both nets in eval mode, up to floating point error:

    - every ``Linear/Conv/ConvT -> BatchNorm`` pair becomes one affine layer;
    - ``ConvT(k4, s1, p0)`` on the 1x1 input image is a ``Linear(d, 16 * C1)``;
    - the ``ConvT(k4, s2, p1)`` layers are sub-pixel 3x3 convolutions + a pixel shuffle
      (:func:`fold_convT_subpixel`, :func:`shuffle_phase_major` in ``channels_last``);
      oneDNN's transposed convolution is several times slower;
    - convolution + (Leaky)ReLU run as one fused oneDNN call when no gradient is needed;
    - the last occupancy layer stays in its 2x2-phase layout and the first downstream
      convolution is re-indexed to read phases (:func:`fold_conv_phase`), so the 32x32 grids
      are never shuffled;
    - with several grids in ``channels_last`` layout, the per-grid log-sum-exp is a contiguous
      max, one exp pass and a tiny GEMM against a grid-indicator matrix (strided per-grid
      reductions are slow on CPU);
    - the last downstream convolution (4x4 -> 1x1) is a ``Linear``;
    - the convolution stacks optionally run in ``bfloat16`` and/or ``channels_last`` (oneDNN /
      AMX kernels); the log-softmax and all fully connected layers run in ``dtype`` (float32,
      or float64 for gradient checks).

    Rows are independent (no batch statistics), so batched Jacobians are exact per row.
    bfloat16 is about 2x faster on AMX CPUs but, on trained models, moves the outputs by
    ~1e-2 to 1e-1 (`benchmarks/surrogate_speed.py`), i.e. by more than an archive cell; the
    surrogate config therefore defaults to float32.

    Args:
        kind: ``"occupancy"`` or ``"mlp"``.
        params: Folded ``(weight, bias)`` tensors, see :meth:`from_eager`.
        dtype: dtype of the fully connected layers and the log-softmax (float32, or float64
            for exact gradient checks).
        conv_dtype: dtype of the convolutions (``torch.bfloat16``, or None = ``dtype``).
        channels_last: Run the convolutions in ``torch.channels_last`` memory format.
        leaky_slope: Negative slope of the conv branch's LeakyReLUs.
    """

    def __init__(
        self,
        *,
        kind: str,
        params: dict[str, Any],
        dtype: torch.dtype = torch.float32,
        conv_dtype: torch.dtype | None = None,
        channels_last: bool = False,
        leaky_slope: float = 0.01,
    ):
        super().__init__()
        if kind not in ("occupancy", "mlp"):
            raise ValueError(f"unknown kind {kind!r}")
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be float32 or float64, got {dtype}")
        self.kind = kind
        self.dtype = dtype
        self.conv_dtype = dtype if conv_dtype is None or kind != "occupancy" else conv_dtype
        self.channels_last = bool(channels_last) and kind == "occupancy"
        self.leaky_slope = float(leaky_slope)
        self._counts: dict[str, int] = {}
        self._register("sol", params["sol"], conv=False)
        self._register("fused", params["fused"], conv=False)
        self._register("head", [params["head"]], conv=False)
        if kind == "occupancy":
            self.channels = int(params["channels"])
            self.h1 = int(params["h1"])
            self._register("occ_in", [params["occ_in"]], conv=False)
            self._register("occ_up", params["occ_up"], conv=True)
            self._register("occ_last", [params["occ_last"]], conv=True)
            self._register("conv_first", [params["conv_first"]], conv=True)
            self._register("conv", params["conv"], conv=True)
            self._register("conv_out", [params["conv_out"]], conv=False)
            self._register_lse_buffers()

    def _register(
        self, name: str, layers: Sequence[tuple[torch.Tensor, torch.Tensor]], *, conv: bool
    ):
        self._counts[name] = len(layers)
        dtype = self.conv_dtype if conv else self.dtype
        for i, (w, b) in enumerate(layers):
            w = w.detach().to(dtype).contiguous()
            if conv and self.channels_last:
                w = w.contiguous(memory_format=torch.channels_last)
            self.register_buffer(f"{name}_w{i}", w)
            self.register_buffer(f"{name}_b{i}", b.detach().to(dtype).contiguous())

    def _register_lse_buffers(self) -> None:
        """Grid-indicator matrix ``(4C * 16 * 16, C)`` in the flattened memory order."""
        c = self.channels
        hw = GRID_SIZE // 2
        ind = torch.zeros(c, 4 * c, hw, hw, dtype=self.dtype)
        ind[torch.arange(4 * c) // 4, torch.arange(4 * c)] = 1.0
        if self.channels_last:  # NHWC: (pixel, channel) with the channel innermost
            gsum = ind.permute(0, 2, 3, 1).reshape(c, -1).T
        else:
            gsum = ind.reshape(c, -1).T
        self.register_buffer("grid_sum", gsum.contiguous())

    def _layers(self, name: str) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [
            (getattr(self, f"{name}_w{i}"), getattr(self, f"{name}_b{i}"))
            for i in range(self._counts[name])
        ]

    @classmethod
    def from_eager(
        cls,
        *,
        occ: OccupancyNet | None,
        pred: PredictNet | MLPNet,
        dtype: torch.dtype = torch.float32,
        conv_dtype: torch.dtype | None = None,
        channels_last: bool = False,
    ) -> FastSurrogateNet:
        """Folds eager networks (with their current running statistics) into a fast net."""
        with torch.no_grad():
            if isinstance(pred, MLPNet):
                params = {
                    "sol": _fold_mlp(pred.layers),
                    "fused": [],
                    "head": fold_linear(pred.head, None),
                }
                return cls(kind="mlp", params=params, dtype=dtype)
            if occ is None:
                raise ValueError("PredictNet needs its OccupancyNet")
            o = list(occ.layers)
            scale, shift = _bn_scale_shift(o[1])
            w = o[0].weight.detach() * scale[None, :, None, None]  # (d, h1, 4, 4)
            d, h1 = w.shape[:2]
            bias = (o[0].bias * scale + shift).detach()
            if channels_last:  # output feature (4i + j) * h1 + c: already NHWC, no copy
                occ_in = (w.permute(0, 2, 3, 1).reshape(d, 16 * h1).T.contiguous(), bias.repeat(16))
            else:  # output feature 16 c + 4i + j: NCHW
                occ_in = (w.reshape(d, h1 * 16).T.contiguous(), bias.repeat_interleave(16))
            c = list(pred.conv_layers)
            w_out, b_out = fold_conv(c[9], c[10])
            params = {
                "channels": occ.channels,
                "h1": h1,
                "occ_in": occ_in,
                "occ_up": [
                    fold_convT_subpixel(o[3], o[4], phase_major=channels_last),
                    fold_convT_subpixel(o[6], o[7], phase_major=channels_last),
                ],
                "occ_last": fold_convT_subpixel(o[9], o[10]),
                "conv_first": fold_conv_phase(c[0], c[1]),
                "conv": [fold_conv(c[3], c[4]), fold_conv(c[6], c[7])],
                "conv_out": (w_out.reshape(w_out.shape[0], -1), b_out),
                "sol": _fold_mlp(pred.solution_layers),
                "fused": _fold_mlp(pred.fused_layers),
                "head": fold_linear(pred.head, None),
            }
        return cls(
            kind="occupancy",
            params=params,
            dtype=dtype,
            conv_dtype=conv_dtype,
            channels_last=channels_last,
            leaky_slope=c[2].negative_slope,
        )

    # -------------------------------------------------------------------------------- forward

    def _conv(self, x: torch.Tensor, w, b, *, stride: int, padding: int, act: str | None):
        """Convolution + activation; one fused oneDNN call when inference-only (no autograd)."""
        if (
            _FUSED_CONV
            and not torch.is_grad_enabled()
            and x.device.type == "cpu"
            and x.dtype in (torch.float32, torch.bfloat16)
        ):
            attr, scalars = ("none", []) if act is None else (act, [])
            if act == "leaky_relu":
                scalars = [self.leaky_slope]
            return torch.ops.mkldnn._convolution_pointwise(
                x, w, b, [padding] * 2, [stride] * 2, [1, 1], 1, attr, scalars, ""
            )
        y = F.conv2d(x, w, b, stride=stride, padding=padding)
        if act == "relu":
            return F.relu(y)
        if act == "leaky_relu":
            return F.leaky_relu(y, self.leaky_slope)
        return y

    def _flat(self, t: torch.Tensor) -> torch.Tensor:
        """``(B, C, H, W)`` -> ``(B, C*H*W)`` view in memory order (NHWC or NCHW)."""
        if self.channels_last:
            return t.permute(0, 2, 3, 1).reshape(t.shape[0], -1)
        return t.reshape(t.shape[0], -1)

    def _unflat(self, t: torch.Tensor, shape: torch.Size) -> torch.Tensor:
        b, c, h, w = shape
        if self.channels_last:
            return t.view(b, h, w, c).permute(0, 3, 1, 2)
        return t.view(b, c, h, w)

    def _logits(self, x: torch.Tensor) -> torch.Tensor:
        """Occupancy logits in phase layout ``(B, 4C, 16, 16)`` (conv dtype / memory format).

        Channel ``4c + 2a + b`` at ``(i, j)`` is cell ``(2i + a, 2j + b)`` of grid ``c``.
        """
        ((w, b),) = self._layers("occ_in")
        h = F.relu(F.linear(x, w, b)).to(self.conv_dtype)
        if self.channels_last:
            h = h.view(-1, 4, 4, self.h1).permute(0, 3, 1, 2)
        else:
            h = h.view(-1, self.h1, 4, 4)
        for w, b in self._layers("occ_up"):
            h = self._conv(h, w, b, stride=1, padding=1, act="relu")
            h = shuffle_phase_major(h) if self.channels_last else F.pixel_shuffle(h, 2)
        ((w, b),) = self._layers("occ_last")
        return self._conv(h, w, b, stride=1, padding=1, act=None)

    def _grid_lse(self, z: torch.Tensor, *, branch_free: bool | None = None) -> torch.Tensor:
        """Per-grid log-sum-exp ``(B, C)`` of phase-layout logits (in ``self.dtype``).

        The sums are taken against the maximum over all grids of a row; when one grid lies far
        below the other one's maximum (float32 underflow, a sum below 1e-30) the whole batch
        takes the exact per-grid :func:`torch.logsumexp` instead. On the CPU that is a branch on
        the data. ``branch_free`` (the default off the CPU, where reading the flag would
        synchronize the host with the device) computes both forms and picks with
        :func:`torch.where`: the same choice and the same values, and no NaN gradient from
        the unpicked form.
        """
        zf = self._flat(z).to(self.dtype)
        m = zf.amax(dim=1, keepdim=True)
        s = torch.sub(zf, m).exp_() @ self.grid_sum
        if self.channels == 1:
            return m + torch.log(s)
        if branch_free is None:
            branch_free = z.device.type != "cpu"
        under = (s < 1e-30).any()
        if not branch_free:
            return self._exact_grid_lse(z) if bool(under) else m + torch.log(s)
        # clamp_min leaves every sum of a batch without underflow as it is.
        return torch.where(under, self._exact_grid_lse(z), m + torch.log(s.clamp_min(1e-30)))

    def _exact_grid_lse(self, z: torch.Tensor) -> torch.Tensor:
        """Per-grid log-sum-exp ``(B, C)`` by :func:`torch.logsumexp` (strided, slower)."""
        return torch.logsumexp(z.to(self.dtype).contiguous().view(z.shape[0], self.channels, -1), 2)

    def _log_occupancy(self, z: torch.Tensor) -> torch.Tensor:
        """Log-softmax of each grid of phase-layout logits; same shape, dtype and layout as z."""
        bsz, c4, hh, ww = z.shape
        if not self.channels_last or self.channels == 1:
            # Each grid is one contiguous block of memory (NCHW, or NHWC with a single grid).
            flat = self._flat(z).to(self.dtype).view(bsz, self.channels, -1)
            g = torch.log_softmax(flat, dim=2).to(z.dtype)
            return self._unflat(g.view(bsz, -1), z.shape)
        lse = self._grid_lse(z).repeat_interleave(4, dim=1)
        return (z.to(self.dtype) - lse[:, :, None, None]).to(z.dtype)

    def occupancy(self, x: torch.Tensor) -> torch.Tensor:
        """Log-occupancy grids ``(B, C, 32, 32)`` (``self.dtype``), like ``OccupancyNet.forward``."""
        if self.kind != "occupancy":
            raise ValueError("the mlp surrogate has no occupancy stage")
        g = self._log_occupancy(self._logits(x.to(self.dtype)))
        return F.pixel_shuffle(g.to(self.dtype).contiguous(), 2).contiguous()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Predicts ``(B, 1 + M)`` = ``[objective / N, m1, ..., mM]`` for θ ``(B, d)`` (``self.dtype``)."""
        x = x.to(self.dtype)
        h = x
        for w, b in self._layers("sol"):
            h = F.relu(F.linear(h, w, b))
        if self.kind == "occupancy":
            g = self._log_occupancy(self._logits(x))
            ((w, b),) = self._layers("conv_first")
            g = self._conv(g, w, b, stride=1, padding=1, act="leaky_relu")
            for w, b in self._layers("conv"):
                g = self._conv(g, w, b, stride=2, padding=1, act="leaky_relu")
            ((w, b),) = self._layers("conv_out")
            g = g.to(self.dtype).contiguous().reshape(g.shape[0], -1)
            g = F.leaky_relu(F.linear(g, w, b), self.leaky_slope)
            h = torch.cat([h, g], dim=1)
        for w, b in self._layers("fused"):
            h = F.relu(F.linear(h, w, b))
        ((w, b),) = self._layers("head")
        return F.linear(h, w, b)


def _has_fused_conv() -> bool:
    """Whether oneDNN's fused ``conv + pointwise`` inference op is usable in this torch build."""
    try:
        op = torch.ops.mkldnn._convolution_pointwise
        x = torch.ones(1, 1, 3, 3)
        y = op(x, torch.ones(1, 1, 3, 3), torch.zeros(1), [1, 1], [1, 1], [1, 1], 1, "relu", [], "")
        return bool(torch.is_tensor(y) and y.shape == (1, 1, 3, 3) and float(y[0, 0, 1, 1]) == 9.0)
    except Exception:  # noqa: BLE001 - optional fast path
        return False


_FUSED_CONV = torch.backends.mkldnn.is_available() and _has_fused_conv()


def _fold_mlp(seq: nn.Sequential) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """Folds ``Linear -> BN -> ReLU`` blocks of :func:`_mlp` into affine layers."""
    mods = list(seq)
    return [fold_linear(mods[i], mods[i + 1]) for i in range(0, len(mods), 3)]
