"""Where scenarios are evaluated: in process or on Dask distributed (`ecosystem.md` §6).

Algorithms only see :class:`Evaluator`; they never know where scenarios run.
"""

from sasgen.eval.base import Evaluator, build_evaluator
from sasgen.eval.local import SerialEvaluator

__all__ = ["Evaluator", "SerialEvaluator", "build_evaluator"]
