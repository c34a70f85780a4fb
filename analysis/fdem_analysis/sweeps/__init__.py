"""Sweeps of ``fdem run``: the sweep file and its runs (:mod:`.sweepfile`), one run as a
task on a dask worker (:mod:`.task`), the driver on dask.distributed (:mod:`.runner`;
runner -> task -> sweepfile), its SLURM cluster (:mod:`.slurm`, dask-jobqueue), and
``sweep.nc``, the runs combined (:mod:`.sweepdata`). dask is imported only where a sweep
runs (the extra ``sweep``).

May import :mod:`fdem_analysis.core`, :mod:`fdem_analysis.plot` and
:mod:`fdem_analysis.fracture`.
"""
