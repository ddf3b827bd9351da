"""``docs/architecture.md`` §1 (the package map) lists the package as it is on disk, and §1.1
gives the imports between its packages as they are in the code.

The map is a table whose first column names one path per row, in backticks: a module
(``sasgen/run.py``) or a subpackage or folder (``sasgen/report/``). Every module and every
folder under ``sasgen/`` must have a row, except ``__init__.py`` files (their package's row
covers them), ``__pycache__`` and whatever lies under ``sasgen/conf/`` (the YAML config groups,
which the map may name but need not); and every path the map names must exist. The tree is
read when the test runs, so a module that is added, moved or removed fails here until the map
says so.

§1.1's table gives, per package (a subpackage, or a top-level module such as ``run``), the
sasgen packages it imports anywhere in its code (at module level, inside functions, under
``TYPE_CHECKING``); the test reads the imports from the source and compares.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sasgen"
DOC = ROOT / "docs" / "architecture.md"

#: The package map's section: from its heading to the next heading of the same level.
SECTION_RE = re.compile(r"^## 1\. Package map[ \t]*\n(?P<body>.*?)(?=^## |\Z)", re.MULTILINE | re.DOTALL)
#: A path of the package in backticks: ``sasgen/x.py``, ``sasgen/x/`` or ``sasgen/``.
PATH_RE = re.compile(r"`(?P<path>sasgen/[\w./-]*)`")
#: The dependency table: from §1.1's heading to the next heading.
DEPS_RE = re.compile(r"^### 1\.1 Dependencies[ \t]*\n(?P<body>.*?)(?=^#)", re.MULTILINE | re.DOTALL)
#: A package name in backticks.
NAME_RE = re.compile(r"`(?P<name>[\w]+)`")


def map_entries(text: str) -> list[str]:
    """The paths named in the first column of the package map's table rows, in order."""
    section = SECTION_RE.search(text)
    assert section, "docs/architecture.md has no section '## 1. Package map'"
    entries = []
    for line in section.group("body").splitlines():
        if not line.startswith("|") or re.match(r"^\|[\s:|-]+\|?\s*$", line):
            continue  # not a row, or the header's separator
        first = line.split("|")[1]
        entries += [m.group("path") for m in PATH_RE.finditer(first)]
    return entries


def _normal(path: str) -> str:
    return path.rstrip("/")


def _has_files(folder: Path) -> bool:
    """Whether ``folder`` holds a file outside ``__pycache__`` (a folder left behind by a move,
    holding only bytecode, is not part of the package)."""
    return any(p.is_file() and "__pycache__" not in p.relative_to(folder).parts
               for p in folder.rglob("*"))


def package_tree() -> set[str]:
    """Every module and folder of ``sasgen/`` that the map must list, as ``sasgen/...`` paths."""
    out = set()
    for p in PACKAGE.rglob("*"):
        rel = p.relative_to(ROOT)
        parts = rel.parts
        if "__pycache__" in parts or parts[:2] == ("sasgen", "conf"):
            continue
        if p.is_dir() and _has_files(p):
            out.add(rel.as_posix())
        elif p.is_file() and p.suffix == ".py" and p.name != "__init__.py":
            out.add(rel.as_posix())
    return out


def test_parser_reads_the_map():
    text = """# x

## 1. Package map

| module | owns |
|---|---|
| `sasgen/run.py` | one run (see `sasgen/threads.py`) |
| `sasgen/report/` | reports |
| not a path | - |

## 2. Next

| `sasgen/elsewhere.py` | not in the map |
"""
    assert map_entries(text) == ["sasgen/run.py", "sasgen/report/"]


def test_package_map_lists_every_module_and_subpackage():
    entries = map_entries(DOC.read_text(encoding="utf-8"))
    assert len(entries) > 20, "the package map's table was not found or not parsed"
    named = [_normal(e) for e in entries]
    duplicates = sorted({e for e in named if named.count(e) > 1})
    missing = sorted(package_tree() - set(named))
    absent = sorted(e for e in entries if not (ROOT / e).exists()
                    or (e.endswith("/") and not (ROOT / e).is_dir()))
    problems = [f"not in the map: {p}" for p in missing]
    problems += [f"named by the map but not in the package: {p}" for p in absent]
    problems += [f"named twice: {p}" for p in duplicates]
    assert not problems, ("docs/architecture.md §1 does not match sasgen/ (add a row per module "
                          "or folder, drop the rows of removed ones):\n" + "\n".join(problems))


