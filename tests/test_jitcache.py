"""numba's cache follows every source: an edit of the physics alone never loads the
old kernels (a map would no longer equal `snowmap point`)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from snowmap.jitcache import compiled_sources_digest

REPO = Path(__file__).resolve().parents[1]


def test_digest_follows_every_source(tmp_path):
    package = tmp_path / "pkg"
    (package / "physics").mkdir(parents=True)
    physics = package / "physics" / "law.py"
    physics.write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x\n")
    codes = package / "codes.py"  # no numba here, but compiled code freezes its constants
    codes.write_text("GO = 0\n")
    before = compiled_sources_digest(package)
    codes.write_text("GO = 1\n")
    assert compiled_sources_digest(package) != before
    changed = compiled_sources_digest(package)
    physics.write_text(physics.read_text().replace("return x", "return 2 * x"))
    assert compiled_sources_digest(package) != changed
    changed = compiled_sources_digest(package)
    physics.rename(package / "physics" / "other.py")
    assert compiled_sources_digest(package) != changed
    changed = compiled_sources_digest(package)
    (package / "notes.txt").write_text("not a source")
    assert compiled_sources_digest(package) == changed


def _cache_dir_of_child(env) -> str:
    code = ("import numba, snowmap.physics.snow as s; s.snow_column_valid(0.5, 300.0); "
            "print(numba.config.CACHE_DIR)")
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, cwd=REPO, check=True)
    return child.stdout.strip()


def test_snowmap_points_numba_at_a_folder_per_source_version(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["SNOWMAP_CACHE_DIR"] = str(tmp_path)
    folder = Path(_cache_dir_of_child(env))
    assert folder == tmp_path / "numba" / compiled_sources_digest()
    assert list(folder.rglob("*.nbi"))  # the compiled function was cached there
    # A folder the user chose is kept.
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    assert _cache_dir_of_child(env) == str(tmp_path / "mine")
