"""Typed configuration schemas (Hydra structured configs) of the framework.

The top level, the surrogate, the evaluator and tracking are typed here (string choices are
enums; so are the choices of the built-in algorithms' settings): a mistyped key or a
wrong-typed value fails when Hydra composes the config. A domain's and an algorithm's settings
are typed by the schema their own class declares (:attr:`sasgen.domains.Domain.settings_schema`,
a subclass of :class:`~sasgen.domains.base.DomainSettings`;
:attr:`sasgen.algorithms.base.SearchAlgorithm.settings_schema`, a subclass of
:class:`~sasgen.algorithms.base.AlgoSettings`) when the config is validated
(:func:`sasgen.assembly.validate`). YAML files under ``conf/`` hold the values (the paper's
settings); every default lives once, either in a schema or in a YAML file.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

__all__ = [
    "ArchiveConfig", "Choice", "Cluster", "Config", "Device", "EvalConfig", "EvalKind",
    "Fusion", "FusionArchitecture", "GradOpt", "InferenceDtype", "Isolation", "JacobianDtype",
    "MLPArchitecture", "MapElitesConfig", "OccupancyArchitecture", "Pipeline",
    "PredictorArchitecture", "Ranker", "RestartRule", "SelectionRule", "SurrogateArchitecture",
    "SurrogateConfig", "SurrogateInference", "SurrogateKind", "SurrogateOptimizer",
    "SurrogateTraining", "TrackingConfig", "ZeroParent", "choice", "register_configs",
]

class Choice(str, enum.Enum):
    """A string choice of the typed config: ``str()`` and f-strings give the value itself."""

    def __str__(self) -> str:
        return self.value



Ranker = Choice("Ranker", {n: n for n in ("imp", "2imp", "obj", "2obj", "rd", "2rd", "nov")})


class SelectionRule(Choice):
    """Parent selection of pyribs' evolution strategy emitters."""

    mu = "mu"
    filter = "filter"


class RestartRule(Choice):
    """Restart rule of pyribs' evolution strategy emitters."""

    basic = "basic"
    no_improvement = "no_improvement"


class ZeroParent(Choice):
    """What a CMA-MAEGA emitter does when no candidate entered the archive (``algo.zero_parent``)."""

    keep = "keep"  # jump to the origin, as pyribs and the paper's runs do
    skip = "skip"  # keep the solution point (a fix, named in the README's deviations)


class Pipeline(Choice):
    """Where the surrogate retrains (``algo.pipeline``; sasgen/algorithms/pipeline.py)."""

    off = "off"  # before the inner loop, on the newest data (the paper)
    process = "process"  # beside the inner loop in a second process, one outer iteration stale
    inline = "inline"  # the same stale schedule in this process (the reference of `process`)


class GradOpt(Choice):
    """Optimizer of the DSAS gradient arborescence."""

    gradient_ascent = "gradient_ascent"
    adam = "adam"


class EvalKind(Choice):
    """Where evaluations run (``eval.kind``)."""

    local = "local"
    dask = "dask"


class Isolation(Choice):
    """Where ``eval=local`` runs scenarios (``eval.isolation``)."""

    process = "process"  # one child process; a scenario that kills it is a counted failure
    none = "none"  # this process; a segfault ends the run


class Cluster(Choice):
    """Who starts the ``eval=dask`` workers (``eval.cluster``; null: a LocalCluster)."""

    slurm = "slurm"  # SLURM jobs, through dask-jobqueue's SLURMCluster


class Device(Choice):
    """Torch device of the surrogate (``device``): ``auto`` = CUDA when available."""

    auto = "auto"
    cpu = "cpu"
    cuda = "cuda"


def choice(value: Any) -> str:
    """The string of a config choice, whether an enum member (typed config) or a plain string."""
    return value.value if isinstance(value, enum.Enum) else str(value)


@dataclasses.dataclass
class ArchiveConfig:
    """A pyribs GridArchive layout. ``learning_rate: null`` = plain elitist archive."""

    dims: List[int] = MISSING
    ranges: List[List[float]] = MISSING
    learning_rate: float | None = None
    threshold_min: float | None = None  # None = -inf (plain archive)


@dataclasses.dataclass
class MapElitesConfig:
    """Domain-dependent MAP-Elites settings (`docs/algorithms.md` §3.5); null = derived from
    the domain's facts (:meth:`sasgen.domains.base.Domain.derive_search_settings`)."""

    x0: Optional[List[float]] = None  # null: the domain's x0
    sigma: Optional[List[float]] = None  # one value (isotropic) or one per dimension
    batch_size: Optional[int] = None  # null: 30


class SurrogateKind(Choice):
    """``surrogate.model``: the paper's two-stage occupancy model or the no-occupancy ablation."""

    occupancy = "occupancy"
    mlp = "mlp"


