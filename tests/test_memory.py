"""The allocator tuning of snowmap.engine.memory: a window's freed arrays are reused."""

import subprocess
import sys

import pytest

# A window's worth of fresh arrays (6 x 8 MB), allocated and freed again and again; the
# minor page faults of the repeats after two warm-up rounds, per round.
SCRIPT = """
import resource, numpy as np
from snowmap.engine.memory import reuse_freed_memory
assert reuse_freed_memory()
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for repeat in range(12):
    if repeat == 2:
        start = faults()
    arrays = [np.ones(1 << 20) for _ in range(6)]
    del arrays
print((faults() - start) / 10)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_window_arrays_are_reused_without_page_faults():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True)
    # 48 MB of fresh pages would be 12288 faults a round (about 3000 untuned, measured).
    assert float(out.stdout) < 100