def _unit(path: Path) -> str:
    """The package a source file belongs to: its subpackage, its own name for a top-level
    module, ``sasgen`` for the root ``__init__.py``."""
    parts = path.relative_to(PACKAGE).parts
    if len(parts) == 1:
        return "sasgen" if parts[0] == "__init__.py" else path.stem
    return parts[0]


def _target(name: str) -> str:
    """The package an imported ``sasgen...`` name belongs to."""
    parts = name.split(".")
    if len(parts) == 1:
        return "sasgen"
    first = parts[1]
    if (PACKAGE / first).is_dir() or (PACKAGE / f"{first}.py").is_file():
        return first
    return "sasgen"  # a name of the root __init__ (``from sasgen import __version__``)


def package_imports() -> dict[str, set[str]]:
    """Package -> the other sasgen packages its code imports, read from the source."""
    out: dict[str, set[str]] = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        rel = p.relative_to(PACKAGE).parts
        if "__pycache__" in rel or rel[0] == "conf":
            continue
        unit = _unit(p)
        module = ".".join(("sasgen",) + p.relative_to(PACKAGE).with_suffix("").parts)
        if p.name == "__init__.py":
            module = module.rsplit(".", 1)[0]
        package = module if p.name == "__init__.py" else module.rsplit(".", 1)[0]
        names: list[str] = []
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"), filename=str(p))):
            if isinstance(node, ast.Import):
                names += [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(anchor + ([node.module] if node.module else []))
                if base == "sasgen":
                    names += [f"sasgen.{a.name}" for a in node.names]
                else:
                    names.append(base)
        targets = {_target(n) for n in names if n == "sasgen" or n.startswith("sasgen.")}
        out.setdefault(unit, set()).update(targets - {unit})
    return out


def documented_imports(text: str) -> dict[str, set[str]]:
    """§1.1's table: package -> the packages the doc says it imports, in the table's order."""
    section = DEPS_RE.search(text)
    assert section, "docs/architecture.md has no section '### 1.1 Dependencies'"
    out: dict[str, set[str]] = {}
    for line in section.group("body").splitlines():
        cells = line.split("|")
        if not line.startswith("|") or len(cells) < 3 or re.match(r"^\|[\s:|-]+\|?\s*$", line):
            continue
        names = NAME_RE.findall(cells[1])
        if len(names) == 1:
            out[names[0]] = set(NAME_RE.findall(cells[2]))
    return out


def test_dependency_table_matches_the_imports():
    documented = documented_imports(DOC.read_text(encoding="utf-8"))
    assert len(documented) > 10, "the dependency table was not found or not parsed"
    actual = {k: v for k, v in package_imports().items() if k != "sasgen" or v}
    problems = []
    for unit in sorted(set(actual) | set(documented)):
        if unit not in documented:
            problems.append(f"{unit}: not in the table (imports {sorted(actual[unit])})")
        elif unit not in actual:
            problems.append(f"{unit}: in the table but not a package of sasgen/")
        elif documented[unit] != actual[unit]:
            extra, gone = actual[unit] - documented[unit], documented[unit] - actual[unit]
            problems.append(f"{unit}: imports {sorted(actual[unit])}; the table"
                            + (f" lacks {sorted(extra)}" if extra else "")
                            + (f" names {sorted(gone)}, which it does not import" if gone else ""))
    assert not problems, ("docs/architecture.md §1.1 does not match the imports of sasgen/ "
                          "(update the table, and the layers and exceptions below it):\n"
                          + "\n".join(problems))


def test_dependency_table_is_in_layer_order():
    """Every package imports only packages of the rows above it (or the root): no cycles."""
    documented = documented_imports(DOC.read_text(encoding="utf-8"))
    above: set[str] = {"sasgen"}
    problems = []
    for unit, imports in documented.items():
        if imports - above:
            problems.append(f"{unit} imports {sorted(imports - above)}, listed below it")
        above.add(unit)
    assert not problems, "docs/architecture.md §1.1 is not in layer order:\n" + "\n".join(problems)
