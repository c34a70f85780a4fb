"""The sweep file: what a sweep runs, read and checked, and each run's case.

A *sweep file* (TOML) names a base case and the case keys to vary::

    name = "single_flaw"                 # optional: the sweep's name (default: file stem)
    title = "Single flaw, ..."           # optional: run titles are this + the coordinates
    base = "../single_flaw.toml"         # the base case, relative to the sweep file

    [set]                                # optional: keys set in every run
    "loading.platen_friction" = 0.5

    [axes]                               # the keys to vary; several axes make a grid
    "geometry.flaws[0].angle_deg" = { name = "alpha_deg", values = [0, 15, 30, 45] }
    "loading.platen_velocity" = [0.05, 0.1]   # plain list: dimension named after the key

Any key of the case file can be set or swept: a dotted path with ``[i]`` for the i-th
entry of an array of tables (``geometry.flaws[1].centre``). Each run is the base case with
the keys set (comments kept, ``tomlkit``), written to ``DIR/<run name>/case.toml`` and run
by one ``fdem run`` into that folder. A case file can stand in for a sweep file: one run,
named after the file.
"""

from __future__ import annotations

import copy
import itertools
import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomlkit

from ..core.digest import digest_fields

_KEY_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_-]*)(?:\[(\d+)\])?$")


class SweepError(Exception):
    """A sweep file that cannot be used; the message names the file and the key."""


# --- keys and values ------------------------------------------------------------------


def parse_key(key: str) -> list[str | int]:
    """``"geometry.flaws[0].angle_deg"`` -> ``["geometry", "flaws", 0, "angle_deg"]``."""
    parts: list[str | int] = []
    for piece in key.split("."):
        m = _KEY_PART.match(piece.strip())
        if not m:
            raise ValueError(f"{key!r}: {piece!r} is not a key (name or name[index])")
        parts.append(m.group(1))
        if m.group(2) is not None:
            parts.append(int(m.group(2)))
    return parts


