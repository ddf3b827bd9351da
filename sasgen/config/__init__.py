"""Configuration: the lowest layer of the framework, importing no other sasgen package.

The typed schemas (:mod:`sasgen.config.schemas`), the error and its checks
(:mod:`sasgen.config.errors`: :class:`ConfigError`, :func:`require`, :func:`finite`) and the
plain value checks of a composed config's sections (:mod:`sasgen.config.validation`). Validating
a whole run config (building its domain, looking up its algorithm, asking its services) is the
assembly's: :func:`sasgen.assembly.validate`.
"""

from sasgen.config.errors import *  # noqa: F403
from sasgen.config.errors import __all__ as _errors_all
from sasgen.config.schemas import *  # noqa: F403
from sasgen.config.schemas import __all__ as _schemas_all
from sasgen.config.validation import *  # noqa: F403
from sasgen.config.validation import __all__ as _validation_all

__all__ = sorted({*_errors_all, *_schemas_all, *_validation_all})
