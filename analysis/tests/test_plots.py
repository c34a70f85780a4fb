"""Every figure renders from real result files to a sensible PNG."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread

from fdem_analysis import open_result
from fdem_analysis.plot import plots

SINGLE: dict[str, Callable[..., Figure]] = {
    "stress_strain": plots.stress_strain,
    "crack_counts": plots.crack_counts,
    "fracture_broken": lambda ds: plots.fracture_pattern(ds, threshold=1.0),
    "fracture_damaged_at_peak": lambda ds: plots.fracture_pattern(ds, "peak_stress", 0.1),
    "fracture_a_side_scaled": lambda ds: plots.fracture_pattern(ds, -1, side="a", scale=20),
    "damage_progression": plots.damage_progression,
    "damage_progression_chosen": lambda ds: plots.damage_progression(ds, [0, "end"]),
    "energies": plots.energies,
    "events_map": plots.events_map,
}


def check_png(path: Path, min_bytes: int = 10_000) -> None:
    """A PNG of more than ``min_bytes`` with sane pixel dimensions."""
    assert path.stat().st_size > min_bytes, path.stat().st_size
    img = imread(path)
    h, w = img.shape[:2]
    assert 300 <= w <= 8000 and 300 <= h <= 8000, (w, h)


@pytest.mark.parametrize("name", sorted(SINGLE))
def test_single_run_figure(result_path: Path, tmp_path: Path, name: str) -> None:
    with open_result(result_path) as ds:
        fig = SINGLE[name](ds)
    out = plots.save(fig, tmp_path / f"{name}.png", dpi=100)
    check_png(out)


def test_progression_frames_are_event_frames(result_path: Path) -> None:
    with open_result(result_path) as ds:
        frames = plots.progression_frames(ds)
        assert frames == sorted(set(frames)) and len(frames) >= 2
        assert frames[-1] == ds.sizes["time"] - 1


def test_compare_figures(run_dirs: dict[str, Path], tmp_path: Path) -> None:
    datasets = [open_result(d / "result.nc") for d in run_dirs.values()]
    try:
        labels = list(run_dirs)
        for name, draw in (("peak", plots.peak_vs_flaw_angle),
                           ("overlay", plots.stress_strain_overlay)):
            check_png(plots.save(draw(datasets, labels), tmp_path / f"{name}.png"))
        with pytest.raises(ValueError):
            plots.peak_vs_flaw_angle(datasets, labels[:1])
    finally:
        for ds in datasets:
            ds.close()


def test_flaw_angle_label(run_dirs: dict[str, Path]) -> None:
    expect = {"brazilian": "intact", "flaw45": "45\u00b0 flaw", "flaw75": "75\u00b0 flaw"}
    for name, d in run_dirs.items():
        with open_result(d / "result.nc") as ds:
            assert plots.flaw_angle_label(ds) == expect[name]
