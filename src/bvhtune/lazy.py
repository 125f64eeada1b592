"""Package namespaces that import a sub-module only when one of its names is first used.

Every ``bvhtune`` command runs in its own process (the workflow starts about 120), and
the import of scikit-learn, scipy.stats or scipy.interpolate costs 0.5-1.5 s each.  A
package whose ``__init__`` imported every sub-module made a plot job pay for the
estimators it never calls.  :func:`lazy_exports` keeps the package's public names
(``from bvhtune.scene import load_scene`` still works) and resolves each from its
sub-module on first use (PEP 562 module ``__getattr__``).
"""

from __future__ import annotations

import importlib
from typing import Callable, Mapping, Sequence


def lazy_exports(package: str, modules: Mapping[str, Sequence[str]]
                 ) -> tuple[list[str], Callable, Callable]:
    """``(__all__, __getattr__, __dir__)`` for ``package``.

    ``modules`` maps each sub-module (its name inside ``package``) to the public names it
    defines; ``__all__`` lists them in that order, and ``__getattr__`` imports a name's
    sub-module on the name's first use.
    """
    home = {name: f"{package}.{module}" for module, names in modules.items() for name in names}

    def __getattr__(name: str):
        module = home.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(module), name)

    def __dir__() -> list[str]:
        return sorted(set(home) | set(importlib.import_module(package).__dict__))

    return list(home), __getattr__, __dir__
