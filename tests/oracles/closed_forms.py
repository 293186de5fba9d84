"""Independent closed-form reference values (test oracles) for pipefsi.

The oracles live in the package, in :mod:`pipefsi.verify.references`, so that
``pipefsi verify`` can run them from an installed pipefsi; this module
re-exports them for the tests (one copy).  They were written from
docs/theory.md and its published references only and share no code
with the solver (references.py imports nothing from pipefsi; see
tests/test_verify.py).  SI units, frequencies in Hz.
"""

from pipefsi.verify.references import *  # noqa: F401,F403
from pipefsi.verify.references import __all__  # noqa: F401
