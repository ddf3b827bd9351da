"""QD building blocks on top of pyribs: archives, emitters, downsampling (`docs/algorithms.md` §4, §6.1)."""

from sasgen.qd.archives import archive_metrics, make_archive, make_scheduler_archive
from sasgen.qd.emitters import UniformRandomEmitter

__all__ = ["archive_metrics", "make_archive", "make_scheduler_archive", "UniformRandomEmitter"]
