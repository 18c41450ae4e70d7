"""Fig. 5-style maps of the probability of GO: without and with chains, side by side.

P(GO) runs orange (certain NOGO) -> pale yellow (even odds) -> blue (certain GO) on one
scale, the QGIS styles' colour-blind-safe "probability" ramp
(:data:`snowmap.io.styles.RAMPS`), with the confidence thresholds (0.1 and 0.9) marked
on the colour bar; nodata is grey. As
for the speed figure (:mod:`snowmap.plots.maps`), :class:`PgoPreview` keeps a decimated
copy of the P(GO) bands while the engine streams the blocks, so memory stays flat.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from snowmap.catalogue import CONFIDENT_GO, CONFIDENT_NOGO, PGO_FIGURE, SCENARIO_LABELS  # noqa: E402
from snowmap.io.styles import RAMPS  # noqa: E402
from snowmap.plots.maps import DPI, PREVIEW_MAX_PIXELS, save_png  # noqa: E402
from snowmap.products import RunConsumer  # noqa: E402

PGO_CMAP = LinearSegmentedColormap.from_list(
    "snowmap_pgo", [(f, tuple(c / 255 for c in rgba)) for f, rgba in RAMPS["probability"]])
NODATA_COLOUR = "#bdbdbd"


class PgoPreview:
    """Nearest-neighbour decimation of each scenario's ``p_go`` band, block by block."""

    def __init__(self, grid, scenarios, max_pixels: int = PREVIEW_MAX_PIXELS):
        self.grid = grid
        self.step = max(1, math.ceil(max(grid.width, grid.height) / max_pixels))
        shape = (math.ceil(grid.height / self.step), math.ceil(grid.width / self.step))
        self.p_go = {s: np.full(shape, np.nan, np.float32) for s in scenarios}

    def add(self, scenario: str, window, p_go: np.ndarray) -> None:
        r0, c0 = int(window.row_off), int(window.col_off)
        rs, cs = -r0 % self.step, -c0 % self.step  # first kept row/column in the window
        kept = p_go[rs::self.step, cs::self.step]
        pr, pc = (r0 + rs) // self.step, (c0 + cs) // self.step
        self.p_go[scenario][pr:pr + kept.shape[0], pc:pc + kept.shape[1]] = kept

    @property
    def extent(self):
        t = self.grid.transform
        rows, cols = next(iter(self.p_go.values())).shape
        xs = (t.c, t.c + t.a * cols * self.step)
        ys = (t.f, t.f + t.e * rows * self.step)
        return min(xs), max(xs), min(ys), max(ys)


class PgoFigure(RunConsumer):
    """``pgo.png`` of a run (:data:`snowmap.catalogue.PGO_FIGURE`): a :class:`PgoPreview`
    of the windows, drawn by :func:`plot_pgo` at the end."""

    files = PGO_FIGURE.files

    def __init__(self, context):
        self.preview = PgoPreview(context.grid, context.scenarios)
        self.samples = context.uncertainty.samples

    def add(self, window, results, pixel_area_m2):
        for s in self.preview.p_go:
            self.preview.add(s, window, results["p_go", s])

    def write(self, out, doc, heading):
        description, model = heading
        plot_pgo(self.preview, out.staged_path(self.files[0]),
                 f"{description}\n({model}, {self.samples} Monte Carlo realisations)")


def plot_pgo(preview: PgoPreview, out_png: Path, title: str) -> Path:
    """Draw one P(GO) panel per chain scenario of ``preview`` into ``out_png``."""
    scenarios = list(preview.p_go)
    crs = preview.grid.crs
    geographic = crs is not None and crs.is_geographic
    # At least 8.5 in wide: one panel would clip a vehicle description in the title.
    fig, axes = plt.subplots(1, len(scenarios), figsize=(max(6.4 * len(scenarios), 8.5), 6.0),
                             dpi=DPI, squeeze=False, constrained_layout=True)
    image = None
    for ax, s in zip(axes[0], scenarios):
        p = preview.p_go[s]
        image = ax.imshow(np.ma.masked_invalid(p), cmap=PGO_CMAP, vmin=0.0, vmax=1.0,
                          extent=preview.extent, interpolation="nearest")
        mapped = np.isfinite(p)
        n = int(mapped.sum())
        go = 100.0 * int((p >= CONFIDENT_GO).sum()) / n if n else 0.0
        nogo = 100.0 * int((p <= CONFIDENT_NOGO).sum()) / n if n else 0.0
        label = SCENARIO_LABELS.get(s, s)
        ax.set_title(f"{label + ': ' if label else ''}GO {go:.0f} %, NOGO {nogo:.0f} %, "
                     f"uncertain {100.0 - go - nogo:.0f} %" if n else label)
        ax.set_xlabel("longitude [deg]" if geographic else "easting [m]")
        ax.set_ylabel("latitude [deg]" if geographic else "northing [m]")
        ax.ticklabel_format(style="plain", useOffset=False)
        ax.tick_params(axis="x", labelrotation=30)
        ax.set_facecolor(NODATA_COLOUR)
    bar = fig.colorbar(image, ax=axes[0].tolist(), shrink=0.85, label="probability of GO")
    for threshold in (CONFIDENT_NOGO, CONFIDENT_GO):
        bar.ax.axhline(threshold, color="black", linewidth=1.0)
    fig.legend(handles=[Patch(facecolor=NODATA_COLOUR, edgecolor="#555555", label="nodata")],
               loc="lower right", frameon=False)
    fig.suptitle(f"{title}\n{crs.to_string() if crs else ''}")
    save_png(fig, out_png)
    plt.close(fig)
    return out_png
