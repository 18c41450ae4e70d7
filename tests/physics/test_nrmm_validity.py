"""Validity ranges of Sec. 3.1 and 3.2 (docs/models.md note 7) as a bitmask."""

import numpy as np

from snowmap.physics.nrmm.validity import (
    BITS,
    RANGES,
    out_of_range_areas,
    out_of_range_mask,
    out_of_range_names,
    out_of_range_shares,
)


def test_table_matches_note7():
    by_name = {r.name: (r.low, r.high) for r in RANGES}
    assert by_name == {
        "sinkage_depth": (0.035, 0.64), "sinkage_density": (90.0, 410.0),
        "sinkage_width": (0.156, 0.62), "sinkage_pressure": (13.3, 413.7),
        "mr_depth": (0.15, 0.553), "mr_density": (110.0, 360.0), "mr_width": (0.254, 0.62),
        "mr_axles": (2.0, 5.0), "mr_clearance": (0.0, 1.0),
    }


def test_inside_every_range():
    # 30 cm, 250 kg/m^3, 0.36 m tire, 250 kPa, 3 axles, 0.35 m clearance.
    assert out_of_range_mask(0.30, 250.0, 0.36, 250.0, 3.0, 0.35) == 0


def test_each_violation_sets_its_bit():
    # 2 cm: below both depth ranges.
    mask = out_of_range_mask(0.02, 250.0, 0.36, 250.0, 3.0, 0.35)
    assert out_of_range_names(mask) == ["sinkage_depth", "mr_depth"]
    # 400 kg/m^3 is inside the sinkage range (<= 410) but above the MR range (<= 360).
    mask = out_of_range_mask(0.30, 400.0, 0.36, 250.0, 3.0, 0.35)
    assert mask == BITS["mr_density"]
    # 0.2 m wide: inside sinkage (>= 0.156), below MR (>= 0.254); 450 kPa above 413.7.
    mask = out_of_range_mask(0.30, 250.0, 0.2, 450.0, 3.0, 0.35)
    assert out_of_range_names(mask) == ["sinkage_pressure", "mr_width"]
    # 40 cm of snow under a 35 cm clearance.
    mask = out_of_range_mask(0.40, 250.0, 0.36, 250.0, 3.0, 0.35)
    assert mask == BITS["mr_clearance"]


def test_the_clearance_bit_is_that_of_the_quotient_at_its_edges():
    # The mask compares the depth with the clearance instead of dividing (one division per
    # map pixel fewer): it must flag exactly what depth / clearance outside [0, 1] flags,
    # also one ulp either side of the edge.
    for clearance in (0.35, 0.5, 1.0 / 3.0, 0.2917, 1e-3):
        for depth in (clearance, np.nextafter(clearance, 0.0), np.nextafter(clearance, 1.0),
                      0.0, 0.5 * clearance, 2.0 * clearance):
            ratio = depth / clearance
            flagged = bool(out_of_range_mask(depth, 250.0, 0.36, 250.0, 3.0, clearance)
                           & BITS["mr_clearance"])
            assert flagged == (ratio < 0.0 or ratio > 1.0), (depth, clearance)


def test_one_axle_is_outside_the_mr_fit():
    # N_a = 1 (a one-axle wheeled vehicle, or any tracked one: snowmap's N_a for tracks) is
    # outside the 2-5 axles of the MR data ([1] Sec. 3.2), so it is flagged.
    mask = out_of_range_mask(0.30, 250.0, 0.36, 250.0, 1.0, 0.35)
    assert out_of_range_names(mask) == ["mr_axles"]


def test_out_of_range_shares_per_range_from_the_bitmask():
    # Four mapped pixels of 1 m^2 and one nodata pixel: one too deep for both fits, one with
    # a single axle, two inside. Shares in % of the 4 m^2 mapped.
    deep = BITS["sinkage_depth"] | BITS["mr_depth"]
    masks = np.array([[deep, BITS["mr_axles"], 0, 0, deep]])
    mapped = np.array([[True, True, True, True, False]])
    shares = out_of_range_shares(out_of_range_areas(masks, mapped, np.ones(1)), 4.0)
    assert shares["sinkage_depth"] == shares["mr_depth"] == shares["mr_axles"] == 25.0
    assert shares["any"] == 50.0 and shares["mr_width"] == 0.0
