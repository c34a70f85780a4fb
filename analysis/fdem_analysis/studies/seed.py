"""The seed paper's numbers, as its text quotes them (``../shared/design/study.md``), the
tolerances of the verdicts on its statements, and the form of a statement tested on our
numbers (:class:`Check`, :func:`verdict`), which both reports and the coalescence over a
sweep use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

SEED_UCS_SIM = 212.1e6  #: Fig. 4, text: UCS simulated [Pa]
SEED_UCS_EXP = 209e6  #: Fig. 4, text: UCS measured by Lee & Jeon [Pa]
SEED_BD_SIM = 9.9e6  #: Fig. 5, text: Brazilian tensile strength simulated [Pa]
SEED_BD_EXP = 9.2e6  #: Fig. 5, text: measured [Pa]
SEED_E = 55e9  #: Table 1: Young's modulus [Pa]
#: Table 1's material (Hwangdeung granite), as case keys of ``[material]``: the report says
#: which of the cases' values are Table 1's and which are ours (calibrated or chosen).
SEED_TABLE1 = {"youngs_modulus": 55e9, "poissons_ratio": 0.15, "tensile_strength": 9.2e6,
               "cohesion": 55.4e6, "friction_angle_deg": 35.0}
SEED_DOUBLE_HIGH = 90e6  #: Fig. 22, text: double-flaw peak at alpha = 60-90 [Pa]
SEED_SINGLE_0 = 90e6  #: text: the single flaw at alpha = 0 has the same peak [Pa]
SEED_FAIL_STRAIN = 0.002  #: Fig. 21, text: catastrophic failure near 0.2 % strain

#: Tolerances of the verdicts (stated in the report).
TOL_VALUE = 0.15  #: a quoted value is matched within 15 %
#: calibration within 5 % of the seed's simulated value or of the experiment it was
#: calibrated to (HOSS is itself +1.5 % / +7.6 % off the measured UCS / Brazilian)
TOL_CALIBRATION = 0.05
TOL_STRAIN = 0.25  #: "near 0.2 %" = within 25 % of 0.2 %


def brazilian_strength(summary: dict[str, Any] | None) -> float | None:
    """The Brazilian strength of a run's summary: the tensile strength at crack
    initiation where the summary has one (the flattened disc's, Wang et al. 2004), else
    the peak's 2P/(pi D)."""
    if summary is None:
        return None
    t = summary.get("initiation_tensile_strength_pa")
    return t if t is not None else summary.get("tensile_strength_pa")


@dataclass
class Check:
    """One statement of the seed, tested on our numbers."""

    statement: str
    source: str
    measured: str
    rule: str
    verdict: str  # "agrees", "partly", "differs", "n/a"
    why: str = ""


def verdict(ok: bool | None, partly: bool = False) -> str:
    """The verdict word of a rule: "agrees" when it holds, "partly" (when ``partly``) or
    "differs" when not, "n/a" when it cannot be tested (``None``)."""
    if ok is None:
        return "n/a"
    return "agrees" if ok else ("partly" if partly else "differs")


__all__ = ["Check", "SEED_BD_EXP", "SEED_BD_SIM", "SEED_DOUBLE_HIGH", "SEED_E",
           "SEED_FAIL_STRAIN", "SEED_SINGLE_0", "SEED_TABLE1", "SEED_UCS_EXP", "SEED_UCS_SIM",
           "TOL_CALIBRATION", "TOL_STRAIN", "TOL_VALUE", "brazilian_strength", "verdict"]
