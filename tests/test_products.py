"""Run summaries: the one-pass sums equal numpy's sums of the boolean selections, to the bit."""

from __future__ import annotations

import numpy as np

from snowmap.codes import NOGO_GO, NOGO_NODATA, NOGO_NOGO
from snowmap.physics.nrmm.validity import BITS, out_of_range_areas
from snowmap.products import ChainComparison, ScenarioSummary


def blocks(seed, shape=(97, 131)):
    rng = np.random.default_rng(seed)
    nogo = rng.choice(np.array([NOGO_GO, NOGO_NOGO, NOGO_NODATA], np.uint8), shape)
    speed = np.where(nogo == NOGO_GO, rng.uniform(0, 60, shape), 0).astype(np.float32)
    return {"nogo": nogo, "speed": speed, "reason": np.where(nogo == NOGO_NODATA, 255, 0).astype(np.uint8),
            "valid_range": rng.integers(0, 2, shape, dtype=np.uint8),
            "bulldozing_nogo": rng.integers(0, 2, shape, dtype=np.uint8),
            "out_of_range": rng.integers(0, 1 << len(BITS), shape, dtype=np.uint16)}


def test_extrapolated_and_bulldozing_areas_are_numpys_selection_sums():
    # What ScenarioSummary summed before its one-pass gathering (issue 22).
    a, area = blocks(1), np.linspace(9.0, 11.0, 97)[:, None] ** 1.7
    s = ScenarioSummary("nochains")
    s.add(a, area)
    row = np.broadcast_to(area, a["nogo"].shape)
    mapped = a["nogo"] != NOGO_NODATA
    assert s.outside_m2[-1] == float(row[mapped & (a["valid_range"] == 1)].sum())
    assert s.bulldozing_nogo_m2 == float(row[a["bulldozing_nogo"] == 1].sum())


def test_out_of_range_areas_are_the_weighted_bincount():
    a, area = blocks(2), np.linspace(9.0, 11.0, 97) ** 1.3
    mapped = a["nogo"] != NOGO_NODATA
    weights = np.where(mapped, area[:, None], 0.0)
    per_value = np.bincount(a["out_of_range"].astype(np.intp).ravel(), weights=weights.ravel())
    values = np.arange(per_value.size)
    expected = [float(per_value[(values & b) != 0].sum()) for b in BITS.values()]
    got = out_of_range_areas(a["out_of_range"], mapped, area)
    assert got.tolist() == expected + [float(per_value[1:].sum())]


def test_chain_comparison_speed_sums_are_numpys_selection_sums():
    without, with_ = blocks(3), blocks(4)
    c = ChainComparison()
    c.add(without, with_, np.ones((97, 1)))
    both = (without["nogo"] == NOGO_GO) & (with_["nogo"] == NOGO_GO)
    newly = (without["nogo"] == NOGO_NOGO) & (with_["nogo"] == NOGO_GO)
    assert c.both_pixels == int(both.sum()) and c.newly_go_pixels == int(newly.sum())
    assert c.both_speed_sum["nochains"] == float(without["speed"][both].sum(dtype=np.float64))
    assert c.both_speed_sum["chains"] == float(with_["speed"][both].sum(dtype=np.float64))
    assert c.newly_go_speed_sum == float(with_["speed"][newly].sum(dtype=np.float64))
