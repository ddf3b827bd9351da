# Evaluation on this machine (LocalEvaluator). eval.isolation (schema default: process):
# scenarios run in child processes, so a scenario that crashes the simulator (segfault) is a
# counted failure and the run goes on; none: in the run's own process. Other defaults:
# EvalConfig in sasgen/config/schemas.py.
kind: local
