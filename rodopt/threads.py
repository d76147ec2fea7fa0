"""One BLAS thread while rodopt computes, and numpy's small pages.

rodopt's dense algebra is many small operations (3x3 and 4x4 blocks, banded factorisations,
Lanczos on a few thousand unknowns), where OpenBLAS's worker threads cost more than they
save: each call wakes them, and on a machine with other work they spin (ARPACK's Ritz vectors
at 1,200 unknowns took 0.24 s with two threads on a busy 2-core machine, 0.033 s with one).
The solve entry points run inside ``blas_threads()``, which limits the BLAS libraries that are
loaded (threadpoolctl) and restores them after. RODOPT_BLAS_THREADS=N sets another limit,
``0`` leaves the libraries alone.

threadpoolctl's own discovery resolves the path of every loaded shared object (casadi and
scipy load about a hundred): 10 ms of a 35 ms first solve. Only BLAS is limited here, so the
libraries are listed with dl_iterate_phdr and only those whose file name can be a BLAS
(``lib*blas*``, ``lib*mkl*``, ``lib*blis*``: symlinks such as libblas.so.3 included, resolved
by threadpoolctl) are handed to it (1 ms); where threadpoolctl's internals differ, its full
discovery is used.

``small_pages()`` turns numpy's huge-page hint off inside the block (the fine-mesh solve,
``rodopt.solve``): the arrays of a solve on 10^5 elements are tens of MB each, written a few
times and dropped, so their first touch is most of what a huge page costs; in a virtual
machine whose memory the host backs lazily (the shared benchmark machine) a 2 MB page's first
touch costs far more than 512 small ones (hard case 9's node blocks: 0.37 s against 0.03 s).

``spare_core()`` says whether a second core is free now (the run report's plots in a second
process, the stability label beside the cross-check).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterator

_CONTROLLER = None

try:  # imported with the package (2 ms), not inside the first solve
    import threadpoolctl
except ImportError:  # threadpoolctl is a dependency; without it BLAS keeps its threads
    threadpoolctl = None


BLAS_NAMES = ("blas", "mkl", "blis")


def _controller():
    global _CONTROLLER
    if _CONTROLLER is None:
        if threadpoolctl is None:
            raise ImportError("threadpoolctl")
        ThreadpoolController = threadpoolctl.ThreadpoolController

        class BlasController(ThreadpoolController):
            """threadpoolctl's controller over the loaded libraries that can be a BLAS."""

            def _load_libraries(self):
                self._find_libraries_with_dl_iterate_phdr()

            def _make_controller_from_path(self, filepath):
                name = os.path.basename(filepath).lower()
                if name.startswith("lib") and any(k in name for k in BLAS_NAMES):
                    super()._make_controller_from_path(filepath)

        private = ("_find_libraries_with_dl_iterate_phdr", "_make_controller_from_path", "_load_libraries")
        usable = sys.platform.startswith("linux") and all(hasattr(ThreadpoolController, a) for a in private)
        _CONTROLLER = BlasController() if usable else ThreadpoolController()
    return _CONTROLLER


@contextlib.contextmanager
def blas_threads() -> Iterator[None]:
    """Limit BLAS to RODOPT_BLAS_THREADS (default 1) threads inside the block."""
    wanted = int(os.environ.get("RODOPT_BLAS_THREADS", "1") or 0)
    if wanted <= 0:
        yield
        return
    try:
        controller = _controller()
    except ImportError:  # threadpoolctl is a dependency; without it BLAS keeps its threads
        yield
        return
    with controller.limit(limits=wanted, user_api="blas"):
        yield


@contextlib.contextmanager
def small_pages() -> Iterator[None]:
    """numpy's huge-page hint (madvise MADV_HUGEPAGE on every array of 4 MB or more) off inside
    the block, as before afterwards (module doc). A NUMPY_MADVISE_HUGEPAGE the user set is left
    alone; arrays under 4 MB never had the hint. The hint is process-wide, so the blocks are
    counted: the first to enter turns it off and the last to leave restores it (two solves in
    two threads whose blocks overlap would otherwise leave it off, the second restoring the
    "off" it found)."""
    global _PAGES_DEPTH, _PAGES_BEFORE
    setter = None
    if "NUMPY_MADVISE_HUGEPAGE" not in os.environ:
        try:
            from numpy._core.multiarray import _set_madvise_hugepage as setter
        except ImportError:  # numpy < 2
            try:
                from numpy.core.multiarray import _set_madvise_hugepage as setter
            except ImportError:
                setter = None
    if setter is None:
        yield
        return
    with _PAGES_LOCK:
        if _PAGES_DEPTH == 0:
            _PAGES_BEFORE = setter(False)
        _PAGES_DEPTH += 1
    try:
        yield
    finally:
        with _PAGES_LOCK:
            _PAGES_DEPTH -= 1
            if _PAGES_DEPTH == 0:
                setter(_PAGES_BEFORE)


_PAGES_LOCK = threading.Lock()
_PAGES_DEPTH = 0  # small_pages blocks open now, in any thread
_PAGES_BEFORE = None  # the hint the first of them found


def spare_core(load_per_core: float = 1.0) -> bool:
    """Whether a core is free for a second thread or process now: at least two cores, nothing
    else runnable now (/proc) and the minute's load average at most ``load_per_core`` times the
    number of cores, or, where the runnable count is unknown, ``os.getloadavg()[0] <= cores - 1``.
    The minute's average lags: runs one after another keep it near 1 while the other core idles,
    so a core counts as free when nothing else runs now and the load is not sustained. Used by
    the run report's plots (rodopt.report.ahead, with its own load per core) and the label
    beside the cross-check (rodopt.run)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        return False
    others = runnable_others()
    if others is None:
        return cores >= 2 and load <= cores - 1
    return cores >= 2 and others <= cores - 2 and load <= load_per_core * cores


def runnable_others() -> int | None:
    """The runnable tasks besides this process's own threads now (/proc), None where unknown."""
    try:
        with open("/proc/loadavg") as f:
            running = int(f.read().split()[3].split("/")[0])
        own = 0
        for task in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{task}/stat") as f:
                own += f.read().rsplit(")", 1)[1].split()[0] == "R"
    except (OSError, ValueError, IndexError):
        return None
    return max(0, running - max(own, 1))
