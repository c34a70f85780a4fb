"""Sweeps of ``fdem run``: the sweep file and the runner on dask.distributed
(:mod:`.sweep`), its SLURM cluster (:mod:`.slurm`, dask-jobqueue), and ``sweep.nc``, the
runs combined (:mod:`.sweepdata`). dask is imported only where a sweep runs (the extra
``sweep``).

May import :mod:`fdem_analysis.core`, :mod:`fdem_analysis.plot` and
:mod:`fdem_analysis.fracture`.
"""
