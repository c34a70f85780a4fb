"""The core: reading ``result.nc`` (:mod:`.io`), the run summary recomputed from its
series (:mod:`.summary`), the statistics and verdict rules of an ensemble of meshes
(:mod:`.ensemble`), and where this checkout is (:mod:`.repo`).

May import nothing of the package (the lowest layer): numpy, xarray and scipy only.
"""
