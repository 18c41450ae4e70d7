"""Where numba keeps snowmap's compiled kernels: one folder per version of the compiled code.

numba's ``cache=True`` checks a cached function against its own source file only. The map
kernels inline physics from other files (``physics/`` into ``kernels/``), so after an edit
or a ``git pull`` that changes only the physics, numba would load the old kernels, and a map
would silently disagree with ``snowmap point``. So, unless ``NUMBA_CACHE_DIR`` is set,
importing snowmap points numba's cache at ``$SNOWMAP_CACHE_DIR/numba/<digest>`` (default
``~/.cache/snowmap``), the digest hashing every snowmap source file: any change compiles
afresh into a new folder (compiled code also freezes constants of files that do not use
numba themselves, such as ``codes.py``, so no file can be left out safely). numba's own key still holds the CPU, so
one folder serves several CPUs. With ``SNOWMAP_CACHE_DIR`` empty numba keeps its default
place (beside the sources), stale-prone as above.

numba's cache folder is process-wide: a user's own ``cache=True`` functions imported after
snowmap are cached there too (harmless: numba keys them by their own files).
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
DIGEST_CHARS = 16


def compiled_sources_digest(package: Path = PACKAGE) -> str:
    """Hex digest of every ``.py`` file under ``package``, with its relative path (a moved or
    renamed kernel is a change too)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:DIGEST_CHARS]


def numba_cache_folder() -> Path | None:
    """The folder :func:`use_versioned_cache` gives numba (None: leave numba's default)."""
    root = os.environ.get("SNOWMAP_CACHE_DIR",
                          os.path.join(os.path.expanduser("~"), ".cache", "snowmap"))
    if not root:
        return None
    return Path(root) / "numba" / compiled_sources_digest()


def use_versioned_cache() -> None:
    """Point numba's cache at :func:`numba_cache_folder` unless ``NUMBA_CACHE_DIR`` is set.

    Must run before any ``@njit(cache=True)`` of snowmap is decorated (numba picks a
    function's cache folder then): ``snowmap/__init__.py`` calls it. The environment
    variable is set too, so that child processes (dask workers, the CLI in a subprocess)
    use the same folder.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = numba_cache_folder()
    if folder is None:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # imported before snowmap: its config has read the env already
        sys.modules["numba"].config.CACHE_DIR = str(folder)
