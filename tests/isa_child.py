"""Child process of tests/test_isa.py, run with ``NUMBA_CPU_NAME`` (and an empty
``NUMBA_CPU_FEATURES``) set to the instruction set under test, and a fresh cache folder.

``python tests/isa_child.py REGISTER RUN``: compiles the NRMM map kernel as a map run does,
prints the number of wide packed float64 instructions on REGISTER (ymm or zmm) and on zmm
in each pass, then, if RUN is 1 (the host can execute the target's code), maps a block
that covers shallow, deep and belly-deep snow for both models and both sinkages, and
prints the pixels whose products differ from ``nrmm_point`` (the pixel-by-pixel model of
``snowmap point``), as JSON on the last line.
"""

from __future__ import annotations

import json
import re
import sys

import numpy as np
from asm import own_assembly

from snowmap.codes import (
    MODEL_LEGACY,
    MODEL_UPDATED,
    SINKAGE_BOUNDED,
    SINKAGE_UNBOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.kernels import nrmm as kernels
from snowmap.physics.nrmm.model import belly_table, nrmm_point
from snowmap.vehicles import load_vehicle

# The deep-snow pass by its vectorised loop, _deep_columns (see tests/test_kernels.py).
PASSES = ("_fast_pass_updated", "_scenario_pass", "_deep_columns")
PRODUCTS = ("speed", "sinkage", "resistance", "drawbar", "belly_drag", "reason", "nogo")


def packed(asm: str, register: str) -> int:
    return len(re.findall(r"\bv(?:mul|add|sub)pd\s+%" + register, asm))


def block():
    """Depth 0-2.4 m (a belly-deep truck beyond 1 m), density 80-450 kg/m^3, slopes 0-30 deg,
    every surface and substrate class (nodata, a convention of the maps, is tested in
    tests/test_kernels.py)."""
    rng = np.random.default_rng(17)
    shape = (12, 40)
    depth = rng.uniform(0.0, 2.4, shape)
    depth[0, :4] = (0.0, 0.02, 0.64, 0.65)
    density = rng.uniform(80.0, 450.0, shape)
    slope = np.radians(rng.uniform(0.0, 30.0, shape))
    surface = rng.integers(-1, 3, shape).astype(np.int8)
    substrate = rng.integers(-1, 4, shape).astype(np.int8)
    return depth, density, slope, surface, substrate


def mismatches(vehicle) -> list[str]:
    depth, density, slope, surface, substrate = block()
    found = []
    for model, sinkage in ((MODEL_UPDATED, SINKAGE_BOUNDED), (MODEL_UPDATED, SINKAGE_UNBOUNDED),
                           (MODEL_LEGACY, SINKAGE_BOUNDED)):
        blocks = kernels.run_nrmm_block(depth, density, slope, vehicle, (0, 1), model,
                                        SURFACE_UNDISTURBED, SUBSTRATE_SOIL, surface=surface,
                                        substrate=substrate, sinkage=sinkage)
        for (i, j), d in np.ndenumerate(depth):
            surf = SURFACE_UNDISTURBED if surface[i, j] < 0 else int(surface[i, j])
            sub = SUBSTRATE_SOIL if substrate[i, j] < 0 else int(substrate[i, j])
            for chains, out in zip((0, 1), blocks):
                r = nrmm_point(d, density[i, j], slope[i, j], surf, sub, chains, model, vehicle,
                               sinkage, belly_table(vehicle, model, sinkage))
                want = (np.float32(r.speed_kmh), np.float32(r.sinkage_m),
                        np.float32(r.total_resistance_n), np.float32(r.drawbar_coefficient),
                        np.float32(r.belly_drag_n), r.reason)
                got = tuple(out[p][i, j] for p in PRODUCTS[:-1])
                if not np.array_equal(np.array(got, np.float64), np.array(want, np.float64),
                                      equal_nan=True):
                    found.append(f"model {model} sinkage {sinkage} pixel {i, j} chains {chains}: "
                                 f"{got} != {want}")
    return found


def main(register: str, run: bool) -> int:
    vehicle = load_vehicle("hemtt").params
    if run:
        found = mismatches(vehicle)
    else:  # compile only: the host cannot run this target's instructions
        depth, density, slope, surface, substrate = block()
        kernels.compile_vectorised(kernels.map_kernel(MODEL_UPDATED, SINKAGE_BOUNDED), (
            depth, density, slope, surface, substrate, SURFACE_UNDISTURBED, SUBSTRATE_SOIL,
            np.zeros(2, np.int64), vehicle, belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED),
            np.empty((2, len(kernels.FLOAT_PRODUCTS)) + depth.shape, np.float32),
            np.empty((2, len(kernels.CODE_PRODUCTS)) + depth.shape, np.uint8), 0, 1))
        found = []
    counts = {}
    for name in PASSES:
        dispatcher = getattr(kernels, name)
        asm = own_assembly(dispatcher)  # the pass itself, not the functions it calls
        counts[name] = {"wide": packed(asm, register), "zmm": packed(asm, "zmm")}
    print(json.dumps({"packed": counts, "mismatches": found}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2] == "1"))
