"""Experiment tracking behind a small interface with pluggable sinks.

The algorithm code talks to a :class:`Tracker`; only :mod:`sasgen.tracking.mlflow_sink`
imports mlflow (lazily).
"""

from sasgen.tracking.base import JsonlSink, MemorySink, Sink, Tracker
from sasgen.tracking.progress import Progress
from sasgen.tracking.sinks import PARENT_RUN_ENV, build_sinks

__all__ = ["JsonlSink", "MemorySink", "PARENT_RUN_ENV", "Progress", "Sink", "Tracker",
           "build_sinks"]