class Fusion(Choice):
    """Fusion of the downstream predictor's branches; ``auto`` = the paper's per-domain choice
    (early for one occupancy channel, teleoperation; late for two, collaboration)."""

    auto = "auto"
    early = "early"
    late = "late"


class SurrogateOptimizer(Choice):
    adamw = "adamw"  # reference code
    adam = "adam"  # paper text, no weight decay


class InferenceDtype(Choice):
    """Convolution dtype of the inference net; ``auto`` = bfloat16 where supported."""

    auto = "auto"
    bfloat16 = "bfloat16"
    float32 = "float32"
    float64 = "float64"


class JacobianDtype(Choice):
    """Dtype of the differentiable net used for DSAS Jacobians."""

    float32 = "float32"
    float64 = "float64"


@dataclasses.dataclass
class OccupancyArchitecture:
    """Occupancy predictor: channels of the three hidden transposed convolutions."""

    hidden: List[int] = MISSING


@dataclasses.dataclass
class FusionArchitecture:
    """Widths of the solution branch before and of the fused stack after the concatenation."""

    solution_hidden: List[int] = MISSING
    fused_hidden: List[int] = MISSING


@dataclasses.dataclass
class PredictorArchitecture:
    """Downstream predictor; the resolved fusion style's sub-block is used."""

    fusion: Fusion = MISSING
    conv_channels: List[int] = MISSING
    leaky_slope: float = MISSING
    early: FusionArchitecture = dataclasses.field(default_factory=FusionArchitecture)
    late: FusionArchitecture = dataclasses.field(default_factory=FusionArchitecture)


@dataclasses.dataclass
class MLPArchitecture:
    """No-occupancy ablation: hidden widths."""

    hidden: List[int] = MISSING


@dataclasses.dataclass
class SurrogateArchitecture:
    """Layer sizes; the paper's live in ``conf/surrogate/<model>.yaml`` (one block per model)."""

    occupancy: OccupancyArchitecture | None = None
    predictor: PredictorArchitecture | None = None
    mlp: MLPArchitecture | None = None


@dataclasses.dataclass
class SurrogateTraining:
    """Surrogate training (paper App. B): per outer iteration, on the whole dataset."""

    epochs: int = 100  # per network and outer iteration (occ_epochs / pred_epochs override)
    occ_epochs: int | None = None  # None = epochs
    pred_epochs: int | None = None  # None = epochs
    lr: float = 1.0e-4
    occ_lr: float | None = None  # None = lr
    pred_lr: float | None = None  # None = lr
    batch_size: int = 64
    drop_last: bool = True  # datasets smaller than one batch train on one batch of all data
    optimizer: SurrogateOptimizer = SurrogateOptimizer.adamw
    weight_decay: float = 0.01  # AdamW only
    betas: List[float] = dataclasses.field(default_factory=lambda: [0.9, 0.999])
    warm_start: bool = True  # weights + optimizer state persist across outer iterations
    max_loss: float = 1.0e8  # a batch loss above this (or NaN/inf) = divergence -> SurrogateError
    # CPU-setting levers (README, "CPU preset"); the paper's training has both off.
    standardize_targets: bool = False  # learn per-output z-scores of [objective/N, m1, m2]
    min_steps: int = 0  # raise the epochs of a retrain to at least this many optimizer steps
    # A fixed step budget instead of epochs (README, "Fast preset"): every retrain makes
    # exactly `steps` optimizer steps on the predictor and `occ_steps` (null = steps) on the
    # occupancy net, whatever the dataset's size; null = the epoch rule above. Each batch draws
    # `new_share` of its rows from the evaluations added since the last retrain (with
    # replacement), the rest from all the data in shuffled passes.
    steps: int | None = None
    occ_steps: int | None = None
    new_share: float = 0.0
    # Early stopping (README, "Fast preset"; fixed-step rounds only): hold `holdout` of the
    # evaluations added since the last retrain out of this round's batches, check both
    # networks' loss on them every `holdout_every` steps, stop a network after
    # `holdout_patience` checks without a new best, and keep its best weights (the optimizer
    # keeps its last step's state; a checkpoint holds both); `steps` / `occ_steps` are then
    # the caps. 0 = off (every step of the budget is taken).
    holdout: float = 0.0
    holdout_every: int = 20
    holdout_patience: int = 2
    # Exact cheaper layer forms in training (sasgen/surrogates/fast_train.py); false = the
    # modules' own forward (same function, other float rounding).
    fast_layers: bool = True


@dataclasses.dataclass
class SurrogateInference:
    """Surrogate inference in the inner loop."""

    fast: bool = True  # BatchNorm-folded, sub-pixel FastSurrogateNet; false = eager nets
    # float32 is the paper's precision; README, "Surrogate inference precision".
    dtype: InferenceDtype = InferenceDtype.float32
    channels_last: bool = True
    jacobian_dtype: JacobianDtype = JacobianDtype.float32
    num_threads: int | None = None  # torch.set_num_threads; None = torch default
    max_batch: int = 8192  # predict() processes larger inputs in chunks
    # CUDA only: float32 convolutions and matmuls (training and inference) in TensorFloat-32;
    # false = IEEE float32, like the CPU (docs/surrogate.md §2.5).
    tf32: bool = False


