"""The cracks of one run: the crack graph (:mod:`.crackgraph`), the network's topology
(:mod:`.network`), initiation and coalescence (:mod:`.coalescence`), their figures
(:mod:`.coalescence_plots`), the GeoPackage of the traces (:mod:`.traces`) and the
``coalescence`` command's outputs (:mod:`.command`).

May import :mod:`fdem_analysis.core` and :mod:`fdem_analysis.plot`.
"""
