"""A module imported at its first use: the compiled (numba) kernels off the import path.

``kernels = LazyModule("pkg._kernels", globals(), "kernels")`` binds a stand-in; the
first attribute read imports the module and rebinds the global ``kernels`` of that
namespace to it, so every later read is the module itself (no overhead after the
first).  The controller's mux imports the kinematics and the rotations this way
without numba (1-2 s of imports and kernel set-up): it is up and commanding while the
rest of the controller starts (docs/BENCHMARKS.md, "The controller's start").
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class LazyModule:
    """Stands for module ``name`` in ``namespace[binding]`` until its first attribute read."""

    def __init__(self, name: str, namespace: dict[str, Any], binding: str) -> None:
        self._name, self._namespace, self._binding = name, namespace, binding

    def load(self) -> ModuleType:
        """Import the module and put it in the namespace in place of this stand-in."""
        module = importlib.import_module(self._name)
        self._namespace[self._binding] = module
        return module

    def __getattr__(self, attr: str) -> Any:
        return getattr(self.load(), attr)
