"""One BLAS thread while rodopt computes.

rodopt's dense algebra is many small operations (3x3 and 4x4 blocks, banded factorisations,
Lanczos on a few thousand unknowns), where OpenBLAS's worker threads cost more than they
save: each call wakes them, and on a machine with other work they spin (ARPACK's Ritz vectors
at 1,200 unknowns took 0.24 s with two threads on a busy 2-core machine, 0.033 s with one).
The solve entry points run inside ``blas_threads()``, which limits the BLAS libraries that are
loaded (threadpoolctl) and restores them after. RODOPT_BLAS_THREADS=N sets another limit,
``0`` leaves the libraries alone.
"""

from __future__ import annotations

import contextlib
import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterator

_CONTROLLER = None


def _controller():
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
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
