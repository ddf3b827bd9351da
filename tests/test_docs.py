"""The documentation inside the repository: code cites ``docs/`` (or the paper), never files
that are not part of the repository, and every ``docs/<file>.md §N`` citation names a heading
that exists (and, for "item N" / "step N", a numbered entry of that section)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SCOPES = ("sasgen", "tests", "benchmarks", "experiments")
TEXT_SUFFIXES = {".py", ".yaml", ".yml", ".sh", ".md", ".toml", ".urdf", ".txt", ".cfg", ".json"}

# The names of the specification files the project was written from; built from pieces so that
# this file does not mention them itself.
_SPEC_NAMES = "|".join(("search", "domains", "ecosystem"))
#: A spec-file name that is not a path inside the repository (``docs/...`` is fine).
OUTSIDE_RE = re.compile(r"(?<![\w/.-])(?:" + _SPEC_NAMES + r")\.md")

_NUM = r"\d+(?:\.\d+)*"
_QUAL = r"(?:,?[ ](?P<kind>item|step|steps)[ ](?P<n>\d+)(?:[-–](?P<n2>\d+))?)?"
_REF = re.compile(r"§[ ]?(?P<a>" + _NUM + r")(?![\w.]\d)(?:[ ]?[-–][ ]?§?(?P<b>" + _NUM + r"))?" + _QUAL)
#: ``docs/<name>.md`` (optionally in backticks), then optional section references.
CITE_RE = re.compile(r"`?docs/(?P<name>[\w-]+)\.md`?(?P<sep>[ \t]*(?:\n[ \t]*(?:#+[ \t]*)?)?)")
#: Cross-references inside docs/: ``[file.md §N](file.md)``.
DOCLINK_RE = re.compile(r"\[(?P<name>[\w-]+)\.md (?P<refs>§[^\]]+)\]\((?P<target>[\w-]+)\.md\)")
HEADING_RE = re.compile(r"^#{2,4}[ ]+(?P<num>\d+(?:\.\d+)*)\.?[ ]", re.MULTILINE)


def _code_files() -> list[Path]:
    files = []
    for scope in SCOPES:
        for p in sorted((ROOT / scope).rglob("*")):
            if p.is_file() and p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts:
                files.append(p)
    files.append(ROOT / "pyproject.toml")
    return files


def _sections(name: str) -> dict[str, str]:
    """Heading number -> body text (up to the next numbered heading) of ``docs/<name>.md``."""
    text = (DOCS / f"{name}.md").read_text(encoding="utf-8")
    heads = list(HEADING_RE.finditer(text))
    out = {}
    for i, h in enumerate(heads):
        end = heads[i + 1].start() if i + 1 < len(heads) else len(text)
        out[h.group("num")] = text[h.end():end]
    return out


def _refs(text: str, pos: int) -> list[re.Match]:
    """The section references (``§N``, lists, ranges, qualifiers) starting at ``pos``."""
    refs = []
    m = _REF.match(text, pos)
    while m:
        refs.append(m)
        nxt = re.compile(r",[ ]?").match(text, m.end())
        m = _REF.match(text, nxt.end()) if nxt else None
    return refs


def _check_refs(name: str, refs: list[re.Match], where: str) -> list[str]:
    if not (DOCS / f"{name}.md").is_file():
        return [f"{where}: docs/{name}.md does not exist"]
    sections = _sections(name)
    problems = []
    for ref in refs:
        for num in filter(None, (ref.group("a"), ref.group("b"))):
            if num not in sections:
                problems.append(f"{where}: docs/{name}.md has no section {num}")
        if ref.group("kind") and ref.group("a") in sections:
            body = sections[ref.group("a")]
            for n in filter(None, (ref.group("n"), ref.group("n2"))):
                if not re.search(rf"^\s*{n}\. ", body, re.MULTILINE):
                    problems.append(f"{where}: docs/{name}.md §{ref.group('a')} has no "
                                    f"{ref.group('kind')} {n}")
    return problems


def test_docs_index_lists_every_document():
    index = (DOCS / "README.md").read_text(encoding="utf-8")
    for doc in ("domains", "algorithms", "surrogate", "deviations", "architecture", "libraries"):
        assert (DOCS / f"{doc}.md").is_file()
        assert f"]({doc}.md)" in index, f"docs/README.md does not link {doc}.md"


def test_no_citation_of_files_outside_the_repository():
    hits = []
    for p in _code_files():
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            if OUTSIDE_RE.search(line):
                hits.append(f"{p.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, (
        f"{len(hits)} lines cite specification files that are not in the repository; cite "
        "docs/ or the paper instead:\n" + "\n".join(hits[:50]))


def test_docs_citations_in_code_name_existing_sections():
    problems = []
    for p in _code_files():
        text = p.read_text(encoding="utf-8")
        for m in CITE_RE.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            problems += _check_refs(m.group("name"), _refs(text, m.end()),
                                    f"{p.relative_to(ROOT)}:{line}")
    assert not problems, "\n".join(problems)


def test_cross_references_inside_docs_exist():
    problems, seen = [], 0
    for p in sorted(DOCS.glob("*.md")):
        text = p.read_text(encoding="utf-8")
        for m in DOCLINK_RE.finditer(text):
            seen += 1
            where = f"docs/{p.name}:{text.count(chr(10), 0, m.start()) + 1}"
            if m.group("name") != m.group("target"):
                problems.append(f"{where}: label {m.group('name')}.md links {m.group('target')}.md")
            refs = [r for part in re.split(r",\s*", m.group("refs"))
                    for r in _refs(part.strip(), 0)]
            problems += _check_refs(m.group("target"), refs, where)
    assert seen > 20  # the documents do cross-reference each other
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("text, expected", [
    ("see `docs/domains.md` §2.3 step 6.", [("2.3", None, "step", "6")]),
    ("(`docs/domains.md` §2.4–§2.7, §3.3)", [("2.4", "2.7", None, None), ("3.3", None, None, None)]),
    ("docs/domains.md §6 item 15): x", [("6", None, "item", "15")]),
    ("`docs/algorithms.md`\n§6.1). Failed", [("6.1", None, None, None)]),
])
def test_reference_parser(text, expected):
    m = CITE_RE.search(text)
    got = [(r.group("a"), r.group("b"), r.group("kind"), r.group("n")) for r in _refs(text, m.end())]
    assert got == expected


def test_checker_reports_missing_sections_and_items():
    refs = _refs("§4.99, §6 item 99, §2.1", 0)
    problems = _check_refs("domains", refs, "x")
    assert problems == ["x: docs/domains.md has no section 4.99",
                        "x: docs/domains.md §6 has no item 99"]
    missing = "nonexistent"
    assert _check_refs(missing, refs, "x") == [f"x: docs/{missing}.md does not exist"]
