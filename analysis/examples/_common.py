"""What the example masters share: where the FMU is, its command-line options, the
parameters it takes, and the tests on its outputs.

Not an example itself. Importing it puts the ``analysis/`` folder of this checkout first
on ``sys.path``, so that ``import fdem_analysis`` finds the package next to the examples
whether or not it is installed.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

EXAMPLES = Path(__file__).resolve().parent
ANALYSIS = EXAMPLES.parent
REPO = ANALYSIS.parent
if str(ANALYSIS) not in sys.path:
    sys.path.insert(0, str(ANALYSIS))

#: The FMI 2.0 FMU that ``scripts/pack-fmu.sh`` writes; the FMI 3.0 one lies next to it.
DEFAULT_FMU = REPO / "target" / "fmu" / "FdemSpecimen.fmu"
FMI3_SUFFIX = "-fmi3"

#: Exit codes of the examples.
EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


class MissingFmuError(FileNotFoundError):
    """No FMU at the path given."""


def missing_fmpy() -> str | None:
    """Why the example's FMI master cannot run: fmpy, the extra ``fmu`` of the analysis
    package, is not installed (the message says how to install it); None when it is."""
    from fdem_analysis.core.optional import MissingExtraError, need

    try:
        need("fmpy", "the example's FMI master")
    except MissingExtraError as e:
        return str(e)
    return None


def fmu_path(path: str | os.PathLike | None = None, fmi3: bool = False) -> Path:
    """The FMU to load: ``path`` (default ``target/fmu/FdemSpecimen.fmu`` of the
    repository) or, with ``fmi3``, its FMI 3.0 sibling ``FdemSpecimen-fmi3.fmu``.

    Raises :class:`MissingFmuError` (with the command that builds it) if it is missing.
    """
    p = Path(path) if path is not None else DEFAULT_FMU
    if fmi3 and not p.stem.endswith(FMI3_SUFFIX):
        p = p.with_name(p.stem + FMI3_SUFFIX + p.suffix)
    if not p.is_file():
        raise MissingFmuError(
            f"no FMU at {p}: build and pack it with scripts/pack-fmu.sh "
            f"(it writes target/fmu/FdemSpecimen.fmu and FdemSpecimen-fmi3.fmu)"
        )
    return p


def add_fmu_arguments(p: argparse.ArgumentParser, step: float = 1e-5) -> None:
    """The options every example has: the FMU, its version and its parameters."""
    g = p.add_argument_group("FMU")
    g.add_argument("--fmu", type=Path, default=None,
                   help=f"the FMI 2.0 FMU; --fmi3 takes the {FMI3_SUFFIX}.fmu next to it "
                        f"[default: {DEFAULT_FMU.relative_to(REPO)} in the repository]")
    g.add_argument("--fmi3", action="store_true", help="use the FMI 3.0 FMU")
    g.add_argument("--case", default="ucs",
                   help="FMU parameter case: a shipped case (ucs, brazilian) or the path "
                        "of a case file [default: ucs]")
    g.add_argument("--element-size", type=float, default=2.5e-3,
                   help="FMU parameter element_size [m]; 0 = the case's 1 mm "
                        "[default: 2.5e-3]")
    g.add_argument("--threads", type=int, default=0,
                   help="FMU parameter threads; 0 = all cores [default: 0]")
    g.add_argument("--overwrite", action="store_true",
                   help="FMU parameter overwrite: replace the result.nc and summary.json "
                        "of an earlier run in the output folder (without it, such a folder "
                        "is refused)")
    g.add_argument("--step", type=float, default=step,
                   help=f"communication step [s] [default: {step:g}]")


def check_arguments(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse values the FMU would refuse, with the option's name."""
    if not args.step > 0:
        p.error(f"--step must be > 0, got {args.step}")
    if not args.element_size >= 0:
        p.error(f"--element-size must be >= 0, got {args.element_size}")
    if args.threads < 0:
        p.error(f"--threads must be >= 0, got {args.threads}")


def parameters(args: argparse.Namespace, output_dir: Path | None = None) -> dict[str, Any]:
    """The FMU's parameters (name -> value) from the common options."""
    case = args.case
    if "/" in case or case.endswith(".toml"):
        case = str(Path(case).resolve())  # the FMU resolves paths from its own cwd
    values: dict[str, Any] = {
        "case": case,
        "element_size": float(args.element_size),
        "threads": int(args.threads),
    }
    if output_dir is not None:
        values["output_dir"] = str(Path(output_dir).resolve())
        values["overwrite"] = bool(getattr(args, "overwrite", False))
    return values


#: the files the FMU writes into its output_dir
RUN_FILES = ("result.nc", "summary.json")


def refuse_overwrite(args: argparse.Namespace, *output_dirs: Path) -> str | None:
    """The message refusing to run when one of ``output_dirs`` holds a run's files and
    ``--overwrite`` is not given (the FMU would refuse too, at its initialisation); else
    ``None``."""
    if getattr(args, "overwrite", False):
        return None
    for d in output_dirs:
        found = [f for f in RUN_FILES if (Path(d) / f).exists()]
        if found:
            return (f"{d} already holds the files of a run ({', '.join(found)}); they are "
                    "not overwritten: pass --overwrite to replace them, or choose another "
                    "--out")
    return None


def n_steps(stop_time: float, step: float) -> int:
    """Number of communication steps of ``step`` to ``stop_time`` (the last one lands
    on ``stop_time``)."""
    return max(1, int(np.ceil(stop_time / step - 1e-9)))


def stop_when_failed(output_names: Sequence[str]) -> Callable[[float, Any], bool]:
    """An fmpy ``step_finished`` callback that ends the simulation once the ``failed``
    output is true.

    fmpy calls ``step_finished(time, recorder)`` after each communication step, once the
    recorder has sampled the outputs at ``time`` (``recorder.rows[-1]``); returning False
    ends the loop, and ``simulate_fmu`` then terminates the FMU as at the stop time.
    """
    if "failed" not in output_names:
        raise ValueError("record the failed output to stop on it")
    column: list[int] = []

    def step_finished(time: float, recorder: Any) -> bool:
        if not column:
            column.append([c[0] for c in recorder.cols].index("failed"))
        return not bool(recorder.rows[-1][column[0]])

    return step_finished


def constant_inputs(**values: float) -> dict[str, float]:
    """Start values (name -> value) that hold the inputs ``values`` for the whole run.

    A constant input is best given to ``simulate_fmu`` as a start value, not as an input
    signal: fmpy 0.3.32 cannot apply a one-row signal to discrete inputs (its
    ``Input.interpolate`` returns the table unflattened: "only 0-dimensional arrays can
    be converted to Python scalars"), and it interpolates a two-row signal of continuous
    inputs, which is not exact (0.1 becomes 0.09999999999999999 at some points).
    """
    return {n: float(x) for n, x in values.items()}


def write_csv(path: Path, result: np.ndarray) -> Path:
    """Write a structured array (fmpy's result) as CSV, floats with 17 significant digits
    so that they read back exactly."""
    names = list(result.dtype.names or ())
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in result:
            w.writerow([_cell(row[n]) for n in names])
    return path


def _cell(x: Any) -> str:
    if isinstance(x, (bool, np.bool_)):
        return str(int(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return repr(float(x))


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by :func:`write_csv` (or the servo history) as float arrays."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    return {n: np.array([float(r[i]) for r in body]) for i, n in enumerate(head)}


def mpa(x: float) -> str:
    """A stress [Pa] in MPa, for messages."""
    return f"{x / 1e6:.2f} MPa"
