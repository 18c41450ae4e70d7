"""Fig. 5-style speed maps: one panel per chain scenario, side by side, one colour scale.

GO pixels show their speed; NOGO pixels the reason they stop (traction, belly,
torque), each its own colour; nodata is left white; pixels whose inputs lie outside
the model's validity ranges (extrapolated) are hatched. Each panel has a scale bar and
a (grid) north arrow; the title gives the vehicle, the model, the snow date and the CRS,
wrapped to the figure's width. On a geographic CRS the aspect is that of the ground
(1 / cos(latitude)), not of the degrees.

Two palettes: ``colourblind`` (the default) keeps GO and NOGO apart on the blue-yellow
axis that colour-blind readers see (GO speeds in blues from ColorBrewer's Blues; NOGO in
P. Tol's colour-blind-safe red and yellow, told apart by lightness too), ``classic`` is
the red / orange-to-green look of the paper's Fig. 5.

The engine keeps a decimated copy of the bands while it streams the blocks
(:class:`Preview`, every ``step``-th pixel, at most ``max_pixels`` on the long side), so
the figure costs flat memory however large the map.
"""

from __future__ import annotations

import logging
import math
import textwrap
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import BoundaryNorm, LinearSegmentedColormap, ListedColormap, Normalize  # noqa: E402
from matplotlib.patches import Patch, PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar  # noqa: E402
from PIL import Image  # noqa: E402
from PIL.PngImagePlugin import PngInfo  # noqa: E402

from snowmap.catalogue import SCENARIO_LABELS, output_name  # noqa: E402
from snowmap.codes import NOGO_GO, NOGO_NODATA, NOGO_NOGO, REASON_BELLY, REASON_TORQUE, REASON_TRACTION  # noqa: E402
from snowmap.io.slope import pixel_size_m  # noqa: E402

log = logging.getLogger("snowmap")

VALID_NODATA = 255
REASON_LABELS = {REASON_TRACTION: "NOGO: traction (pull < resistance)",
                 REASON_BELLY: "NOGO: belly (on the snow)",
                 REASON_TORQUE: "NOGO: torque (motors too weak)"}
HATCH = "//"
# The preview's long side at most, a little more than a panel's side in pixels (the
# two-panel figure's are 505 px at DPI): drawn with nearest-neighbour resampling, a finer
# preview shows no more and cost 3x as much to resample (1200 px: 1 s of a run).
PREVIEW_MAX_PIXELS = 600
DPI = 110
TITLE_PT = 12


@dataclass(frozen=True)
class Palette:
    speed: LinearSegmentedColormap
    reasons: dict  # reason code -> colour of its NOGO pixels


PALETTES = {
    "colourblind": Palette(
        LinearSegmentedColormap.from_list(
            "snowmap_speed_cb", ["#c6dbef", "#6baed6", "#2171b5", "#08306b"]),
        {REASON_TRACTION: "#cc3311", REASON_BELLY: "#eecc66", REASON_TORQUE: "#000000"}),
    "classic": Palette(
        LinearSegmentedColormap.from_list(
            "snowmap_speed", ["#f28e2b", "#ffd92f", "#a6d96a", "#1a9850"]),
        {REASON_TRACTION: "#d7191c", REASON_BELLY: "#7b3294", REASON_TORQUE: "#fd8d3c"}),
}
DEFAULT_PALETTE = "colourblind"
# The default palette's GO ramp and NOGO colour, for figures drawn from the speed band
# alone (the route figures), which cannot tell NOGO reasons apart.
SPEED_CMAP = PALETTES[DEFAULT_PALETTE].speed
NOGO_CMAP = ListedColormap([PALETTES[DEFAULT_PALETTE].reasons[REASON_TRACTION]])


