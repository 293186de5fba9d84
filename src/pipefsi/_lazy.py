"""Names of a package imported on first use (PEP 562), for a fast start-up.

``pipefsi --version`` and ``pipefsi check`` must not pay for xarray, scipy,
matplotlib or dask; the packages that re-export such names install the
module-level ``__getattr__`` and ``__dir__`` made here.
"""

import importlib as _importlib

__all__ = ["attach"]


def attach(package: str, namespace: dict, lazy: dict[str, str], public: list[str], *,
           submodules: bool = False):
    """``(__getattr__, __dir__)`` for the package ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    namespace : dict
        Its ``globals()``: a name, once imported, is cached there.
    lazy : dict
        Public name -> submodule (relative to the package) that defines it.
    public : list of str
        The package's ``__all__``.
    submodules : bool
        Also import any other attribute as a submodule of the package
        (``pf.analysis``), an ``AttributeError`` where there is none.
    """
    def __getattr__(name: str):
        if name in lazy:
            value = getattr(_importlib.import_module(lazy[name], package), name)
        elif submodules and not name.startswith("__"):
            try:
                value = _importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(public))

    return __getattr__, __dir__
