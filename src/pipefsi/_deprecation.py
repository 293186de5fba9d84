"""Deprecated names that keep working: keyword aliases of renamed parameters.

A renamed keyword is accepted for a while under its old name with a
``DeprecationWarning`` (docs/develop.md, "Naming"), so that user scripts do
not break when the API's names are made consistent.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable

__all__ = ["renamed", "warn_renamed"]


def warn_renamed(old: str, new: str, where: str, stacklevel: int = 3) -> None:
    """Issue the ``DeprecationWarning`` of a renamed name.

    Parameters
    ----------
    old, new : str
        The old and the new name.
    where : str
        The function or command it belongs to (for the message).
    stacklevel : int
        As for :func:`warnings.warn`.
    """
    warnings.warn(f"{where}: '{old}' is deprecated; use '{new}'", DeprecationWarning,
                  stacklevel=stacklevel)


def renamed(**old_to_new: str) -> Callable:
    """Decorator: accept the old keyword names of renamed parameters.

    ``@renamed(f="frequencies")`` lets ``func(f=...)`` work as
    ``func(frequencies=...)``, with a ``DeprecationWarning``; giving both is
    a ``TypeError``.  The signature (``inspect.signature``) shows only the
    new names.

    Parameters
    ----------
    **old_to_new : str
        Old keyword name -> new keyword name.

    Returns
    -------
    callable
        The decorator.
    """
    def decorate(func: Callable) -> Callable:
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            for old, new in old_to_new.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{func.__name__}() got both '{old}' (deprecated) "
                                        f"and '{new}'")
                    warn_renamed(old, new, f"{func.__name__}()")
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)
        wrapper.__renamed__ = dict(old_to_new)   # type: ignore[attr-defined]
        return wrapper
    return decorate
