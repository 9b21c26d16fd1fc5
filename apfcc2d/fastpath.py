"""The one switch between numpy and numba (extra ``[fast]``): both give the same bits, so
the choice is only about speed, and it follows the work, not the install.

``APFCC2D_NUMBA``: ``0`` numpy everywhere; ``1`` numba wherever it is installed, whatever
the work (tests and benchmarks of the kernels); unset (``auto``) numba only once it pays: a
call site runs numpy while its work is below its floor, and above it numpy too until numpy
has spent
``LOAD_S`` seconds of CPU time on such work (its own thread's: the load of the machine
does not decide), what importing numba and loading its cached kernels costs
(so a short run never pays for numba, and a long one pays it once), and only if the rest
of the run can pay the load back: a simulation says each step about how many steps it
has left (``horizon``), and numba is loaded when numpy's time per step on such work, over
those steps, would save at least ``LOAD_S`` at numba's ``SAVED`` share (a small crowd
that has half its run to go and whose crowding thins out keeps numpy). When the call
sites' recent steps together (``RECENT``, a moving average each; one load serves them all)
predict ``EARLY`` times that saving over the steps left, numba loads before ``LOAD_S`` is
spent: a large crowd that starts spread out and then closes in would otherwise pay numpy's
dearest steps while the spend catches up; a misprediction costs at most one load, on a run
whose numpy time to come would have been several. Once one site has loaded numba, another
has only its own kernel to load (``KERNEL_S``). numba is imported only then. The
first compile of a process says so in one line (``compile_notice``), and a cache folder
that cannot be written is reported once (``check_cache_dir``).

>>> kernel("apfcc2d.no_such_module", "f") is None
True
"""

from __future__ import annotations

import glob
import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import sys
import tempfile
import time
from collections.abc import Callable
from functools import cache
from typing import Any

# s: about what importing numba and loading the cached kernels a run uses costs on the
# project's 2-core machine (round 16, Circle-250 warm: 0.23 s CPU through the program,
# import 0.13 and its 9 kernels' loads 0.10 (``_quick_loads``, one BLAS thread), about 0.32
# from Python with OpenBLAS's threads; 0.44 s in round 15, 0.73 before); numpy must have
# spent this much CPU time (``timed``: the thread's, which a busy machine inflates far
# less than the wall) on work above a floor before numba pays
LOAD_S = 0.3
# the share of numpy's time numba's kernels save where the choice is close (0.69 to 0.79
# measured on circle_16, junction and pillars_ring; more for large crowds)
SAVED = 0.75
# s: about what compiling the kernels a run needs from a cold cache takes on that machine
# (tools/bench_paid.py's first run of a ring, cold against warm)
COMPILE_S = 30
# the early choice: a site's moving average of numpy's CPU seconds a step (weight RECENT for
# the newest step, about the last 1 / RECENT steps), over at least MIN_STEPS steps, must
# predict EARLY times LOAD_S saved over the steps left
RECENT, MIN_STEPS, EARLY = 0.2, 5, 1.5
# s: a further call site's load once numba is in (its module and its kernel's first call:
# 0.01 s measured for the neighbour grid after the union escape's kernel, against 0.31 s
# for whichever kernel comes first: numba's target is set up once a process)
KERNEL_S = 0.02
_spent = {"s": 0.0}
#: the run's clock as ``horizon`` sets it: steps so far, the step numpy was first charged,
#: and the steps left (None: unknown, as outside a simulation: never the reason to wait)
_clock: dict[str, Any] = {"step": 0, "first": None, "left": None}
#: per call site (its own kernel, its own load): numpy's seconds, the step first charged,
#: the seconds of the step under way, and the moving average of past steps' seconds
_sites: dict[str, list] = {}
#: the sites that chose numba once (its load is then spent: they keep it), and the step
#: each chose it at (``chosen``: what tools/bench_step.py prints)
_paid: set[str] = set()
_chosen: dict[str, int] = {}
_said: set[str] = set()
_ready = {"numba": False}


