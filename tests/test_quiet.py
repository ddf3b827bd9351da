"""Third-party output kept off the terminal: a plugin that takes over logging is undone."""

from __future__ import annotations

import logging
import sys

import pytest

from sasgen.config import ConfigError
from sasgen.domains import domain_class
from sasgen.quiet import preserve_logging

HIJACK = '''
import logging
logging.getLogger().addHandler(logging.FileHandler({log!r}))
logging.getLogger().setLevel(logging.DEBUG)
logging.getLogger("sasgen").setLevel(logging.CRITICAL)
logging.getLogger("hijacker.inner").setLevel(logging.DEBUG)
logging.getLogger().debug("hello from the plugin")
class NotADomain:
    pass
'''


@pytest.fixture
def clean_root():
    root = logging.getLogger()
    level, handlers = root.level, list(root.handlers)
    yield root
    for h in list(root.handlers):
        if h not in handlers:
            root.removeHandler(h)
    root.setLevel(level)


def test_preserve_logging_restores_the_root_and_existing_loggers(clean_root, caplog):
    root = clean_root
    before_level, before_handlers = root.level, list(root.handlers)
    sasgen_level = logging.getLogger("sasgen").level
    with caplog.at_level(logging.INFO, logger="sasgen.quiet"):
        with preserve_logging("the test"):
            root.setLevel(logging.DEBUG)
            extra = logging.StreamHandler(sys.stderr)
            root.addHandler(extra)
            logging.getLogger("sasgen").setLevel(logging.CRITICAL)
    assert root.level == before_level and root.handlers == before_handlers
    assert logging.getLogger("sasgen").level == sasgen_level
    assert "the test changed the process's logging" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="sasgen.quiet"), preserve_logging("nothing"):
        pass
    assert "changed" not in caplog.text


def test_a_plugin_module_that_sets_up_logging_on_import_is_undone(tmp_path, monkeypatch,
                                                                   clean_root):
    """The plugin's import (here one whose class is not even a Domain) leaves the root logger,
    sasgen's logger and the handlers as they were; its file handler is closed."""
    log = tmp_path / "file.log"
    (tmp_path / "hijacker.py").write_text(HIJACK.format(log=str(log)))
    monkeypatch.syspath_prepend(str(tmp_path))
    root = clean_root
    before_level, before_handlers = root.level, list(root.handlers)
    sasgen_level = logging.getLogger("sasgen").level
    with pytest.raises(ConfigError, match="is not a sasgen.domains.Domain subclass"):
        domain_class({"_target_": "hijacker.NotADomain"})
    assert root.level == before_level and root.handlers == before_handlers
    assert logging.getLogger("sasgen").level == sasgen_level
    assert logging.getLogger("hijacker.inner").level == logging.DEBUG  # its own, kept
    size = log.stat().st_size
    logging.getLogger().warning("after the import")
    assert log.stat().st_size == size  # the plugin's file handler no longer writes
