"""numpy's ``where``, ``count_nonzero`` and ``concatenate`` without their
``__array_function__`` dispatch: the same implementations (so the same bits) for the
per-step code, whose arrays are plain ndarrays with no override to dispatch to. A small
world's step makes over a hundred such calls, and the dispatch costs about half what
the work on a few rows does (np.where: 2.3 us, its implementation 1.6 us on the
project's 2-core machine). Where numpy has no ``__wrapped__`` (older releases), the
dispatching functions themselves.
"""

from __future__ import annotations

import numpy as np

where = getattr(np.where, "__wrapped__", np.where)
count_nonzero = getattr(np.count_nonzero, "__wrapped__", np.count_nonzero)
concatenate = getattr(np.concatenate, "__wrapped__", np.concatenate)
