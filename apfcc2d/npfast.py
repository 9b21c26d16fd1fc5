"""numpy's ``where``, ``count_nonzero`` and ``concatenate`` without their
``__array_function__`` dispatch: the same implementations (so the same bits) for the
per-step code, whose arrays are plain ndarrays with no override to dispatch to. A small
world's step makes over a hundred such calls, and the dispatch costs about half what
the work on a few rows does (np.where: 2.3 us, its implementation 1.6 us on the
project's 2-core machine). Where numpy has no ``__wrapped__`` (older releases), the
dispatching functions themselves.

``count_nonzero`` is the whole array's count alone (no ``axis``): the C function that
numpy's own ``count_nonzero`` calls for it, without that Python layer either (0.24 ->
0.14 us a call; a small world's step makes about 30). ``clip`` is the ufunc that
``np.clip`` reaches for float arrays with both bounds given, through four Python layers
(about 3 us a call).
"""

from __future__ import annotations

import numpy as np

try:  # numpy 2
    from numpy._core.multiarray import count_nonzero
    from numpy._core.umath import clip
except ImportError:  # pragma: no cover - numpy 1.x
    from numpy.core.multiarray import count_nonzero
    from numpy.core.umath import clip

where = getattr(np.where, "__wrapped__", np.where)
concatenate = getattr(np.concatenate, "__wrapped__", np.concatenate)

__all__ = ["clip", "concatenate", "count_nonzero", "where"]
