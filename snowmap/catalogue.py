"""The product catalogue: every raster product snowmap writes, declared once.

A :class:`Product` says how a band is stored and shown (dtype, nodata, units, colours,
categories, description). A model family (:mod:`snowmap.families`) lists the products its
kernel fills per chain scenario; derived products (:data:`COMPARISON_SPEED`) are computed
from those. The writers, QGIS styles, the xarray API, summaries and figures read these
declarations; nothing else names a band.

Results are keyed by ``(product name, scenario)`` (scenario None for a product of the whole
run); the file or variable name is :func:`output_name`, never parsed back.

Adding a product: declare it here, list it in its family's ``products`` and fill its band
in the family kernel (the kernel takes its band index from the family's list).

What a run makes of its products besides the bands (the Monte Carlo summary, the P(GO)
figure) is declared here too: a :class:`Consumer` in :data:`CONSUMERS` runs whenever the
kernels fill the products it requires.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

from snowmap.codes import BASE_SCENARIO, NRMM_REASONS, ROVER_REASONS
from snowmap.io.write import ProductSpec

NAN = math.nan

GO_NOGO_COLOURS = {0: (26, 152, 80, 255), 1: (215, 25, 28, 255)}
REASON_COLOURS = {0: (26, 152, 80, 255), 1: (215, 25, 28, 255), 2: (123, 50, 148, 255),
                  3: (150, 150, 150, 255), 4: (253, 141, 60, 255)}
VALID_COLOURS = {0: (240, 240, 240, 255), 1: (253, 174, 97, 255)}

# How a scenario is named in band descriptions, titles and tables.
SCENARIO_LABELS = {"nochains": "without chains", "chains": "with chains", BASE_SCENARIO: ""}


@dataclass(frozen=True)
class Product:
    """One raster product.

    name : str   file stem (``<name>_<scenario>.tif``) and variable name.
    dtype, nodata, units : how the band is stored (see :class:`~snowmap.io.write.ProductSpec`).
    description : str   band description; ``{label}`` becomes the scenario's label.
    categories, colors : codes, names and colour table of a categorical band.
    ramp : str   QGIS colour ramp of a continuous band.
    per_scenario : bool   one band per chain scenario (else one for the run).
    derive : callable, optional   ``derive(results) -> array`` for a product computed from
        the kernel's products (``results[(name, scenario)]``), not by a kernel.
    requires : tuple of scenario names a derived product needs.
    raster : bool   False for a table by (realisation, row) that is no band (the Monte
        Carlo's NOGO counts): kept for the run's consumers and the API, never a file.
    bitmask : bool   the band's bits are flags (NEAREST overviews).
    """

    name: str
    dtype: str
    nodata: float
    description: str
    units: str
    categories: Mapping[int, str] | None = None
    colors: Mapping[int, tuple[int, int, int, int]] | None = None
    ramp: str = "sequential"
    per_scenario: bool = True
    derive: Callable | None = field(default=None, compare=False)
    requires: tuple[str, ...] = ()
    raster: bool = True
    bitmask: bool = False

    @property
    def categorical(self) -> bool:
        return self.categories is not None

    def spec(self, scenario: str | None, bits: tuple[tuple[int, str], ...] = ()) -> ProductSpec:
        """The writer's spec of this product for one scenario (or the run); ``bits`` names
        a bitmask's flags (the family's ``validity_bits``)."""
        label = SCENARIO_LABELS.get(scenario, scenario or "")
        group = ("chain comparison" if self.derive is not None
                 else label if self.per_scenario and label else "every scenario")
        return ProductSpec(self.dtype, self.nodata, self.description.format(label=label).strip(),
                           self.units, categories=self.categories, colors=self.colors,
                           ramp=self.ramp, style_group=self.name, bitmask=self.bitmask,
                           bits=tuple(bits) if self.bitmask else (), group=group)


def output_name(product: Product | str, scenario: str | None) -> str:
    """File stem and variable name of a product for a scenario: ``speed_chains``, or
    ``speed`` for the one scenario of a run without chain scenarios."""
    name = product if isinstance(product, str) else product.name
    return name if scenario in (None, BASE_SCENARIO) else f"{name}_{scenario}"


def _reason(reasons: Mapping[int, str]) -> Product:
    return Product("reason", "uint8", 255, "Why GO or NOGO {label}", "-",
                   categories=dict(reasons),
                   colors={code: REASON_COLOURS[code] for code in reasons})


def _speed_gain(results):
    return results["speed", "chains"] - results["speed", "nochains"]


SPEED = Product("speed", "float32", NAN, "Cross-country speed {label} (0 = NOGO)", "km/h",
                ramp="speed")
NOGO = Product("nogo", "uint8", 255, "GO/NOGO {label}", "-", categories={0: "GO", 1: "NOGO"},
               colors=GO_NOGO_COLOURS)
REASON_NRMM = _reason(NRMM_REASONS)
REASON_ROVER = _reason(ROVER_REASONS)
SINKAGE = Product("sinkage", "float32", NAN, "Sinkage (rut depth) {label}", "m")
RESISTANCE = Product("resistance", "float32", NAN, "Total motion resistance {label}", "N")
DRAWBAR = Product("drawbar", "float32", NAN, "Drawbar coefficient (pull / weight) {label}", "-",
                  ramp="diverging")
BELLY_DRAG = Product("belly_drag", "float32", NAN,
                     "Belly drag where the chassis rides on the snow {label} (0 = belly clear)",
                     "N")
VALID_RANGE = Product("valid_range", "uint8", 255,
                      "Inputs outside the published validity ranges {label}", "-",
                      categories={0: "inside", 1: "outside"}, colors=VALID_COLOURS)
# The fitted ranges behind valid_range, one bit each (the family's ``validity_bits``; for
# the NRMM family bit i is snowmap.physics.nrmm.validity.RANGES[i]); the summaries' and
# Fig. 5's share of the map outside each range come from it.
# One band for the run: the fitted ranges depend on the snow and the vehicle, not on chains.
OUT_OF_RANGE = Product("out_of_range", "uint16", 65535,
                       "Fitted ranges the inputs leave (bit i: range i; 0 = inside)",
                       "-", bitmask=True, per_scenario=False)
BULLDOZING_NOGO = Product("bulldozing_nogo", "uint8", 255,
                          "NOGO only through the Eq. 13 bulldozing resistance {label}", "-",
                          categories={0: "no", 1: "NOGO, GO without bulldozing"},
                          colors={0: (240, 240, 240, 255), 1: (117, 107, 177, 255)})
TOW_MARGIN = Product("tow_margin", "float32", NAN,
                     "Drawbar pull reserve over the tow load and grade {label}", "N",
                     ramp="diverging")
TORQUE = Product("torque", "float32", NAN, "Driving torque per wheel {label}", "N m")
ENERGY = Product("energy", "float32", NAN, "Drive energy per km {label} (NaN where NOGO)",
                 "Wh/km")
COMPARISON_SPEED = Product("comparison_speed", "float32", NAN,
                           "Speed gained with chains (chains - no chains)", "km/h",
                           ramp="diverging", per_scenario=False, derive=_speed_gain,
                           requires=("nochains", "chains"))

# Products derived from a family's kernel products, in file order after them.
DERIVED = (COMPARISON_SPEED,)

# Monte Carlo products (runs with [uncertainty] samples > 0; snowmap.kernels.uncertainty).
# The ends and middle of the "probability" ramp (snowmap.io.styles): blue GO, pale yellow
# uncertain, orange NOGO; no red against green.
CONFIDENCE_COLOURS = {0: (44, 123, 182, 255), 1: (254, 224, 139, 255), 2: (230, 97, 1, 255)}
# P(GO) at or above which a pixel is GO with confidence, at or below which NOGO (the
# 90 % agreement rule of ensemble trafficability maps).
CONFIDENT_GO, CONFIDENT_NOGO = 0.9, 0.1
P_GO = Product("p_go", "float32", NAN, "Probability of GO {label} (Monte Carlo)", "-",
               ramp="probability")
_PERCENTILE = ("{q}th percentile of the cross-country speed {label} over all realisations, "
               "NOGO ones counted as 0 km/h (Monte Carlo)")
SPEED_P10 = Product("speed_p10", "float32", NAN, _PERCENTILE.replace("{q}", "10"), "km/h",
                    ramp="speed")
SPEED_P50 = Product("speed_p50", "float32", NAN, _PERCENTILE.replace("{q}", "50"), "km/h",
                    ramp="speed")
SPEED_P90 = Product("speed_p90", "float32", NAN, _PERCENTILE.replace("{q}", "90"), "km/h",
                    ramp="speed")
CONFIDENCE = Product("confidence", "uint8", 255,
                     "Confidence class {label}: GO where P(GO) >= 0.9, NOGO where P(GO) <= 0.1",
                     "-", categories={0: "GO", 1: "uncertain", 2: "NOGO"},
                     colors=CONFIDENCE_COLOURS)
P_CHAINS_TURN_GO = Product("p_chains_turn_go", "float32", NAN,
                           "Probability that chains turn NOGO into GO (Monte Carlo)", "-",
                           ramp="probability", per_scenario=False,
                           requires=("nochains", "chains"))

NOGO_COUNTS = Product("nogo_counts", "int32", -1,
                      "NOGO pixels {label} per Monte Carlo realisation and row", "-",
                      raster=False)

# The Monte Carlo kernel's products: per scenario, then of the run (both chain scenarios).
UNCERTAINTY_PRODUCTS = (P_GO, SPEED_P10, SPEED_P50, SPEED_P90, CONFIDENCE, NOGO_COUNTS)
UNCERTAINTY_RUN_PRODUCTS = (P_CHAINS_TURN_GO,)


# --- Consumers: what a run makes of its products besides the rasters --------------------

class RunContext(NamedTuple):
    """What a consumer is made for: the run's chain scenarios, the names of the products
    its kernels fill, its grid and its :class:`snowmap.scenario.Uncertainty`."""

    scenarios: tuple[str, ...]
    products: frozenset[str]
    grid: object
    uncertainty: object


@dataclass(frozen=True)
class Consumer:
    """A summary entry or figure that a run (and, without ``files``, the API's summary)
    computes from its products block by block.

    name : str   what it is called (its ``summary.json`` key or figure).
    requires : tuple of Product   the consumer runs when the kernels fill all of them.
    make : callable   ``make(RunContext)`` -> a
        :class:`snowmap.products.RunConsumer` (``add`` each window's results, then its
        ``document`` entries, printed ``text`` and ``files``).
    files : tuple of str   the run files it writes (figures), none for a summary.
    """

    name: str
    requires: tuple[Product, ...]
    make: Callable = field(compare=False)
    files: tuple[str, ...] = ()

    def applies(self, products) -> bool:
        """Whether a run whose kernels fill ``products`` (names) has this consumer."""
        return {p.name for p in self.requires} <= set(products)


def _monte_carlo_summary(context):
    from snowmap.products import MonteCarloSummary

    return MonteCarloSummary(context)


def _pgo_figure(context):
    from snowmap.plots.pgo import PgoFigure  # matplotlib: only when a figure is drawn

    return PgoFigure(context)


MONTE_CARLO_SUMMARY = Consumer("uncertainty", (P_GO, CONFIDENCE, NOGO_COUNTS),
                               _monte_carlo_summary)
PGO_FIGURE = Consumer("P(GO) figure", (P_GO,), _pgo_figure, files=("pgo.png",))
# Every consumer of a run besides the written bands, the run summary and Fig. 5.
CONSUMERS = (MONTE_CARLO_SUMMARY, PGO_FIGURE)


def run_consumers(context: RunContext, figures: bool = True) -> list:
    """The consumers of a run (without those that write files unless ``figures``)."""
    return [c.make(context) for c in CONSUMERS
            if c.applies(context.products) and (figures or not c.files)]