#: ``os.environ``'s own table and its key for ``APFCC2D_NUMBA`` (CPython's ``_Environ``):
#: one dict look-up a call, where ``os.environ.get`` encodes and decodes (a step asks
#: about ten times: 6% of a small world's Python calls); None: ``os.environ.get``
_ENV = getattr(os.environ, "_data", None)
_KEY = (os.environ.encodekey("APFCC2D_NUMBA")  # type: ignore[attr-defined]
        if _ENV is not None and hasattr(os.environ, "encodekey") else None)
#: the mode of each raw value seen (the variable may change between calls: tests set it)
_MODES: dict[Any, str] = {}


def mode() -> str:
    """``APFCC2D_NUMBA``: "0" (numpy), "1" (numba above each floor) or "auto"."""
    raw = _ENV.get(_KEY) if _KEY is not None else os.environ.get("APFCC2D_NUMBA")
    m = _MODES.get(raw)
    if m is None:
        text = os.environ.get("APFCC2D_NUMBA", "auto").strip().lower()
        m = _MODES[raw] = text if text in ("0", "1") else "auto"
    return m


def numba_allowed() -> bool:
    """False when ``APFCC2D_NUMBA=0`` asks for the numpy path."""
    return mode() != "0"


def pays(work: int, floor: int, site: str = "") -> bool:
    """Whether a call site with this much work (pairs, bodies) should run numba: in
    ``auto`` never below its floor (numpy is as fast there), only once numpy has spent
    ``LOAD_S`` on work above a floor, and only if that site's own numpy time per step
    (``charge``'s ``site``) over the steps left pays its kernel's load back; always with
    ``APFCC2D_NUMBA=1``."""
    m = mode()
    if m != "auto":
        return m == "1"
    if work < floor:
        return False
    if site not in _paid and not _worth(site):
        return False
    if site not in _paid:
        _chosen[site] = _clock["step"]
    _paid.add(site)  # its load is paid from here on: the site keeps numba
    return True


def _worth(site: str) -> bool:
    """Whether loading numba for this site pays: once another site has loaded it, only
    this site's own kernel is left to load (``KERNEL_S``); before, the whole ``LOAD_S``,
    by numpy's spend or, early, by the recent steps of every site together (one load
    serves them all)."""
    if _paid:
        return _pays_back(site, KERNEL_S)
    return _spent["s"] >= LOAD_S and _pays_back(site, LOAD_S) or _early()


def loaded() -> bool:
    """Whether numba is in already (a site chose it, or ``APFCC2D_NUMBA=1``): a kernel
    of light work, which would never pay the whole ``LOAD_S`` itself, then costs only its
    own load (``KERNEL_S``); ``pays`` with a site of its own still decides."""
    return _ready["numba"] and numba_allowed()


def chosen() -> dict[str, tuple[int, float]]:
    """Per call site that chose numba in ``auto``: the step, and numpy's CPU seconds
    spent at that site in all (before the choice, and below its floor after it)."""
    return {k: (v, _sites.get(k, [0.0])[0]) for k, v in _chosen.items()}


def _pays_back(site: str, load: float) -> bool:
    """Whether the steps left, at the site's numpy time per step on work above its floor
    so far, would save ``load`` with numba."""
    left, (spent, first) = _clock["left"], _sites.get(site, (0.0, None))[:2]
    if left is None or first is None:
        return True
    per_step = spent / max(1, _clock["step"] - first + 1)
    return SAVED * per_step * left >= load


def _early() -> bool:
    """Whether the sites' recent numpy seconds a step (those seen for ``MIN_STEPS`` steps
    at least, summed: one load serves every site), over the steps left, predict ``EARLY``
    times the saving that pays the load (a run that says its steps left only)."""
    left = _clock["left"]
    if left is None:
        return False
    recent = sum(at[3] for at in _sites.values() if _clock["step"] - at[1] >= MIN_STEPS)
    return SAVED * recent * left >= EARLY * LOAD_S


