"""sasgen: surrogate-assisted generation of human-robot interaction scenarios.

A re-implementation of "Surrogate Assisted Generation of Human-Robot Interaction Scenarios"
(CoRL 2023): DSAS, SAS and the CMA-MAE, MAP-Elites and random-search baselines on the shared
control teleoperation and shared workspace collaboration domains.
"""

__version__ = "0.1.0"
