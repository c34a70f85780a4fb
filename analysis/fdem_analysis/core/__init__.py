"""The core: reading ``result.nc`` (:mod:`.io`), the run summary recomputed from its
series (:mod:`.summary`), the statistics and verdict rules of an ensemble of meshes
(:mod:`.ensemble`), and where this checkout is (:mod:`.repo`).

Imports nothing of the package above it (the lowest layer); numpy, xarray and scipy only.
"""
