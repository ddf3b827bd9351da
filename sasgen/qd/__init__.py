"""QD building blocks on top of pyribs: archives, emitters, downsampling (`search.md` §3, §5)."""

from sasgen.qd.archives import archive_metrics, make_archive, make_scheduler_archive
from sasgen.qd.emitters import UniformRandomEmitter

__all__ = ["archive_metrics", "make_archive", "make_scheduler_archive", "UniformRandomEmitter"]