class Preview:
    """Nearest-neighbour decimation of the speed, NOGO, reason and validity bands, filled
    block by block."""

    def __init__(self, grid, scenarios, max_pixels: int = PREVIEW_MAX_PIXELS):
        self.grid = grid
        self.step = max(1, math.ceil(max(grid.width, grid.height) / max_pixels))
        shape = (math.ceil(grid.height / self.step), math.ceil(grid.width / self.step))
        self.speed = {s: np.full(shape, np.nan, np.float32) for s in scenarios}
        self.nogo = {s: np.full(shape, NOGO_NODATA, np.uint8) for s in scenarios}
        self.reason = {s: np.full(shape, 255, np.uint8) for s in scenarios}
        self.valid_range = {s: np.full(shape, VALID_NODATA, np.uint8) for s in scenarios}

    def add(self, scenario: str, window, block: dict) -> None:
        r0, c0 = int(window.row_off), int(window.col_off)
        # First kept row/column inside the window: the next multiple of the step.
        rs, cs = -r0 % self.step, -c0 % self.step
        rows = slice(rs, int(window.height), self.step)
        cols = slice(cs, int(window.width), self.step)
        pr, pc = (r0 + rs) // self.step, (c0 + cs) // self.step
        speed = block["speed"][rows, cols]
        target = (slice(pr, pr + speed.shape[0]), slice(pc, pc + speed.shape[1]))
        self.speed[scenario][target] = speed
        for band in ("nogo", "reason", "valid_range"):
            if band in block:
                getattr(self, band)[scenario][target] = block[band][rows, cols]

    @property
    def extent(self):
        """Map extent of the decimated array: each kept pixel stands for ``step`` pixels."""
        t = self.grid.transform
        rows, cols = next(iter(self.nogo.values())).shape
        xs = (t.c, t.c + t.a * cols * self.step)
        ys = (t.f, t.f + t.e * rows * self.step)
        return min(xs), max(xs), min(ys), max(ys)


def plot_fig5(preview: Preview, out_png: Path, title: str, date: str | None = None,
              palette: str = DEFAULT_PALETTE,
              extrapolated: Mapping[str, Mapping[str, float]] | None = None) -> Path:
    """Draw the panels of ``preview`` (one per chain scenario) into ``out_png``.

    ``title`` may hold several lines; each is wrapped to the figure's width. ``date`` is
    the snow date shown in the title (``"not given"`` when None). ``extrapolated`` is, per
    scenario, the summary's ``extrapolated_percent`` (share of the mapped area outside each
    fitted range, and ``"any"``): a panel then states those of the whole map (not of the
    decimated preview) and lists every range the map leaves in an inset.
    """
    colours = PALETTES[palette]
    scenarios = list(preview.speed)
    go_speeds = [preview.speed[s][preview.nogo[s] == NOGO_GO] for s in scenarios]
    vmax = max([float(v.max()) for v in go_speeds if v.size] or [1.0])
    crs = preview.grid.crs
    geographic = crs is not None and crs.is_geographic
    width_in = 6.4 * len(scenarios)
    fig, axes = plt.subplots(1, len(scenarios), figsize=(width_in, 6.9), dpi=DPI,
                             squeeze=False, constrained_layout=True)
    codes = sorted(colours.reasons)
    reason_cmap = ListedColormap([colours.reasons[c] for c in codes])
    reason_norm = BoundaryNorm([c - 0.5 for c in codes] + [codes[-1] + 0.5], len(codes))
    speeds = ScalarMappable(Normalize(0.0, vmax), colours.speed)
    # One lookup table for a panel's one RGBA image: the speed colours, then a colour per
    # reason code, then transparent (the white axes show through).
    lut = np.concatenate([colours.speed(np.arange(colours.speed.N), bytes=True),
                          np.zeros((257, 4), np.uint8)])
    for c in codes:
        lut[colours.speed.N + c] = reason_cmap(reason_norm(c), bytes=True)
    present = {REASON_TRACTION}
    extrapolated_any = False
    for ax, s in zip(axes[0], scenarios):
        nogo, reason = preview.nogo[s], preview.reason[s]
        stopped = (nogo == NOGO_NOGO) & np.isin(reason, codes)
        present |= {int(c) for c in np.unique(reason[stopped])}
        ax.imshow(lut[_lut_index(preview.speed[s], nogo, reason, stopped, vmax,
                                 colours.speed.N)],
                  extent=preview.extent, interpolation="nearest")
        mapped = nogo != NOGO_NODATA
        outside = mapped & (preview.valid_range[s] == 1)
        if outside.any():
            extrapolated_any = True
            _hatch(ax, preview, outside)
        n = int(mapped.sum())
        pct = 100.0 * int((nogo == NOGO_NOGO).sum()) / n if n else 0.0
        ext = 100.0 * int(outside.sum()) / n if n else 0.0
        shares = (extrapolated or {}).get(s) or {}
        if "any" in shares:
            ext = shares["any"]
        # Every range at least 0.05 % of the map leaves (as printed, to 0.1 %); top left,
        # clear of the scale bar and the north arrow.
        ranges = [(name, pct) for name, pct in shares.items() if name != "any" and pct >= 0.05]
        if ranges:
            ax.text(0.01, 0.99, "outside the fitted ranges\n(% of the mapped area):\n"
                    + "\n".join(f"{name} {pct:.1f} %" for name, pct in ranges),
                    transform=ax.transAxes, fontsize=7, va="top", ha="left",
                    bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "#555555"})
        label = SCENARIO_LABELS.get(s, s)
        log.info("%s%.1f %% of the mapped area is extrapolated (an input outside the model's "
                 "validity ranges; %s.tif)%s", f"{label}: " if label else "", ext,
                 output_name("valid_range", s),
                 "" if preview.step == 1 else f", from every {preview.step}th pixel")
        ax.set_title(f"{label + ': ' if label else ''}NOGO {pct:.1f} % of the mapped area\n"
                     f"extrapolated (hatched): {ext:.1f} % of the mapped area", fontsize=10)
        ax.set_xlabel("longitude [deg]" if geographic else "easting [m]")
        ax.set_ylabel("latitude [deg]" if geographic else "northing [m]")
        ax.ticklabel_format(style="plain", useOffset=False)
        ax.tick_params(axis="x", labelrotation=30)
        ax.set_facecolor("white")
        ax.set_aspect(ground_aspect(crs, preview.extent))
        _scale_bar(ax, preview)
        _north_arrow(ax)
    bar = fig.colorbar(speeds, ax=axes[0].tolist(), shrink=0.8, label="GO speed [km/h]")
    bar.ax.tick_params(labelsize=9)
    handles = [Patch(facecolor=colours.reasons[c], edgecolor="none", label=REASON_LABELS[c])
               for c in codes if c in present]
    handles.append(Patch(facecolor="white", edgecolor="#555555", label="nodata"))
    if extrapolated_any:
        handles.append(Patch(facecolor="none", edgecolor="#333333", hatch=HATCH,
                             label="extrapolated (outside validity ranges)"))
    fig.legend(handles=handles, loc="outside lower center", fontsize=9, frameon=False,
               ncol=min(len(handles), 2 if len(scenarios) == 1 else 3))
    fig.get_layout_engine().set(h_pad=0.08)
    fig.suptitle(wrapped_title(title, date, crs, width_in), fontsize=TITLE_PT)
    save_png(fig, out_png)
    plt.close(fig)
    return out_png