def new_run() -> None:
    """A new simulation: its steps left are unknown until its first step says."""
    _clock["left"] = None


def horizon(steps_left: int | None) -> None:
    """A simulation's step: about how many steps the run has left (None: unknown); each
    site's step under way joins its moving average."""
    _clock["step"] += 1
    _clock["left"] = steps_left
    for at in _sites.values():  # the call sites, two at most: not agents
        at[3] += RECENT * (at[2] - at[3])
        at[2] = 0.0


def counting() -> bool:
    """Whether ``horizon``'s steps left are used: numpy has been charged and the choice
    is ``auto`` (a simulation estimates them only then)."""
    return _clock["first"] is not None and mode() == "auto"


def charge(seconds: float, site: str = "") -> None:
    """Add the time numpy spent on work above a floor (``pays`` counts it), at a call
    site (its own kernel: ``pays``'s ``site``)."""
    _spent["s"] += seconds
    if _clock["first"] is None:
        _clock["first"] = _clock["step"]
    at = _sites.setdefault(site, [0.0, _clock["step"], 0.0, 0.0])
    at[0] += seconds
    at[2] += seconds


def timed(fn: Callable[..., Any], *args: Any, site: str = "") -> Any:
    """``fn(*args)``, its time charged to numpy at ``site`` (``charge``): the CPU time of
    this thread, not the wall's, so that the choice follows the work and not the load (on
    a busy machine the wall inflates numpy's time, and numba's load would inflate alike,
    yet ``LOAD_S`` is a fixed sum: a wall clock would load numba where it cannot pay)."""
    t0 = time.thread_time()
    out = fn(*args)
    charge(time.thread_time() - t0, site)
    return out


def say_once(key: str, text: str) -> None:
    """One line on stderr, once per process for ``key``."""
    if key not in _said:
        _said.add(key)
        print(f"apfcc2d: {text}", file=sys.stderr, flush=True)


def _writable(path: str) -> bool:
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def check_cache_dir() -> None:
    """A ``NUMBA_CACHE_DIR`` that cannot be written: say so once; numba then caches in
    its next folder (beside the package, or the user's cache) and runs the same."""
    path = os.environ.get("NUMBA_CACHE_DIR", "")
    if path and not _writable(path):
        say_once("cache", f"numba's cache folder {path} (NUMBA_CACHE_DIR) is not writable: "
                 "its kernels are cached in numba's next folder instead")


def _uncached() -> None:
    """No folder at all can hold numba's cache: compile into a temporary one, each run."""
    import numba

    numba.config.CACHE_DIR = tempfile.mkdtemp(prefix="apfcc2d-numba-")
    say_once("cache", "no writable folder for numba's cache: its kernels compile in every "
             f"run (about {COMPILE_S} s); set NUMBA_CACHE_DIR to a writable folder")


