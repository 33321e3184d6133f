"""Process-wide settings of a training process.

:func:`keep_freed_memory`: glibc's allocator returns every block above its mmap threshold
(at most 32 MB, adapted at run time) to the system when it is freed and trims the heap's top,
so each pixel batch's tens of MB of float32 maps land on fresh pages that the kernel must fault
in and zero again, ~10 ms per 16 MB copy in a gradient step (``pakt-bench-agent``). Raising
both thresholds keeps freed blocks in the heap for reuse (the process's resident memory then
stays at its peak instead of shrinking between steps).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging

log = logging.getLogger(__name__)

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc <malloc.h>
KEEP_BYTES = 1 << 30  # blocks up to 1 GiB come from (and go back to) the heap


def keep_freed_memory() -> bool:
    """Tell glibc's malloc to reuse freed memory instead of returning it to the system; False
    (and nothing changed) where the C library is not glibc."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        log.debug("no glibc mallopt (%s): allocator left as it is", name)
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, KEEP_BYTES)) and bool(mallopt(M_TRIM_THRESHOLD, 2 * KEEP_BYTES))
