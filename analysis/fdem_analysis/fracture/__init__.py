"""The cracks of one run: the crack graph (:mod:`.crackgraph`), the network's topology
(:mod:`.network`), initiation and coalescence (:mod:`.coalescence`), their figures
(:mod:`.coalescence_plots`) and the GeoPackage of the traces (:mod:`.traces`).

May import :mod:`fdem_analysis.core` and :mod:`fdem_analysis.plot`.
"""
