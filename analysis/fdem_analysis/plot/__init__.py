"""The figures: one run's (:mod:`.plots`: stress-strain, fracture pattern, damage
progression, crack counts, energies, events; the cross-run comparisons), a sweep's
(:mod:`.sweepplots`, with the intervals of an ensemble of meshes), and a frame as
ParaView shows it (:mod:`.paraview`, VTK).

May import :mod:`fdem_analysis.core` only.
"""