@dataclasses.dataclass
class SurrogateConfig:
    """The surrogate of SAS / DSAS (``conf/surrogate/*.yaml``; paper App. B)."""

    name: str = MISSING
    model: SurrogateKind = MISSING
    # Dataset option: all grids of a batch = the first one's (the released code's metadata bug).
    reproduce_metadata_bug: bool = False
    architecture: SurrogateArchitecture = dataclasses.field(default_factory=SurrogateArchitecture)
    training: SurrogateTraining = dataclasses.field(default_factory=SurrogateTraining)
    inference: SurrogateInference = dataclasses.field(default_factory=SurrogateInference)


@dataclasses.dataclass
class EvalConfig:
    """Where evaluations run (`docs/libraries.md` §6)."""

    kind: EvalKind = EvalKind.local
    address: str | None = None  # dask scheduler address; None = LocalCluster
    scheduler_file: str | None = None
    # Dask: workers of a LocalCluster (None = the number of cores); local: child processes
    # (None = the job's thread share)
    n_workers: int | None = None
    chunk_size: int = 16  # solutions per task (measured best on teleop: 16)
    timeout_s: float = 60.0  # per-scenario wall-clock limit
    # eval=local: a scenario past timeout_s runs once more under this many times the limit
    # before it counts as a timeout (0: no retry; docs/extending.md §4.5)
    timeout_retry_factor: float = 4.0
    dashboard: bool = False
    # Interface of the servers sasgen starts (LocalCluster scheduler, workers, dashboard);
    # loopback unless configured otherwise.
    host: str = "127.0.0.1"
    # eval=local only: evaluate in a child process, so that a crashing scenario is a counted
    # failure (process), or in the run's own process (none)
    isolation: Isolation = Isolation.process
    # eval=dask only: slurm = the workers are SLURM jobs (dask_jobqueue.SLURMCluster; the
    # scheduler runs in this process on ``host``), each job ``cores`` single-threaded worker
    # processes in ``memory``, for at most ``walltime``, in partition ``queue`` (null: the
    # cluster's default); the run waits up to ``wait_s`` for all ``jobs * cores`` workers.
    cluster: Cluster | None = None
    jobs: int = 1
    cores: int = 1
    memory: str = "2GB"
    walltime: str = "01:00:00"
    queue: str | None = None
    wait_s: float = 600.0


@dataclasses.dataclass
class TrackingConfig:
    """Experiment tracking (MLflow by default)."""

    enabled: bool = True
    # MLflow's own variable when it is set, else a sqlite file in the launch folder.
    uri: str = "${oc.env:MLFLOW_TRACKING_URI,sqlite:///mlflow.db}"
    experiment: str = "sasgen"
    run_name: str | None = None


@dataclasses.dataclass
class Config:
    """Top-level run configuration."""

    # Typed by the algorithm's own schema (``_target_``'s ``settings_schema``) at validation;
    # open at composition (register_configs), so that ``algo.<key>=`` sets any of its settings.
    algo: Any = dataclasses.field(default_factory=dict)
    # Typed by the domain's own schema (``_target_``'s ``settings_schema``) at validation.
    domain: Any = MISSING
    surrogate: SurrogateConfig | None = None
    eval: EvalConfig = dataclasses.field(default_factory=EvalConfig)
    tracking: TrackingConfig = dataclasses.field(default_factory=TrackingConfig)
    seed: int = 0
    budget: int = 10_000
    device: Device = Device.auto
    progress: bool = True
    resume: str | None = None
    checkpoint: bool = True
    # torch / BLAS / OpenMP threads of this job; null = the CPUs the job has (affinity, cgroup,
    # SLURM, or the sweep launcher's share: sasgen/threads.py, README "Threads").
    threads: int | None = None


def register_configs() -> None:
    """Registers the schemas in Hydra's ConfigStore (called before composition)."""
    import os

    from omegaconf import OmegaConf

    # ${sasgen.pid:} in conf/config.yaml's run / sweep folders: unique per launching process.
    if not OmegaConf.has_resolver("sasgen.pid"):
        OmegaConf.register_new_resolver("sasgen.pid", lambda: os.getpid())
    # Only the top-level schema is stored: it types surrogate, eval and tracking, and
    # no schema shows up as a choice of a config group (``algo=algo_schema``). The algo node
    # is not in struct mode: an algorithm's settings are its class's (typed at validation, where
    # a mistyped key fails naming ``algo.<key>``), so that ``algo.inner_itrs=20`` needs no ``+``
    # where conf/algo/<name>.yaml leaves the setting at its schema's default.
    node = OmegaConf.structured(Config)
    OmegaConf.set_struct(node.algo, False)
    ConfigStore.instance().store(name="config_schema", node=node)