def save_png(fig, out_png) -> None:
    """One draw of ``fig`` (made at the dpi it is saved at, opaque) into an RGB PNG. ``savefig`` draws
    a figure with a layout engine twice, the first time for the layout alone, and makes
    every image both times; a canvas draw lays it out once, then draws. zlib level 3 and
    no alpha channel: half the encoding time of savefig's RGBA at level 6, and a smaller
    file (measured on a 4096^2 run's figure)."""
    canvas = fig.canvas  # Agg: matplotlib.use("Agg") above
    canvas.draw()
    info = PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
    Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3]).save(
        out_png, format="png", compress_level=3, dpi=(fig.dpi, fig.dpi), pnginfo=info)


def _lut_index(speed, nogo, reason, stopped, vmax, n) -> np.ndarray:
    """Per pixel, its row of :func:`plot_fig5`'s lookup table: a GO pixel's speed bin as
    a colormap of ``n`` colours bins it on [0, ``vmax``], ``n`` + code for a NOGO pixel of
    a drawn reason, ``n`` + 256 (transparent) otherwise (nodata, a GO pixel without speed)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        # As Normalize and the colormap bin; a map whose GO speeds are all 0: the first.
        bins = np.clip(speed / np.float32(vmax) * n if vmax > 0 else 0 * speed, 0, n - 1)
        go = (nogo == NOGO_GO) & np.isfinite(speed)
    index = np.full(nogo.shape, n + 256, np.intp)
    index[go] = bins[go].astype(np.intp)
    index[stopped] = n + reason[stopped].astype(np.intp)
    return index


def ground_aspect(crs, extent) -> float:
    """The axes aspect (y units per x unit) that shows the ground undistorted: 1 on a
    projected CRS; 1 / cos(latitude) at the centre of a geographic one, where a degree of
    longitude is cos(latitude) degrees of latitude long."""
    if crs is None or not crs.is_geographic:
        return 1.0
    lat = 0.5 * (extent[2] + extent[3])
    return 1.0 / max(math.cos(math.radians(lat)), 1e-6)


def wrapped_title(title: str, date: str | None, crs, width_in: float) -> str:
    """``title``'s lines plus the snow date and CRS, each wrapped to the figure width."""
    chars = int(width_in * 72 / (TITLE_PT * 0.55))  # an average glyph is ~0.55 em wide
    lines = [*title.split("\n"), f"snow date: {date or 'not given'}   CRS: "
             f"{crs.to_string() if crs else 'unknown'}"]
    return "\n".join(textwrap.fill(line, chars) for line in lines)


