"""Surrogate networks: occupancy predictor, downstream predictor and the MLP ablation.

The paper's surrogate (App. B, Fig. 6) predicts in two stages (`docs/surrogate.md` §2.1, §2.2):

1. :class:`OccupancyNet` treats the solution θ as a ``1 x 1`` image with ``C_in = solution_dim``
   channels and expands it with transposed convolutions into ``C`` occupancy grids of
   ``32 x 32`` cells, returned as per-channel log-probabilities (log_softmax over 1024 cells).
2. :class:`PredictNet` maps θ and the predicted log-occupancy to ``[objective / N, m1, ..., mM]``
   (the objective and every final-archive measure of the domain: ``1 + M`` outputs, 3 for the
   paper's domains), with a convolutional branch over the grids and a fully connected branch
   over θ, fused either *late* (collaboration ``PredictNet``) or *early* (teleoperation
   ``SAPredictNet``).

:class:`MLPNet` is the no-occupancy ablation (θ -> objective and measures only). The inference
compiler of these nets (BatchNorm folding, sub-pixel convolutions) is
:mod:`sasgen.surrogates.fast_infer`.

Layer sizes come from the ``architecture`` block of the surrogate config; the paper's are in
``conf/surrogate/occupancy.yaml`` and ``conf/surrogate/mlp.yaml`` (no defaults here).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

__all__ = [
    "GRID_SIZE",
    "NUM_OUTPUTS",
    "PAPER_MEASURES",
    "outputs_for",
    "OccupancyNet",
    "PredictNet",
    "MLPNet",
    "resolve_fusion",
]

GRID_SIZE = 32
"""Side length of the occupancy grids (`docs/surrogate.md` §4)."""

PAPER_MEASURES = 2
"""Final-archive measures of the paper's two domains."""

NUM_OUTPUTS = 1 + PAPER_MEASURES
"""Downstream outputs of the paper's domains: ``[objective / N, m1, m2]`` (`docs/surrogate.md`
§2.2); the default of the nets' ``num_outputs``. A domain with ``M`` measures gets
``outputs_for(M)`` = ``1 + M``."""


def outputs_for(num_measures: int) -> int:
    """Outputs of the downstream net for ``num_measures`` final-archive measures: ``1 + M``
    (the normalized objective, then the measures in the domain's order).

    Raises:
        ValueError: ``num_measures`` below 1 (a domain's final archive has at least one).
    """
    m = int(num_measures)
    if m < 1:
        raise ValueError(f"the surrogate needs at least one measure, got {num_measures!r}")
    return 1 + m


def resolve_fusion(fusion: str, occupancy_channels: int) -> str:
    """Resolves the fusion style of :class:`PredictNet`.

    ``"auto"`` picks the paper's choice per domain (`docs/surrogate.md` §2.2): one occupancy channel
    (teleoperation, ``SAPredictNet``) -> ``"early"``; two channels (collaboration,
    ``PredictNet``) -> ``"late"``.

    Args:
        fusion: ``"auto"``, ``"early"`` or ``"late"``.
        occupancy_channels: Number of occupancy grids.

    Returns:
        ``"early"`` or ``"late"``.
    """
    if fusion == "auto":
        return "early" if occupancy_channels == 1 else "late"
    if fusion not in ("early", "late"):
        raise ValueError(f"fusion must be 'auto', 'early' or 'late', got {fusion!r}")
    return fusion


def _mlp(widths: Sequence[int], in_dim: int) -> tuple[nn.Sequential, int]:
    """``Linear -> BatchNorm1d -> ReLU`` blocks (App. B); returns the stack and its out width."""
    layers: list[nn.Module] = []
    for width in widths:
        layers += [nn.Linear(in_dim, int(width)), nn.BatchNorm1d(int(width)), nn.ReLU()]
        in_dim = int(width)
    return nn.Sequential(*layers), in_dim


