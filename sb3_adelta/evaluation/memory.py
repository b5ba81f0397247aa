"""Keep freed memory in the process for the next array of the same size (glibc's malloc only).

A batched step allocates and frees a few dozen temporaries of ~0.1–1 MB each (5000 rows × 29
features is 1.2 MB). glibc's defaults hand such blocks back to the kernel (``munmap`` above a
dynamic threshold, ``sbrk`` trimming of the heap's top), and the next step pays a page fault for
every 4 KiB it touches again, which can cost a basis evaluation several times its arithmetic
(``python benchmarks/bench_sweep.py --env bicycle`` shows the effect). ``mallopt`` (see mallopt(3))
keeps those blocks in the process instead.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3  # glibc's <malloc.h>
TRIM_THRESHOLD = 512 * 2**20  # free heap top kept before trimming
TOP_PAD = 64 * 2**20  # extra heap requested per sbrk
MMAP_THRESHOLD = 32 * 2**20  # blocks below this come from the heap (glibc's maximum on 64-bit)

_applied: bool | None = None


def retain_freed_memory() -> bool:
    """Ask glibc to keep freed blocks for reuse; True when applied (once per process), False off glibc.

    Process-wide and harmless to call again. The cost is memory: up to :data:`TRIM_THRESHOLD` of
    freed heap stays mapped.
    """
    global _applied
    if _applied is None:
        _applied = False
        if sys.platform.startswith("linux"):
            try:
                libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
                if hasattr(libc, "gnu_get_libc_version") and hasattr(libc, "mallopt"):
                    settings = ((_M_MMAP_THRESHOLD, MMAP_THRESHOLD), (_M_TRIM_THRESHOLD, TRIM_THRESHOLD),
                                (_M_TOP_PAD, TOP_PAD))
                    _applied = all(libc.mallopt(option, value) == 1 for option, value in settings)
            except OSError:  # no loadable C library: leave the allocator alone
                pass
    return _applied
