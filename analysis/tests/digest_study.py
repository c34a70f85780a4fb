"""The small study that ``test_digest.py`` rebuilds from its committed digests.

``data/digest_study/`` holds a ``paper --realisations 2`` study of the small cases of
``test_paper.py`` (30 x 60 mm, h = 5 mm; the single flaw at 0 and 90 degrees, the double
flaw at 90; 10 runs): its cases (``cases/``), the digests of its runs as ``python -m
fdem_analysis digest`` copies them (``digests/``), and what the report built from the full
run folders wrote (``built/``: ``REPORT.md``, ``study.json`` and each sweep's ``sweep.nc``,
the data of its figures; the ``*_ensemble.nc`` are statistics of the ``sweep.nc``).
Rebuilding from ``digests/`` must give the same.

Made again (the solver runs, about half a minute on 2 cores) when the report's text, the
solver's bits or the mesher change on purpose::

    .venv/bin/python analysis/tests/digest_study.py
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "digest_study"
REPO = HERE.parents[1]
#: The files of ``built/`` (under the study folder), beside each sweep's ``sweep.nc``.
BUILT = ("REPORT.md", "study.json")
#: The sweep folders of the study.
SWEEPS = ("calibration/ucs", "calibration/brazilian", "single_flaw", "double_flaw")
#: The ``paper`` options of the study (the rebuild gives the same).
PAPER = ["--dpi", "50", "paper", "--realisations", "2"]


def paper_command(out: Path, cases: Path, *more: str) -> list[str]:
    return [sys.executable, "-m", "fdem_analysis", *PAPER[:2], PAPER[2], "-o", str(out),
            "--cases", str(cases), *PAPER[3:], *more]


def make(dst: Path = DATA) -> None:
    sys.path.insert(0, str(HERE))
    from test_paper import fdem_binary, small_cases

    if dst.exists():
        shutil.rmtree(dst)
    cases = small_cases(dst / "cases", single=[0, 90], double=[90])
    with tempfile.TemporaryDirectory(prefix="digest-study-") as tmp:
        full = Path(tmp) / "full"
        env_cmd = paper_command(full, cases, "--workers", "2", "--fdem", str(fdem_binary()))
        subprocess.run(env_cmd, check=True, cwd=REPO)
        subprocess.run([sys.executable, "-m", "fdem_analysis", "digest", str(full), "--to",
                        str(dst / "digests")], check=True, cwd=REPO)
        built = dst / "built"
        built.mkdir(parents=True)
        for name in BUILT:
            shutil.copy2(full / name, built / name)
        for s in SWEEPS:
            (built / s).mkdir(parents=True, exist_ok=True)
            shutil.copy2(full / s / "sweep.nc", built / s / "sweep.nc")


if __name__ == "__main__":
    make()
