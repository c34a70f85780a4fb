"""The studies made of sweeps: the ``sweep`` and ``report-sweep`` commands
(:mod:`.study`), the seed paper's study (:mod:`.paper`) with its reports on one mesh
(:mod:`.report`) and on N meshes (:mod:`.ensemble_report`, with :mod:`.ensemble_data`
and :mod:`.ensemble_coalescence`), their shared parts (:mod:`.skeleton`), the seed's
numbers (:mod:`.seed`) and the coalescence over a sweep (:mod:`.coalescence_study`); the
calibration (:mod:`.calibrate`), the mesh convergence (:mod:`.convergence`) and the mesh
realisations' statistics (:mod:`.meshstats`).

May import every sub-package but the command line (:mod:`fdem_analysis.cli`).
"""
