"""snowmap: vehicle mobility maps over snow.

Physics lives in :mod:`snowmap.physics` (pure numba functions, no I/O), per-pixel
kernels in :mod:`snowmap.kernels`, block streaming in :mod:`snowmap.engine`, file
handling in :mod:`snowmap.io` and the command line in :mod:`snowmap.cli`.
"""

from snowmap.jitcache import use_versioned_cache

__version__ = "0.1.0"

use_versioned_cache()  # before any kernel module is imported (see snowmap.jitcache)
