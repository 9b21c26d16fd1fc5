"""The union escape (``escape: "union"``): APF-CC's cone force chosen against every cone at
once. One folder for the three things that must agree bit for bit:

- ``common``: the types, candidates, pair prediction and constants both back ends share;
- ``numpy_path``: the choice in numpy (the reference path, always available);
- ``numba_path`` with ``numba_sums`` (numpy's summation order): the same choice as fused
  numba kernels (extra ``[fast]``);
- ``bounds``: the world's bounds as standing obstacles, for both;
- ``union``: the entry point, which picks the back end through ``apfcc2d.fastpath``.
"""

from apfcc2d.planners.escape.union import arrive_attraction, closing_pairs, union_escape

__all__ = ["arrive_attraction", "closing_pairs", "union_escape"]
