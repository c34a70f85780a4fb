"""The module graph of ``fdem_analysis`` is a stack, as ``tests/suite/layers.rs`` holds the
Rust crate's: no module imports one that imports it back (directly or around a circle),
no sub-package imports one above it (``core`` < ``plot`` < ``fracture`` < ``sweeps`` <
``studies`` < the command line: ``cli``, ``__main__`` and the package's own
``__init__``), and so no circle of sub-packages either.

The graph is read from the source with :mod:`ast`: every ``import`` and ``from ...
import`` of the package, at module level and inside functions, relative or absolute,
each reduced to the deepest module it names (``from . import plots`` is an arrow to
``plot.plots``, ``from ..core.io import open_result`` one to ``core.io``). Three more
rules hold the rooms apart:

* a module imports the package's modules at its top, never inside a function (an import
  inside a function is how a circle hides); inside functions go only the optional heavy
  dependencies (:data:`OPTIONAL`), which never go at the top, so that the package
  imports without them;
* no private name (``_x``) is imported from another module or used as an attribute of
  another module (``plots._colours``): it is made public where it belongs, or moved.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "fdem_analysis"
#: The sub-packages from the bottom up; the modules directly in the package (the command
#: line) are the top layer.
LAYERS = ("core", "plot", "fracture", "sweeps", "studies", "cli")
#: Optional dependencies (the extras of ``pyproject.toml``) and the heavy ones that come
#: with them: imported only inside the functions that use them.
OPTIONAL = ("dask", "distributed", "dask_jobqueue", "yaml", "fmpy", "vtk", "vtkmodules",
            "geopandas", "shapely", "pyogrio", "fractopo", "xugrid", "pythonfmu",
            "libcosimpy")


@dataclass(frozen=True)
class Import:
    """One arrow: ``source`` imports ``target`` (a module of the package) at ``line``."""

    source: str
    target: str
    line: int
    names: tuple[str, ...]  # the names a ``from`` import takes from ``target``
    in_function: bool


@dataclass
class Package:
    """The modules of a package (dotted name -> file) and every import in them."""

    modules: dict[str, Path]
    imports: list[Import]
    #: (module, line, text) of every use of another module's private attribute
    private_attributes: list[tuple[str, int, str]]
    #: (module, line, name) of every optional dependency imported at module level
    optional_at_top: list[tuple[str, int, str]]


def module_names(root: Path) -> dict[str, Path]:
    """Dotted name -> file of every module under ``root`` (a package folder)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _deepest(name: str, known: dict[str, Path]) -> str | None:
    """The deepest module of ``known`` that the dotted ``name`` lies in."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        head = ".".join(parts[:k])
        if head in known:
            return head
    return None


def _function_nodes(tree: ast.Module) -> set[int]:
    """The ids of the nodes inside a function (or a lambda), and of those under ``if
    TYPE_CHECKING:`` (for the type checker only: never run)."""
    inside: set[int] = set()
    for fn in ast.walk(tree):
        typing_only = isinstance(fn, ast.If) and "TYPE_CHECKING" in ast.unparse(fn.test)
        if typing_only or isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for n in ast.walk(fn):
                if n is not fn:
                    inside.add(id(n))
    return inside


def read_package(root: Path) -> Package:
    """The import graph of the package in the folder ``root``, read from its source."""
    known = module_names(root)
    top = root.name
    pkg = Package(known, [], [], [])
    for name, path in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        inside = _function_nodes(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        bound: dict[str, str] = {}  # a local name -> the package's module bound to it
        for node in ast.walk(tree):
            in_fn = id(node) in inside
            if isinstance(node, ast.Import):
                for a in node.names:
                    first = a.name.split(".")[0]
                    if first in OPTIONAL and not in_fn:
                        pkg.optional_at_top.append((name, node.lineno, a.name))
                    target = _deepest(a.name, known) if first == top else None
                    if target is not None:
                        pkg.imports.append(Import(name, target, node.lineno, (), in_fn))
                        bound[a.asname or first] = target if a.asname else top
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[:len(base) - (node.level - 1)]
                    full = ".".join(base + ([node.module] if node.module else []))
                else:
                    full = node.module or ""
                    if full.split(".")[0] in OPTIONAL and not in_fn:
                        pkg.optional_at_top.append((name, node.lineno, full))
                if full.split(".")[0] != top:
                    continue
                for a in node.names:
                    sub = f"{full}.{a.name}"
                    if sub in known:  # `from . import plots`: the module itself
                        pkg.imports.append(Import(name, sub, node.lineno, (), in_fn))
                        bound[a.asname or a.name] = sub
                    elif (target := _deepest(full, known)) is not None:
                        pkg.imports.append(Import(name, target, node.lineno, (a.name,),
                                                  in_fn))
        for node in ast.walk(tree):  # `plots._colours`: another module's private name
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and bound.get(node.value.id, name) != name and _private(node.attr)):
                pkg.private_attributes.append((name, node.lineno,
                                               f"{node.value.id}.{node.attr}"))
    return pkg


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def layer(module: str) -> str:
    """The layer of a module: its sub-package, or ``cli`` for the package's own modules."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else "cli"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A circle of ``graph`` (node -> the nodes it points to) as a path that ends where it
    starts, or None; self-loops do not count."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph.get(n, ())):
            if m == n:
                continue
            if state.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        path.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One circle (as :func:`find_cycle` gives it) in each group of nodes that reach each
    other (a strongly connected component of more than one node)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups: list[set[str]] = []

    def connect(n: str) -> None:  # Tarjan's algorithm
        index[n] = low[n] = len(index)
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if m not in index:
                connect(m)
                low[n] = min(low[n], low[m])
            elif m in stack:
                low[n] = min(low[n], index[m])
        if low[n] == index[n]:
            group = set()
            while True:
                m = stack.pop()
                group.add(m)
                if m == n:
                    break
            if len(group) > 1:
                groups.append(group)

    for n in sorted(set(graph) | {m for ms in graph.values() for m in ms}):
        if n not in index:
            connect(n)
    out = []
    for group in sorted(groups, key=min):
        sub = {n: {m for m in graph.get(n, ()) if m in group} for n in group}
        found = find_cycle(sub)
        if found:
            out.append(found)
    return out


