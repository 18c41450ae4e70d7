"""fig5.png: legend of NOGO reasons, extrapolated hatching, title wrapping, ground aspect."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from rasterio.crs import CRS
from rasterio.transform import from_origin
from rasterio.windows import Window

from snowmap.codes import REASON_BELLY, REASON_TRACTION
from snowmap.io.read import Grid
from snowmap.plots.maps import PALETTES, Preview, ground_aspect, plot_fig5, wrapped_title

LONG = ("HEMTT M977A4 10-ton 8x8 cargo truck, A-kit cab, laden to 69,000 lb, with a very long "
        "description that used to run off both sides of the figure (gglunds ... fully lad)")


def block(shape=(60, 80)):
    """Left third GO (speed 5-40 km/h), middle traction NOGO, right belly NOGO; the top
    half outside the validity ranges; one nodata column."""
    rows, cols = shape
    speed = np.tile(np.linspace(5, 40, cols, dtype=np.float32), (rows, 1))
    nogo = np.zeros(shape, np.uint8)
    reason = np.zeros(shape, np.uint8)
    third = cols // 3
    nogo[:, third:] = 1
    speed[:, third:] = 0
    reason[:, third:2 * third] = REASON_TRACTION
    reason[:, 2 * third:] = REASON_BELLY
    valid = np.zeros(shape, np.uint8)
    valid[: rows // 2] = 1
    nogo[:, -1], reason[:, -1], valid[:, -1] = 255, 255, 255
    speed[:, -1] = np.nan
    return {"speed": speed, "nogo": nogo, "reason": reason, "valid_range": valid}


def preview(crs="EPSG:32611", origin=(320000.0, 4160000.0), size=50.0, scenarios=("nochains",)):
    grid = Grid(CRS.from_user_input(crs), from_origin(*origin, size, size), 80, 60)
    p = Preview(grid, scenarios)
    for s in scenarios:
        p.add(s, Window(0, 0, 80, 60), block())
    return p


def colour_pixels(png, hex_colour):
    rgb = np.asarray(Image.open(png).convert("RGB")).reshape(-1, 3)
    target = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(rgb.astype(int) - target).sum(axis=1) <= 6).sum())


@pytest.mark.parametrize("palette", sorted(PALETTES))
def test_belly_and_traction_are_drawn_apart_and_in_the_legend(tmp_path, palette):
    png = plot_fig5(preview(), tmp_path / "f.png", "truck\n(updated NRMM snow model)",
                    date="2019-04-01", palette=palette)
    colours = PALETTES[palette].reasons
    for code in (REASON_TRACTION, REASON_BELLY):
        assert colour_pixels(png, colours[code]) > 500, code  # map area and legend patch
    assert colours[REASON_TRACTION] != colours[REASON_BELLY]


def test_extrapolated_pixels_are_hatched(tmp_path):
    hatched = plot_fig5(preview(), tmp_path / "a.png", "t")
    p = preview()
    p.valid_range["nochains"][:] = 0
    plain = plot_fig5(p, tmp_path / "b.png", "t")
    a, b = (np.asarray(Image.open(f).convert("L"), dtype=int) for f in (hatched, plain))
    # Hatch lines darken pixels in the top half of the map (and the legend's swatch).
    assert ((a < b - 40).sum()) > 1000


def test_long_titles_wrap_and_keep_every_word():
    text = wrapped_title(LONG + "\n(updated NRMM snow model)", "2019-04-01",
                         CRS.from_epsg(32611), width_in=6.4)
    lines = text.split("\n")
    assert len(lines) >= 4 and max(map(len, lines)) <= int(6.4 * 72 / (12 * 0.55))
    assert text.split() == (LONG + " (updated NRMM snow model) snow date: 2019-04-01 CRS: "
                            "EPSG:32611").split()


def test_geographic_maps_keep_the_ground_aspect():
    assert ground_aspect(CRS.from_epsg(32611), (0, 1, 0, 1)) == 1.0
    assert ground_aspect(CRS.from_epsg(4326), (10.0, 11.0, 59.0, 61.0)) == pytest.approx(2.0)


def test_geographic_figure_is_drawn(tmp_path):
    png = plot_fig5(preview("EPSG:4326", (10.0, 61.0), 0.001), tmp_path / "g.png", "t")
    assert colour_pixels(png, PALETTES["colourblind"].reasons[REASON_BELLY]) > 500


def test_each_range_the_map_leaves_is_listed_on_the_panel(tmp_path, monkeypatch):
    # Issue 19: fig5.png says how much of the map is outside each fitted range (the
    # summary's shares, not the decimated preview's), listing only the ranges it leaves.
    import matplotlib.axes

    texts = []
    original = matplotlib.axes.Axes.text

    def spy(self, x, y, s, *args, **kwargs):
        texts.append(s)
        return original(self, x, y, s, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "text", spy)
    shares = {"sinkage_depth": 34.9, "mr_axles": 0.0, "mr_clearance": 20.5, "any": 49.8}
    plot_fig5(preview(), tmp_path / "f.png", "t", extrapolated={"nochains": shares})
    inset = [t for t in texts if t.startswith("outside the fitted ranges")]
    assert len(inset) == 1
    assert "sinkage_depth 34.9 %" in inset[0] and "mr_clearance 20.5 %" in inset[0]
    assert "mr_axles" not in inset[0]


def test_the_hatch_covers_exactly_the_masked_pixels():
    # _hatch draws one rectangle per run of masked pixels in a row (it was a contour of
    # the mask, decimated to HATCH_MAX_CELLS cells; the preview is now at most
    # PREVIEW_MAX_PIXELS a side, about a panel's pixels).
    import matplotlib.pyplot as plt
    from matplotlib.patches import PathPatch

    from snowmap.plots import maps

    p = preview()
    rng = np.random.default_rng(3)
    mask = rng.random((60, 80)) < 0.4
    mask[:, 0] = mask[:, -1] = True  # runs touching both map edges
    fig, ax = plt.subplots()
    maps._hatch(ax, p, mask)
    (patch,) = [a for a in ax.get_children() if isinstance(a, PathPatch)]
    assert patch.get_hatch() == maps.HATCH
    t = p.grid.transform
    rows, cols = np.mgrid[0:60, 0:80]
    centres = np.column_stack([t.c + t.a * p.step * (cols.ravel() + 0.5),
                               t.f + t.e * p.step * (rows.ravel() + 0.5)])
    inside = patch.get_path().contains_points(centres).reshape(mask.shape)
    plt.close(fig)
    assert (inside == mask).all()


def test_previews_are_decimated_to_about_a_panel():
    from snowmap.plots import maps

    grid = Grid(CRS.from_epsg(32611), from_origin(320000.0, 4160000.0, 1.0, 1.0), 8192, 4096)
    p = Preview(grid, ("chains",))
    assert p.step == 14 and p.nogo["chains"].shape == (293, 586)
    assert max(p.nogo["chains"].shape) <= maps.PREVIEW_MAX_PIXELS
