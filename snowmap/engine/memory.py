"""Keep the memory a run frees for its next window, instead of handing it back to the OS.

A run allocates the same few-megabyte arrays for every window (the inputs in float64, the
kernels' outputs, the halved overviews) and frees them a window later. glibc's allocator
gives memory above its trim threshold back to the kernel and takes large blocks straight
from ``mmap``, so each window's arrays started on fresh pages, which the kernel faults in
and zeroes one by one: about 2.3 minor faults per pixel of a 4096^2 run and a sixth of its
CPU time in the kernel (measured with ``/usr/bin/time`` and ``perf``). With the largest
mmap threshold glibc accepts (32 MiB on 64-bit) and no trimming, freed blocks are reused;
a process's resident memory then stays at its peak (each thread's arena at its own) until
it ends, which for a map run is its peak anyway (measured: the same or lower).

It is a setting of the whole process, never undone: ``snowmap`` sets it when it is the
process (``cli.main`` from the command line) and in the worker processes of its own dask
LocalCluster; a program that calls the API or ``run_scenario``, or a shared dask cluster,
keeps its allocator as it is.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import sys

# mallopt(3) parameters and glibc's largest mmap threshold on 64-bit (HEAP_MAX_SIZE / 2).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD_MAX = 32 << 20
NEVER_TRIM = 2**31 - 1  # the parameter is an int: the largest one


@functools.cache
def reuse_freed_memory() -> bool:
    """Tune glibc's allocator as the module docstring says (once per process); False where
    the C library is not glibc (macOS, Windows, musl), which is left as it is."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX)) and \
        bool(mallopt(M_TRIM_THRESHOLD, NEVER_TRIM))