class OccupancyNet(nn.Module):
    """Deconvolutional occupancy predictor (`docs/surrogate.md` §2.1).

    ``ConvT(d->32, k4, s1, p0)`` 1->4, ``ConvT(32->16, k4, s2, p1)`` 4->8,
    ``ConvT(16->8, k4, s2, p1)`` 8->16, ``ConvT(8->C, k4, s2, p1)`` 16->32, each followed by
    BatchNorm2d and (except the last) ReLU; then log_softmax over the 1024 cells of every channel.

    Args:
        solution_dim: Input channels ``C_in`` (length of θ).
        channels: Output channels ``C`` (occupancy grids: 1 teleop, 2 collaboration).
        hidden: Channels of the three hidden transposed convolutions.
    """

    def __init__(self, *, solution_dim: int, channels: int, hidden: Sequence[int]):
        super().__init__()
        if len(hidden) != 3:
            raise ValueError("OccupancyNet needs exactly 3 hidden widths (1->4->8->16->32)")
        self.solution_dim = int(solution_dim)
        self.channels = int(channels)
        h1, h2, h3 = (int(h) for h in hidden)
        self.layers = nn.Sequential(
            nn.ConvTranspose2d(self.solution_dim, h1, 4, 1, 0),
            nn.BatchNorm2d(h1),
            nn.ReLU(),
            nn.ConvTranspose2d(h1, h2, 4, 2, 1),
            nn.BatchNorm2d(h2),
            nn.ReLU(),
            nn.ConvTranspose2d(h2, h3, 4, 2, 1),
            nn.BatchNorm2d(h3),
            nn.ReLU(),
            nn.ConvTranspose2d(h3, self.channels, 4, 2, 1),
            nn.BatchNorm2d(self.channels),
        )

    @classmethod
    def from_config(
        cls, cfg: Mapping[str, Any], *, solution_dim: int, channels: int
    ) -> OccupancyNet:
        """Builds the net from the ``architecture.occupancy`` config block (``hidden``)."""
        return cls(solution_dim=solution_dim, channels=channels, hidden=list(cfg["hidden"]))

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        """Pre-softmax grids ``(B, C, 32, 32)`` for solutions ``x`` of shape ``(B, d)``."""
        return self.layers(x.reshape(-1, self.solution_dim, 1, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Log-probabilities ``(B, C, 32, 32)``; ``exp`` sums to 1 over each channel's cells."""
        z = self.logits(x)
        b = z.shape[0]
        z = F.log_softmax(z.reshape(b, self.channels, GRID_SIZE * GRID_SIZE), dim=2)
        return z.reshape(b, self.channels, GRID_SIZE, GRID_SIZE)


class PredictNet(nn.Module):
    """Downstream predictor of ``[objective / N, m1, ..., mM]`` (`docs/surrogate.md` §2.2).

    Conv branch over the predicted LOG-occupancy: ``Conv(C->16)`` 32->16, ``Conv(16->32)`` 16->8,
    ``Conv(32->64)`` 8->4 (k4, s2, p1) and ``Conv(64->128, k4, s1, p0)`` 4->1, each with
    BatchNorm2d and LeakyReLU(0.01) -> 128 features. FC branch over θ: ``Linear -> BN -> ReLU``
    blocks.

    - ``fusion="late"`` (collaboration ``PredictNet``): θ -> 128 -> 256 -> 128, concat with the
      conv features (256) -> ``Linear(256, 1 + M)``.
    - ``fusion="early"`` (teleoperation ``SAPredictNet``): θ -> 128, concat with the conv
      features (256) -> 256 -> 128 -> ``Linear(128, 1 + M)``.

    Only the head's width depends on the number of measures ``M``; both fusions take any
    ``M >= 1`` (the paper's domains: ``M = 2``, ``Linear(·, 3)``).

    Args:
        solution_dim: Length of θ.
        channels: Occupancy channels ``C``.
        fusion: ``"early"`` or ``"late"`` (resolve ``"auto"`` with :func:`resolve_fusion`).
        conv_channels: Output channels of the four convolutions (the last = conv features).
        solution_hidden: Widths of the θ branch before the fusion.
        fused_hidden: Widths after the concatenation, before the linear head.
        leaky_slope: Negative slope of the LeakyReLUs.
        num_outputs: Width of the head, ``1 + M`` (:func:`outputs_for`); default
            :data:`NUM_OUTPUTS` (the paper's two measures).
    """

    def __init__(
        self,
        *,
        solution_dim: int,
        channels: int,
        fusion: str,
        conv_channels: Sequence[int],
        solution_hidden: Sequence[int],
        fused_hidden: Sequence[int],
        leaky_slope: float,
        num_outputs: int = NUM_OUTPUTS,
    ):
        super().__init__()
        fusion = resolve_fusion(fusion, channels)
        if len(conv_channels) != 4:
            raise ValueError("PredictNet needs exactly 4 conv widths (32->16->8->4->1)")
        if int(num_outputs) < 2:
            raise ValueError(f"num_outputs must be >= 2 (objective + measures), got {num_outputs}")
        self.solution_dim = int(solution_dim)
        self.channels = int(channels)
        self.fusion = fusion
        self.num_outputs = int(num_outputs)

        conv: list[nn.Module] = []
        in_ch = self.channels
        specs = [(4, 2, 1), (4, 2, 1), (4, 2, 1), (4, 1, 0)]
        for out_ch, (k, s, p) in zip(conv_channels, specs):
            conv += [
                nn.Conv2d(in_ch, int(out_ch), k, s, p),
                nn.BatchNorm2d(int(out_ch)),
                nn.LeakyReLU(leaky_slope),
            ]
            in_ch = int(out_ch)
        self.conv_layers = nn.Sequential(*conv)
        self.conv_features = in_ch

        self.solution_layers, sol_feats = _mlp(solution_hidden, self.solution_dim)
        self.fused_layers, fused_feats = _mlp(fused_hidden, sol_feats + self.conv_features)
        self.head = nn.Linear(fused_feats, self.num_outputs)

    @classmethod
    def from_config(
        cls, cfg: Mapping[str, Any], *, solution_dim: int, channels: int,
        num_outputs: int = NUM_OUTPUTS,
    ) -> PredictNet:
        """Builds the net from the ``architecture.predictor`` config block.

        The block holds ``fusion`` (auto | early | late), ``conv_channels``, ``leaky_slope`` and
        one sub-block per fusion style (``early`` / ``late``) with ``solution_hidden`` and
        ``fused_hidden``; the resolved style's sub-block is used.
        """
        fusion = resolve_fusion(str(cfg["fusion"]), channels)
        sub = cfg[fusion]
        return cls(
            solution_dim=solution_dim,
            channels=channels,
            fusion=fusion,
            conv_channels=list(cfg["conv_channels"]),
            solution_hidden=list(sub["solution_hidden"]),
            fused_hidden=list(sub["fused_hidden"]),
            leaky_slope=float(cfg["leaky_slope"]),
            num_outputs=num_outputs,
        )

    def forward(self, x: torch.Tensor, occupancy: torch.Tensor) -> torch.Tensor:
        """Predicts ``(B, 1 + M)`` from θ ``(B, d)`` and log-occupancy ``(B, C, 32, 32)``."""
        b = x.shape[0]
        grid = occupancy.reshape(b, self.channels, GRID_SIZE, GRID_SIZE)
        conv = self.conv_layers(grid).reshape(b, self.conv_features)
        feats = torch.cat([self.solution_layers(x), conv], dim=1)
        return self.head(self.fused_layers(feats))


class MLPNet(nn.Module):
    """No-occupancy ablation: θ -> ``[objective / N, m1, ..., mM]`` (`docs/surrogate.md` §2.3).

    The reference's ``occ_input=False`` network: θ -> 128 -> 256 -> 256 -> 256 -> 128
    (``Linear -> BN -> ReLU``) -> ``Linear(128, 1 + M)`` (``Linear(128, 3)`` for the paper's
    domains).

    Args:
        solution_dim: Length of θ.
        hidden: Hidden widths.
        num_outputs: Width of the head, ``1 + M`` (:func:`outputs_for`); default
            :data:`NUM_OUTPUTS`.
    """

    def __init__(self, *, solution_dim: int, hidden: Sequence[int],
                 num_outputs: int = NUM_OUTPUTS):
        super().__init__()
        if int(num_outputs) < 2:
            raise ValueError(f"num_outputs must be >= 2 (objective + measures), got {num_outputs}")
        self.solution_dim = int(solution_dim)
        self.num_outputs = int(num_outputs)
        self.layers, feats = _mlp(hidden, self.solution_dim)
        self.head = nn.Linear(feats, self.num_outputs)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], *, solution_dim: int,
                    num_outputs: int = NUM_OUTPUTS) -> MLPNet:
        """Builds the net from the ``architecture.mlp`` config block (``hidden``)."""
        return cls(solution_dim=solution_dim, hidden=list(cfg["hidden"]),
                   num_outputs=num_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Predicts ``(B, 1 + M)`` from θ ``(B, d)``."""
        return self.head(self.layers(x))
