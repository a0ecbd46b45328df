"""``pybullet``, imported without the build-time banner it prints on import.

The banner would otherwise be the first line of every command's output and of every error
message; all modules of this package import ``pb`` from here.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
from types import ModuleType


def _import_quietly(name: str) -> ModuleType:
    if name in sys.modules:
        return sys.modules[name]
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        module = importlib.import_module(name)
        ctypes.CDLL(None).fflush(None)  # C stdio buffers hold the banner until flushed
        return module
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


pb = _import_quietly("pybullet")