def _hatch(ax, preview, mask) -> None:
    """Hatch the pixels of ``mask``: one path of a rectangle per run of hatched pixels in
    a row, along the pixel borders (the contour of the mask this replaced drew the same
    pixels, cost 15x as long to build and held ~150 MB for a 1200 px noisy mask)."""
    edges = np.diff(np.pad(mask.astype(np.int8), ((0, 0), (1, 1))), axis=1)
    rows, starts = np.nonzero(edges == 1)
    ends = np.nonzero(edges == -1)[1]
    t = preview.grid.transform
    x0, x1 = t.c + t.a * preview.step * starts, t.c + t.a * preview.step * ends
    y0, y1 = t.f + t.e * preview.step * rows, t.f + t.e * preview.step * (rows + 1)
    corners = np.stack([np.stack(xy, axis=-1) for xy in
                        ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0))], axis=1)
    codes = np.tile(np.array([MplPath.MOVETO, MplPath.LINETO, MplPath.LINETO, MplPath.LINETO,
                              MplPath.CLOSEPOLY], MplPath.code_type), rows.size)
    with plt.rc_context({"hatch.color": "#444444", "hatch.linewidth": 0.5}):
        # add_artist, not add_patch: the axes' limits are the map's, and add_patch walks
        # every vertex in Python to update them.
        ax.add_artist(PathPatch(MplPath(corners.reshape(-1, 2), codes), facecolor="none",
                                edgecolor="none", hatch=HATCH, transform=ax.transData))


def _scale_bar(ax, preview) -> None:
    """A bar of a round length (1, 2 or 5 x 10^k m) about a quarter of the panel wide."""
    grid = preview.grid
    t = grid.transform
    try:
        dx_m, _ = pixel_size_m(grid.crs, t, grid.height // 2, 1)
    except ValueError:
        return  # a CRS without ground units: no honest scale
    metres_per_unit = float(np.mean(dx_m)) / abs(t.a)
    x0, x1 = preview.extent[:2]
    target = 0.25 * (x1 - x0) * metres_per_unit
    k = 10 ** math.floor(math.log10(target))
    length = max(m * k for m in (1, 2, 5) if m * k <= target)
    label = f"{length / 1000:g} km" if length >= 1000 else f"{length:g} m"
    bar = AnchoredSizeBar(ax.transData, length / metres_per_unit, label, "lower left",
                          pad=0.4, borderpad=0.5, sep=4, frameon=True,
                          size_vertical=0.008 * (preview.extent[3] - preview.extent[2]),
                          fontproperties={"size": 9})
    bar.patch.set_alpha(0.8)
    ax.add_artist(bar)


def _north_arrow(ax) -> None:
    """Grid north (the rasters are north-up)."""
    ax.annotate("N", xy=(0.93, 0.97), xytext=(0.93, 0.85), xycoords="axes fraction",
                ha="center", va="center", fontsize=11, fontweight="bold",
                arrowprops={"facecolor": "black", "edgecolor": "white", "width": 3,
                            "headwidth": 9, "headlength": 8},
                bbox={"boxstyle": "circle,pad=0.15", "facecolor": "white", "edgecolor": "none",
                      "alpha": 0.8})

