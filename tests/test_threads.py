"""rodopt.threads: one BLAS thread inside a solve, found without threadpoolctl's full scan."""

import threadpoolctl

from rodopt import threads


def _blas(controller):
    return sorted(i["filepath"] for i in controller.info() if i["user_api"] == "blas")


def test_the_blas_libraries_found_are_threadpoolctls_and_are_limited_inside_the_block(monkeypatch):
    """The filtered discovery (only shared objects named like a BLAS are resolved) finds the
    same BLAS libraries as threadpoolctl's scan of every loaded library, and blas_threads()
    sets each to one thread inside the block and restores it after."""
    import scipy.linalg  # noqa: F401 - scipy's own BLAS loaded, as on the solve path

    monkeypatch.setattr(threads, "_CONTROLLER", None)
    monkeypatch.delenv("RODOPT_BLAS_THREADS", raising=False)
    full = threadpoolctl.ThreadpoolController()
    assert _blas(threads._controller()) == _blas(full) and _blas(full)
    # two threads first, so that "one inside, restored after" can fail even where BLAS runs
    # one thread by default (one core, OPENBLAS_NUM_THREADS=1)
    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = {i["filepath"]: i["num_threads"] for i in threadpoolctl.ThreadpoolController().info() if i["user_api"] == "blas"}
        assert all(n == 2 for n in before.values()), before
        with threads.blas_threads():
            inside = threadpoolctl.ThreadpoolController().info()
            assert all(i["num_threads"] == 1 for i in inside if i["user_api"] == "blas")
        after = {i["filepath"]: i["num_threads"] for i in threadpoolctl.ThreadpoolController().info() if i["user_api"] == "blas"}
        assert after == before
