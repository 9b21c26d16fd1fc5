"""The one switch between numpy and numba (extra ``[fast]``): both give the same bits, so
the choice is only about speed. ``APFCC2D_NUMBA=0`` forces numpy everywhere.

>>> kernel("apfcc2d.no_such_module", "f") is None
True
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from typing import Any


def numba_allowed() -> bool:
    """False when ``APFCC2D_NUMBA=0`` asks for the numpy path."""
    return os.environ.get("APFCC2D_NUMBA", "1") != "0"


def kernel(module: str, name: str) -> Callable[..., Any] | None:
    """``module.name`` if numba may be used and the module imports (numba installed),
    else None: the caller then takes its numpy path."""
    if not numba_allowed():
        return None
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        return None
