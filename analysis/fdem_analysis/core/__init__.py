"""The core: reading ``result.nc`` (:mod:`.io`), the run summary recomputed from its
series (:mod:`.summary`), the statistics and verdict rules of an ensemble of meshes
(:mod:`.ensemble`), where this checkout is (:mod:`.repo`), and the optional
dependencies with the extras that install them (:mod:`.optional`).

May import nothing of the package (the lowest layer): numpy, xarray and scipy only.
"""