def problems(pkg: Package, layers: tuple[str, ...] = LAYERS) -> list[str]:
    """Every breach of the rules, each naming the modules (and the circle's path)."""
    out = []
    rank = {name: k for k, name in enumerate(layers)}
    graph: dict[str, set[str]] = {}
    subs: dict[str, set[str]] = {}
    for i in pkg.imports:
        if i.source == i.target:
            continue
        graph.setdefault(i.source, set()).add(i.target)
        a, b = layer(i.source), layer(i.target)
        subs.setdefault(a, set()).add(b)
        where = f"{i.source} (line {i.line})"
        if rank.get(a, len(layers)) < rank.get(b, len(layers)):
            out.append(f"{where} imports {i.target}: {a} is below {b} "
                       f"({' < '.join(layers)})")
        if i.in_function:
            out.append(f"{where} imports {i.target} inside a function: the package's "
                       "modules are imported at the top")
        for n in i.names:
            if _private(n):
                out.append(f"{where} imports the private name {n} of {i.target}")
    for module, line, text in pkg.private_attributes:
        out.append(f"{module} (line {line}) uses the private name {text} of another module")
    for module, line, dep in pkg.optional_at_top:
        out.append(f"{module} (line {line}) imports the optional {dep} at module level")
    for cycle in cycles(graph):
        out.append("a circle of modules: " + " -> ".join(cycle))
    for cycle in cycles(subs):
        out.append("a circle of sub-packages: " + " -> ".join(cycle))
    return out


def test_the_package_is_a_stack_of_layers() -> None:
    pkg = read_package(PACKAGE)
    # the graph was read: the layers are there and import each other downwards
    assert {layer(m) for m in pkg.modules} == set(LAYERS), sorted(pkg.modules)
    assert any(i.source == "fdem_analysis.plot.plots" and i.target == "fdem_analysis.core.io"
               for i in pkg.imports)
    assert any(i.source == "fdem_analysis.cli" and i.target == "fdem_analysis.plot.plots"
               for i in pkg.imports)
    found = problems(pkg)
    assert not found, "\n".join(found)


def test_every_extra_is_an_optional_dependency_here() -> None:
    """The optional dependencies of :mod:`fdem_analysis.core.optional` (each with its
    extra) are among those this test keeps out of the modules' tops."""
    from fdem_analysis.core.optional import EXTRA

    assert set(EXTRA) <= set(OPTIONAL), sorted(set(EXTRA) - set(OPTIONAL))


def test_every_sub_package_says_what_it_may_import() -> None:
    """Each sub-package's ``__init__`` says what lives there and what it may import."""
    for sub in LAYERS[:-1]:
        doc = ast.get_docstring(ast.parse((PACKAGE / sub / "__init__.py").read_text()))
        assert doc and "May import" in doc, sub


def _plant(root: Path, files: dict[str, str]) -> Path:
    pkg = root / "fdem_analysis"
    for rel, text in files.items():
        path = pkg / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for sub in LAYERS[:-1]:
        (pkg / sub).mkdir(exist_ok=True)
        (pkg / sub / "__init__.py").touch()
    (pkg / "__init__.py").touch()
    return pkg


def test_the_detector_finds_what_is_planted(tmp_path: Path) -> None:
    """A package with a circle hidden in a function, an upward arrow, a private import, a
    private attribute and an optional dependency at the top: each is found, by name."""
    pkg = _plant(tmp_path, {
        "core/io.py": "def f():\n    from ..plot import plots\n    return plots\n",
        "plot/plots.py": "from ..core import io\nfrom ..core.io import _hidden\n"
                         "import dask\n",
        "fracture/a.py": "from .b import x\n",
        "fracture/b.py": "import fdem_analysis.fracture.a as a\nx = a._y\n",
        "studies/s.py": "def g():\n    import dask\n    from ..plot import plots\n",
    })
    found = problems(read_package(pkg))
    text = "\n".join(found)
    assert ("fdem_analysis.core.io (line 2) imports fdem_analysis.plot.plots: core is below "
            "plot") in text, text
    assert "inside a function" in text and "fdem_analysis.studies.s (line 3)" in text
    assert "imports the private name _hidden of fdem_analysis.core.io" in text
    assert "uses the private name a._y" in text
    assert "fdem_analysis.plot.plots (line 3) imports the optional dask" in text
    # dask inside a function is allowed
    assert "fdem_analysis.studies.s (line 2)" not in text
    assert ("a circle of modules: fdem_analysis.core.io -> fdem_analysis.plot.plots -> "
            "fdem_analysis.core.io") in text
    assert "a circle of sub-packages: core -> plot -> core" in text
    assert ("a circle of modules: fdem_analysis.fracture.a -> fdem_analysis.fracture.b -> "
            "fdem_analysis.fracture.a") in text, text


def test_find_cycle_on_a_synthetic_graph() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"a"}}) is None  # a module's own name is not a circle
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"x": {"a"}, "a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
    two = {"a": {"b"}, "b": {"a", "c"}, "c": {"d"}, "d": {"c"}}
    assert cycles(two) == [["a", "b", "a"], ["c", "d", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}}) == []
