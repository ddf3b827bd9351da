"""``tests/`` mirrors ``sasgen/`` (issue 29, item 6): every subpackage of the package has a
test folder of the same name holding its tests, so a new subpackage fails here until it has
one. Top-level modules (``run``, ``assembly``, ``quiet``, ...) are tested by ``tests/test_*.py``.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_of_sasgen_has_a_test_folder_of_its_name():
    packages = sorted(p.name for p in (ROOT / "sasgen").iterdir()
                      if (p / "__init__.py").is_file())
    assert "surrogates" in packages and "inspect" in packages  # the scan reads the tree
    missing = [name for name in packages
               if not any((ROOT / "tests" / name).glob("test_*.py"))]
    assert missing == []
