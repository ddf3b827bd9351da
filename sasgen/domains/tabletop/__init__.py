"""Drawing of the paper's table-top world for the teleoperation and collaboration domains.

The L of tables, the workspace plates and the goal placement regions (:mod:`.layout`), the
top-down figure of an episode (:mod:`.topdown`, paper Fig. 5, Fig. 10) and the PyBullet
TinyRenderer GIF with the MICO arm (:mod:`.animation`). The domains' ``draw_topdown`` and
``animate`` hooks call these; the simulated geometry (the goal regions) lives in
:mod:`sasgen.domains.workspace`. Only the domain-free figure helpers of
:mod:`sasgen.viz.figures` are used from :mod:`sasgen.viz`, which imports nothing from here.
"""