def set_key(doc: Any, key: str, value: Any, comment: str | None = None) -> None:
    """Set ``key`` (see :func:`parse_key`) in the tomlkit document ``doc`` to ``value``,
    with ``comment`` (if given) in place of the old value's comment.

    Tables on the way are created when missing; an array index must exist. Raises
    :class:`KeyError` naming the key when the path does not fit the document.
    """
    parts = parse_key(key)
    if comment is not None and not isinstance(value, dict):
        value = tomlkit.item(value)
        value.comment(comment)
    node = doc
    for k, part in enumerate(parts[:-1]):
        nxt = parts[k + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                have = len(node) if isinstance(node, list) else 0
                raise KeyError(f"{key}: index [{part}] out of range ({have} entries)")
            node = node[part]
            continue
        if not hasattr(node, "__contains__") or not hasattr(node, "__getitem__"):
            raise KeyError(f"{key}: {part!r} is inside a value, not a table")
        if part not in node:
            if isinstance(nxt, int):
                raise KeyError(f"{key}: no array {part!r} in the base case")
            node[part] = tomlkit.table()
        node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise KeyError(f"{key}: index [{last}] out of range")
        node[last] = value
    else:
        if not hasattr(node, "__setitem__") or isinstance(node, list):
            raise KeyError(f"{key}: {last!r} is inside a value, not a table")
        node[last] = value


def get_key(data: Any, key: str) -> Any:
    """The value at ``key`` in plain parsed TOML data (``tomllib``), or ``None``."""
    node = data
    for part in parse_key(key):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def format_value(v: Any) -> str:
    """A short, exact text of an axis value for run names: ``45``, ``0.5``, ``1e-05``."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v.is_integer() and abs(v) < 1e15:
            return str(int(v))
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "x".join(format_value(x) for x in v)
    return str(v)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "-", text).strip("-") or "x"


def default_axis_name(key: str) -> str:
    """The dimension name of an axis without ``name``: the key with ``.``/``[i]`` as ``_``."""
    return re.sub(r"[^A-Za-z0-9_]+", "_", key).strip("_")


# --- sweep definitions ---------------------------------------------------------------


@dataclass(frozen=True)
class Axis:
    """One swept key: the case key, the dimension name and the values."""

    key: str
    name: str
    values: tuple[Any, ...]


@dataclass
class RunSpec:
    """One run of a sweep: its name, coordinates and the full case text."""

    sweep: str
    name: str
    coords: dict[str, Any]
    case_text: str
    out: Path
    #: the figure fields its digest keeps (:func:`fdem_analysis.core.digest.digest_fields`)
    digest: str = "frames"

    @property
    def label(self) -> str:
        return f"{self.sweep}/{self.name}"


@dataclass
class Sweep:
    """A parsed sweep file (or a single case file: no axes, one run)."""

    name: str
    title: str
    source: Path
    base: Path
    base_text: str
    axes: list[Axis] = field(default_factory=list)
    fixed: dict[str, Any] = field(default_factory=dict)
    #: the sweep file's text when it is not ``source``'s (a sweep made in code, e.g.
    #: ``paper --realisations``'s ensembles); kept as the folder's ``sweep.toml``
    text: str | None = None

    def file_text(self) -> str:
        """The text of the sweep file: :attr:`text`, or ``source``'s."""
        return self.text if self.text is not None else self.source.read_text(encoding="utf-8")

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    def points(self) -> list[dict[str, Any]]:
        """The coordinates of every run, the last axis varying fastest."""
        if not self.axes:
            return [{}]
        return [dict(zip((a.name for a in self.axes), combo))
                for combo in itertools.product(*(a.values for a in self.axes))]

    def run_name(self, coords: dict[str, Any]) -> str:
        """``alpha_deg=45`` (``__`` between axes); the sweep's name for a single run."""
        if not coords:
            return _safe(self.name)
        return "__".join(f"{_safe(k)}={_safe(format_value(v))}" for k, v in coords.items())

    def case_text(self, coords: dict[str, Any], element_size: float | None = None) -> str:
        """The case of the run at ``coords``: the base with ``[set]``, the axes' values, the
        element size (if given) and a title naming the coordinates."""
        doc = tomlkit.parse(self.base_text)
        items = list(self.fixed.items())
        items += [(a.key, coords[a.name]) for a in self.axes]
        for key, value in items:
            try:
                set_key(doc, key, copy.deepcopy(value), comment=f"set by sweep {self.name}")
            except (KeyError, ValueError) as e:
                raise SweepError(f"{self.source}: {e.args[0]}") from None
        if element_size is not None:
            set_key(doc, "mesh.element_size", float(element_size),
                    comment="h [m], set by the sweep's --element-size")
        mesh = doc.get("mesh")
        if mesh is not None and isinstance(mesh.get("file"), str):
            # a Gmsh mesh is found from the case file: the run's case.toml lies elsewhere
            found = (Path(self.base).resolve().parent / str(mesh["file"])).resolve()
            set_key(doc, "mesh.file", str(found), comment="the base case's mesh.file, found")
        if coords:
            where = ", ".join(f"{k} = {format_value(v)}" for k, v in coords.items())
            doc["title"] = f"{self.title}, {where}"
        return tomlkit.dumps(doc)

    def runs(self, out: Path, element_size: float | None = None) -> list[RunSpec]:
        """Every run of the sweep, with folders under ``out``."""
        specs = []
        alphas = next((list(a.values) for a in self.axes if a.name == "alpha_deg"), None)
        for coords in self.points():
            name = self.run_name(coords)
            specs.append(RunSpec(self.name, name, coords, self.case_text(coords, element_size),
                                 out / name, digest_fields(coords, alphas)))
        return specs


def parse_axis(source: Path, key: str, spec: Any) -> Axis:
    """One entry of a sweep file's ``[axes]`` (``key = [values]`` or ``key = { name,
    values }``) checked; a :class:`SweepError` naming ``source`` and the key."""
    if isinstance(spec, dict):
        unknown = set(spec) - {"name", "values"}
        if unknown:
            raise SweepError(f"{source}: axes.{key!r}: unknown field(s) {sorted(unknown)}"
                             " (an axis takes name and values)")
        name = spec.get("name", default_axis_name(key))
        values = spec.get("values")
    else:
        name, values = default_axis_name(key), spec
    if not isinstance(values, list) or not values:
        raise SweepError(f"{source}: axes.{key!r}: values must be a non-empty list")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise SweepError(f"{source}: axes.{key!r}: name {name!r} must be an identifier")
    if len({json.dumps(v, sort_keys=True) for v in values}) != len(values):
        raise SweepError(f"{source}: axes.{key!r}: repeated values in {values}")
    try:
        parse_key(key)
    except ValueError as e:
        raise SweepError(f"{source}: axes: {e}") from None
    return Axis(key, name, tuple(values))


def load_sweep(path: Path | str) -> Sweep:
    """Read a sweep file, or a case file (no ``base``: one run of that case).

    Raises :class:`SweepError` naming the file and the field when it cannot be used.
    """
    source = Path(path)
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as e:
        raise SweepError(f"{source}: cannot read: {e.strerror or e}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: not valid TOML: {e}") from None
    if "base" not in data:
        if "material" in data and ("geometry" in data or "file" in data.get("mesh", {})):
            title = data.get("title") if isinstance(data.get("title"), str) else source.stem
            return Sweep(source.stem, title, source, source, text)
        raise SweepError(f"{source}: neither a sweep file (no `base`) nor a case file")
    unknown = set(data) - {"name", "title", "base", "set", "axes"}
    if unknown:
        raise SweepError(f"{source}: unknown key(s) {sorted(unknown)} (a sweep file takes "
                         "name, title, base, [set] and [axes])")
    if not isinstance(data["base"], str):
        raise SweepError(f"{source}: base must be the path of a case file")
    base = (source.parent / data["base"]).resolve()
    try:
        base_text = base.read_text(encoding="utf-8")
        base_data = tomllib.loads(base_text)
    except OSError as e:
        raise SweepError(f"{source}: base {data['base']!r}: cannot read {base}: "
                         f"{e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: base {base}: not valid TOML: {e}") from None
    name = data.get("name", source.stem)
    if not isinstance(name, str) or not name or _safe(name) != name:
        raise SweepError(f"{source}: name {name!r} must be a plain folder name")
    title = data.get("title", base_data.get("title", name))
    axes_t = data.get("axes", {})
    fixed = data.get("set", {})
    if not isinstance(axes_t, dict) or not isinstance(fixed, dict):
        raise SweepError(f"{source}: [axes] and [set] must be tables of \"key\" = value")
    axes = [parse_axis(source, k, v) for k, v in axes_t.items()]
    if len({a.name for a in axes}) != len(axes):
        raise SweepError(f"{source}: two axes share a name: {[a.name for a in axes]}")
    for k in fixed:
        try:
            parse_key(k)
        except ValueError as e:
            raise SweepError(f"{source}: set: {e}") from None
    sweep = Sweep(name, str(title), source, base, base_text, axes, dict(fixed))
    # every run's case must be buildable from the base (keys exist where they must)
    for coords in sweep.points():
        sweep.case_text(coords)
    names = [sweep.run_name(c) for c in sweep.points()]
    if len(set(names)) != len(names):
        raise SweepError(f"{source}: two runs get the same folder name; give the axes "
                         "values that differ in their text")
    return sweep
