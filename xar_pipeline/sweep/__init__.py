"""``xar sweep``: one manifest over many seeds and settings, each run a Ray task on this
machine or a cluster, and the figures aggregated across seeds (:mod:`~.run` top to bottom;
:mod:`~.plan` the runs, :mod:`~.tasks` Ray, :mod:`~.aggregate` the figures)."""
