"""Keep freed memory in the process's heap (glibc), so that large tensors do not page-fault anew.

glibc's ``malloc`` serves every block above its mmap threshold (at most 32 MB) with a fresh
``mmap`` and returns it to the kernel on ``free``. An update allocates such blocks many times —
a CNN critic's activations on a 2,048-frame minibatch are 26–150 MB each — so every one of them
is zeroed and faulted in, page by page, again: on car-racing's critic fit that was about a third
of the time (one minibatch's forward and backward through the three CNN critics, one thread,
2026-12-18: 2.75–2.90 s against 1.96–2.05 s with the freed memory kept, the machine's load ≈ 4).
:func:`keep_freed_memory` tells glibc to serve large blocks from the heap and not to trim it, so
freed blocks are reused. The numbers computed are the same (the same operations on the same
values); the cost is that the process keeps its peak memory until it ends.

Set ``SPACERL_MALLOC=system`` to leave glibc's defaults alone. Elsewhere than glibc (macOS,
musl, Windows) this does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

__all__ = ["keep_freed_memory", "ENV_VAR"]

#: the environment variable that turns this off (value ``system``)
ENV_VAR = "SPACERL_MALLOC"
#: mallopt's parameters (glibc's malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4

_done: bool | None = None


def keep_freed_memory() -> bool:
    """Ask glibc to keep freed memory for reuse (once per process); True when it took effect."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if os.environ.get(ENV_VAR, "").strip().lower() == "system" or not sys.platform.startswith("linux"):
        return _done
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return _done
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # no mmap for large blocks (they come from the heap), and never give the heap's top back
    _done = bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, 2**31 - 1))
    return _done
