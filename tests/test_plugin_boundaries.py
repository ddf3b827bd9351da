"""No domain is named outside its own module: the framework reads every fact from the domain.

A source scan (issue "bring your own HRI domain"): in the code of ``sasgen/`` (names,
attributes, imports and string constants; docstrings and comments are prose and may cite the
paper's domains as examples), no paper domain is named except in the domains' own modules
(``sasgen/domains/teleop.py``, ``sasgen/domains/collab/``) and the paper world they share
(the assistance machinery, the MICO arm, the workspace's goal regions). The MIQP repair is
framework code: it knows rectangles, not domains.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sasgen"

#: The domains' own modules.
OWN = ("domains/teleop.py", "domains/collab/")
#: What the paper's domains share (simulation of the MICO world; not framework code).
PAPER_WORLD = ("domains/assistance.py", "domains/robot/", "domains/workspace.py")
#: Names of the paper's domains, their configs and classes.
NAMED = re.compile(r"teleop|collab", re.IGNORECASE)


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def domain_names_in(path: Path) -> list[str]:
    """``line: text`` of every code token of ``path`` that names a paper domain."""
    tree = ast.parse(path.read_text(), filename=str(path))
    docs = _docstrings(tree)
    hits = []
    for node in ast.walk(tree):
        texts: list[str] = []
        if isinstance(node, ast.Name):
            texts = [node.id]
        elif isinstance(node, ast.Attribute):
            texts = [node.attr]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            texts = [node.value]
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            texts = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            texts = [node.name]
        hits += [f"{node.lineno}: {t}" for t in texts if NAMED.search(t)]
    return hits


def test_no_domain_is_named_outside_its_own_module():
    offenders = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith(OWN + PAPER_WORLD):
            continue
        hits = domain_names_in(path)
        if hits:
            offenders[rel] = hits
    assert offenders == {}


def test_the_scan_finds_a_switch_on_a_domain(tmp_path):
    """The scan is not blind: a kind switch, an import of a domain and a label table are found."""
    bad = tmp_path / "bad.py"
    bad.write_text('"""A docstring may say teleop."""\n'
                   "from sasgen.domains.collab import CollabDomain\n"
                   "def f(kind):\n"
                   "    # a comment may say collab\n"
                   "    return 1 if kind == 'teleop' else LABELS['collab1']\n")
    assert [h.split(": ", 1)[1] for h in domain_names_in(bad)] == [
        "CollabDomain", "sasgen.domains.collab", "teleop", "collab1"]


def test_no_domain_kind_enum_is_left():
    enum_name = "Domain" + "Kind"  # spelt in two halves, so that grep finds it nowhere
    assert not [p for p in ROOT.rglob("*.py") if enum_name in p.read_text()]



#: What of ``sasgen.viz`` the domains may import: the domain-free figure helpers.
VIZ_FOR_DOMAINS = ("sasgen.viz.figures",)
#: A dotted module path written as a string (``importlib.import_module``, ``_target_``).
DOTTED = re.compile(r"sasgen(\.\w+)+")


def _is_module(dotted: str) -> bool:
    path = ROOT.joinpath(*dotted.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imported_modules(path: Path, *, package: str) -> list[str]:
    """``line: module`` of every import of ``path`` (top level or inside functions), relative
    imports resolved against ``package``; ``from m import n`` counts as ``m.n`` where ``m.n`` is
    a module, else as ``m``. Dotted ``sasgen.…`` strings count as imports too."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [f"{node.lineno}: {a.name}" for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(parts + ([base] if base else []))
            for a in node.names:
                sub = f"{base}.{a.name}"
                found.append(f"{node.lineno}: {sub if _is_module(sub) else base}")
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and DOTTED.fullmatch(node.value)):
            found.append(f"{node.lineno}: {node.value}")
    return list(dict.fromkeys(found))


def _under(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def drawing_boundary_offenders(path: Path, *, package: str) -> list[str]:
    """The imports of ``path`` that cross the line between ``sasgen.viz`` and the domains."""
    modules = imported_modules(path, package=package)
    if _under(package, "sasgen.viz"):
        return [h for h in modules if _under(h.split(": ", 1)[1], "sasgen.domains")]
    if _under(package, "sasgen.domains"):
        return [h for h in modules if _under(h.split(": ", 1)[1], "sasgen.viz")
                and not any(_under(h.split(": ", 1)[1], ok) for ok in VIZ_FOR_DOMAINS)]
    return []


def test_viz_and_the_domains_meet_only_at_the_figure_helpers():
    """``sasgen.viz`` is domain-free drawing and imports nothing of ``sasgen.domains``; the
    domains (their table-top drawing, ``sasgen.domains.tabletop``, included) import of
    ``sasgen.viz`` only the figure helpers ``sasgen.viz.figures``."""
    offenders = {}
    for path in sorted([*(PACKAGE / "viz").rglob("*.py"), *(PACKAGE / "domains").rglob("*.py")]):
        package = ".".join(path.relative_to(ROOT).parts[:-1])
        hits = drawing_boundary_offenders(path, package=package)
        if hits:
            offenders[path.relative_to(PACKAGE).as_posix()] = hits
    assert offenders == {}


def test_the_drawing_scan_finds_a_crossing(tmp_path):
    """The scan is not blind: relative, absolute, nested and by-name imports are all found."""
    viz_side = tmp_path / "viz_side.py"
    viz_side.write_text('"""A docstring may say sasgen.domains."""\n'
                        "from ..domains.workspace import PLACEMENT_REGIONS\n"
                        "def f():\n"
                        "    import sasgen.domains.tabletop.layout\n"
                        "    return 'sasgen.domains.teleop'\n")
    assert [h.split(": ", 1)[1] for h in
            drawing_boundary_offenders(viz_side, package="sasgen.viz")] == [
        "sasgen.domains.workspace", "sasgen.domains.tabletop.layout", "sasgen.domains.teleop"]
    domain_side = tmp_path / "domain_side.py"
    domain_side.write_text("from sasgen.viz.figures import new_figure\n"
                           "from sasgen.viz import figures, save_archive_heatmap\n"
                           "from ...viz.heatmap import save_archive_heatmap\n")
    assert [h.split(": ", 1)[1] for h in
            drawing_boundary_offenders(domain_side, package="sasgen.domains.tabletop")] == [
        "sasgen.viz", "sasgen.viz.heatmap"]
