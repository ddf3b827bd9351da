"""The layers of sasgen, read from its imports: ``sasgen.config`` is a leaf, and the packages
import one another without a cycle.

The graph is built from the source (``ast``), not by importing it. Its rule:

* A node is a subpackage or a top-level module of ``sasgen`` (``sasgen.domains``,
  ``sasgen.run``, ...); ``sasgen/__init__.py`` is the node ``sasgen``. A module belongs to the
  node of its first two name parts (``sasgen.domains.collab.domain`` to ``sasgen.domains``).
* Every ``import`` and ``from ... import`` statement is an edge from its module's node to the
  imported module's node, wherever it stands: at module level, inside a function (a lazy
  import), or under ``if TYPE_CHECKING:``. A lazy import still ties the two packages
  together, so it counts. Relative imports are resolved; ``from m import n`` counts as an
  import of ``m.n`` (so ``from sasgen import config`` is an edge to ``sasgen.config``, and
  ``from sasgen import __version__`` one to the root ``sasgen``).
* Dotted paths written as strings (a YAML ``_target_``, the algorithm registry's
  ``module:Class`` names) are data, not edges.
* Edges inside one node are not drawn.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, module: str) -> list[tuple[int, str]]:
    """``(line, imported module)`` of every import statement of ``path`` (any depth)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - (node.level - 1)]
                base = ".".join(parts + ([base] if base else []))
            found += [(node.lineno, f"{base}.{a.name}" if base else a.name) for a in node.names]
    return found


def _node(module: str, root: Path, top: str) -> str | None:
    """The graph node of ``module``, ``None`` outside the package."""
    parts = module.split(".")
    if parts[0] != top:
        return None
    if len(parts) == 1:
        return top
    sub = root / top / parts[1]
    if sub.is_dir() or sub.with_suffix(".py").is_file():
        return f"{top}.{parts[1]}"
    return top  # ``from sasgen import __version__``: a name of the root package


def import_edges(root: Path, top: str = "sasgen") -> dict[tuple[str, str], list[str]]:
    """``(from node, to node)`` -> ``"<file>:<line> imports <module>"`` of the package ``top``
    under ``root``, by the rule of the module docstring."""
    edges: dict[tuple[str, str], list[str]] = defaultdict(list)
    for path in sorted((root / top).rglob("*.py")):
        module = _module_name(path, root)
        src = _node(module, root, top)
        for line, target in _imports(path, module):
            dst = _node(target, root, top)
            if dst is None or dst == src:
                continue
            edges[(src, dst)].append(f"{path.relative_to(root).as_posix()}:{line} imports {target}")
    return dict(edges)


def cycles(edges: dict[tuple[str, str], list[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    graph: dict[str, set[str]] = defaultdict(set)
    for a, b in edges:
        graph[a].add(b)
        graph.setdefault(b, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _explain(edges: dict[tuple[str, str], list[str]], comp: list[str]) -> list[str]:
    return [f"{a} -> {b}: {edges[(a, b)][0]}" for (a, b) in sorted(edges)
            if a in comp and b in comp]


def test_config_imports_no_other_sasgen_package():
    """``sasgen.config`` (schemas, ConfigError, plain value checks) is the lowest layer: none
    of its modules imports another sasgen package or module, lazily or not; the coordinator
    that needs the plugins is ``sasgen.assembly``."""
    offenders = [f"{a} -> {b}: {where}" for (a, b), lines in sorted(import_edges(ROOT).items())
                 if a == "sasgen.config" for where in lines]
    assert offenders == []


def test_the_packages_of_sasgen_import_one_another_without_a_cycle():
    edges = import_edges(ROOT)
    assert ("sasgen.run", "sasgen.assembly") in edges  # the graph is not empty
    assert [_explain(edges, comp) for comp in cycles(edges)] == []


def test_the_scan_finds_lazy_relative_and_type_checking_imports(tmp_path):
    """The scan is not blind: a cycle through a lazy, a relative and a TYPE_CHECKING import is
    found, a string is not an import, and the root package's names are not its modules."""
    pkg = tmp_path / "pkg"
    (pkg / "low").mkdir(parents=True)
    (pkg / "__init__.py").write_text("__version__ = '1'\n")
    (pkg / "low" / "__init__.py").write_text("from .errors import Error\n")
    (pkg / "low" / "errors.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from pkg.top import Thing\n"
        "class Error(Exception):\n"
        "    def f(self):\n"
        "        from ..mid import helper\n"
        "        return 'pkg.top:Thing'\n")
    (pkg / "mid.py").write_text("from pkg import __version__\nfrom pkg.low import Error\n")
    (pkg / "top.py").write_text("import pkg.mid\n")
    edges = import_edges(tmp_path, "pkg")
    assert sorted(edges) == [("pkg.low", "pkg.mid"), ("pkg.low", "pkg.top"),
                             ("pkg.mid", "pkg"), ("pkg.mid", "pkg.low"), ("pkg.top", "pkg.mid")]
    assert edges[("pkg.low", "pkg.mid")] == ["pkg/low/errors.py:6 imports pkg.mid.helper"]
    assert edges[("pkg.mid", "pkg")] == ["pkg/mid.py:1 imports pkg.__version__"]
    assert cycles(edges) == [["pkg.low", "pkg.mid", "pkg.top"]]