def compile_notice() -> None:
    """Say, once, when numba starts compiling one of apfcc2d's kernels (a cold cache)."""
    from numba.core import event

    class Notice(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            fn = getattr(ev.data.get("dispatcher"), "py_func", None)
            if getattr(fn, "__module__", "").startswith("apfcc2d."):
                say_once("compile", f"compiling the numba kernels once (about {COMPILE_S} s "
                         "on 2 cores); later runs load them from numba's cache")

        def on_end(self, ev: event.Event) -> None:
            pass

    event.register("numba:compile", Notice())


def _blas_alone() -> None:
    """scipy's two BLAS/LAPACK extensions, loaded by their files under their own names,
    before numba sets its target up: numba only checks that they import (its linear
    algebra calls into them), and importing them by name runs ``scipy.linalg``'s
    ``__init__`` first, which a run never uses (0.11 s CPU of Circle-250's 4.2). Nothing is
    done when ``scipy.linalg`` is in already, or a file is not where scipy keeps it: numba
    then imports them its own way."""
    try:
        import scipy
    except ImportError:
        return
    if "scipy.linalg" in sys.modules:
        return
    folder = os.path.join(os.path.dirname(scipy.__file__), "linalg")
    for name in ("cython_blas", "cython_lapack"):
        full = f"scipy.linalg.{name}"
        path = next((p for s in importlib.machinery.EXTENSION_SUFFIXES
                     if os.path.isfile(p := os.path.join(folder, name + s))), None)
        if full in sys.modules or path is None:
            continue
        spec = importlib.util.spec_from_file_location(full, path)
        if spec is None or spec.loader is None:
            return
        module = importlib.util.module_from_spec(spec)
        sys.modules[full] = module
        try:
            spec.loader.exec_module(module)
        except ImportError:  # numba imports it its own way, and says what fails
            del sys.modules[full]
            return


def _quick_loads() -> None:
    """numba's cache loads without the target's ``refresh`` first: ``Cache.load_overload``
    refreshes the context (imports and installs every typing and lowering registry of
    numba: 0.1 s CPU of Circle-250's 0.22 for its 9 kernels), which only compiling reads;
    a load needs the runtime (NRT) up, which is kept. A cache miss compiles, and the
    compiler refreshes both contexts itself (``CompilerBase``), so nothing is lost. Left
    alone when ``Cache.load_overload`` is not numba's known one (it has no
    ``_load_overload`` to call, or it was replaced already)."""
    try:
        from numba.core import caching
        from numba.core.runtime import rtsys
    except ImportError:
        return
    cache = caching.Cache
    if not hasattr(cache, "_load_overload") or getattr(cache.load_overload, "quick", False):
        return

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)

    load_overload.quick = True  # type: ignore[attr-defined]
    cache.load_overload = load_overload


@cache
def cached(module: str, name: str) -> bool:
    """Whether numba's cache holds the kernel ``module.name`` compiled since its source
    last changed, by a look at the cache's files (numba is not imported): its index file,
    in the folder numba would use (``NUMBA_CACHE_DIR``'s, else the source's
    ``__pycache__`` or the user's cache), newer than the source. A wrong answer is only
    ever "no" (an index older than an unchanged source), which costs speed, not a compile:
    a small world then keeps numpy rather than compiling for about ``COMPILE_S``."""
    try:
        spec = importlib.util.find_spec(module)
        numba_in = importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):
        return False
    if not numba_in or spec is None or not spec.origin or not os.path.isfile(spec.origin):
        return False
    src = os.path.abspath(spec.origin)
    folder = os.path.dirname(src)
    sub = f"{os.path.basename(folder)}_{hashlib.sha1(folder.encode()).hexdigest()}"
    user = os.environ.get("NUMBA_CACHE_DIR", "")
    home = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    places = [os.path.join(user, sub)] if user else [
        os.path.join(folder, "__pycache__"), os.path.join(home, "numba", sub)]
    stem = os.path.splitext(os.path.basename(src))[0]
    pattern = f"{stem}.{name}-*.py{sys.version_info[0]}{sys.version_info[1]}.nbi"
    since = os.stat(src).st_mtime
    return any(os.stat(f).st_mtime >= since
               for place in places for f in glob.glob(os.path.join(place, pattern)))


def kernel(module: str, name: str) -> Callable[..., Any] | None:
    """``module.name`` if numba may be used and the module imports (numba installed),
    else None: the caller then takes its numpy path."""
    if not numba_allowed():
        return None
    try:
        if not _ready["numba"]:
            check_cache_dir()
            _blas_alone()
            importlib.import_module("numba")
            _quick_loads()
            compile_notice()
            _ready["numba"] = True
        try:
            mod = importlib.import_module(module)
        except RuntimeError:  # numba found no writable cache folder
            _uncached()
            mod = importlib.import_module(module)
        return getattr(mod, name)
    except ImportError:
        return None
