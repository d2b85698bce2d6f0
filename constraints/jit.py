"""Numba kernels compiled on first use, not at import: ``import constraints``, ``import search``
and ``import trajopt`` load no compiler, and a program that never calls a kernel never pays for
numba."""

from __future__ import annotations

__all__ = ["lazy_kernel"]


def lazy_kernel(fn, helpers=()):
    """A function of no arguments that returns fn compiled by numba (nopython, cached on disk,
    releasing the GIL while it runs), compiling it on its first call: ``_kernel =
    lazy_kernel(_f)``, then ``_kernel()(args)``. Without the GIL released, a kernel of the
    planning process kept the worker pool's feeder thread from handing flights over: the
    mission's outdoor flights started 18 ms after they were submitted, 2 ms with it.

    helpers: the plain functions of fn's own module that fn calls; numba reads a callee from
    the module's globals, so each is compiled first and its global name bound to the compiled
    function (which Python code calls as before)."""
    compiled = None

    def kernel():
        nonlocal compiled
        if compiled is None:
            from numba import njit

            names = fn.__globals__
            for helper in helpers:
                # numba's disk cache is keyed by the kernel's own file: a helper from another
                # module would be read stale from it after that module changed
                assert helper.__module__ == fn.__module__, f"{helper.__name__}: not of {fn.__module__}"
                if names.get(helper.__name__) is helper:
                    names[helper.__name__] = njit(cache=True, nogil=True)(helper)
            compiled = njit(cache=True, nogil=True)(fn)
        return compiled

    kernel.__doc__ = fn.__doc__
    kernel.__name__ = getattr(fn, "__name__", "kernel")
    return kernel
