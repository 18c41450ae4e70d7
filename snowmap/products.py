"""Run summaries: GO / NOGO / nodata areas, NOGO by reason, GO speeds, chain comparison.

The engine feeds each finished block to a :class:`ScenarioSummary`, which keeps only
counters and a speed histogram, so memory stays flat however large the map. The median GO
speed comes from that histogram (bins of :data:`SPEED_BIN_KMH`), so it is exact to
half a bin.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from snowmap.codes import (
    NOGO_NODATA,
    NRMM_REASONS,
    REASON_GO,
    REASON_INVALID,
    REASON_NODATA,
    REASONS,
)
from snowmap.kernels.summary import (
    comparison_kernel,
    row_areas_where_kernel,
    summary_kernel,
    uncertainty_summary_kernel,
    weighted_sum_kernel,
)
from snowmap.physics.nrmm.validity import out_of_range_areas, out_of_range_shares

SPEED_BIN_KMH = 0.01
SPEED_MAX_KMH = 250.0
_NBINS = int(round(SPEED_MAX_KMH / SPEED_BIN_KMH))


class ScenarioSummary:
    """Accumulates the summary of one chain scenario block by block."""

    def __init__(self, name: str, reasons: dict[int, str] = NRMM_REASONS,
                 validity_bits: tuple[tuple[int, str], ...] = ()):
        self.name = name
        self.pixels = {"go": 0, "nogo": 0, "nodata": 0}
        self.area_m2 = {"go": 0.0, "nogo": 0.0, "nodata": 0.0}
        self.nogo_by_reason_m2 = {name: 0.0 for code, name in reasons.items()
                                  if code not in (REASON_GO, REASON_INVALID)}
        self.nodata_pixels = {"nodata_input": 0, "invalid_input": 0}
        self.speed_sum = 0.0
        self.speed_hist = np.zeros(_NBINS + 1, np.int64)
        # Extrapolated area: per fitted range (the family's ``validity_bits``) from an
        # ``out_of_range`` bitmask block, or only "any" from the 0/1 ``valid_range`` band.
        self.validity_bits = tuple(validity_bits)
        self.outside_m2 = np.zeros(len(self.validity_bits) + 1)
        self.outside_by_range = False
        # Rovers: the NOGO area that is GO with the Eq. 13 bulldozing left out (None: the
        # family has no such band).
        self.bulldozing_nogo_m2 = None

    def add(self, block: dict, pixel_area_m2: np.ndarray) -> None:
        """Add a finished block; ``pixel_area_m2`` broadcasts against the block (per row)."""
        nogo = block["nogo"]
        row_area = _row_area(pixel_area_m2, nogo.shape)
        pixels = np.zeros(3, np.int64)
        area = np.zeros(3)
        reason_pixels = np.zeros(256, np.int64)
        nogo_area = np.zeros(256)
        speed_sum = np.zeros(1)
        summary_kernel(nogo, block["reason"], block["speed"], row_area, SPEED_BIN_KMH,
                       pixels, area, reason_pixels, nogo_area, speed_sum, self.speed_hist)
        for k, key in enumerate(("go", "nogo", "nodata")):
            self.pixels[key] += int(pixels[k])
            self.area_m2[key] += float(area[k])
        for code, name in REASONS.items():
            if name in self.nogo_by_reason_m2:
                self.nogo_by_reason_m2[name] += float(nogo_area[code])
        self.nodata_pixels["nodata_input"] += int(reason_pixels[REASON_NODATA])
        self.nodata_pixels["invalid_input"] += int(reason_pixels[REASON_INVALID])
        self.speed_sum += float(speed_sum[0])
        mapped = nogo != NOGO_NODATA
        if "out_of_range" in block and self.validity_bits:
            self.outside_m2 += out_of_range_areas(block["out_of_range"], mapped, row_area,
                                                  tuple(b for b, _ in self.validity_bits))
            self.outside_by_range = True
        elif "valid_range" in block:
            self.outside_m2[-1] += _area_where(block["valid_range"], nogo, row_area, True)
        if "bulldozing_nogo" in block:
            self.bulldozing_nogo_m2 = (self.bulldozing_nogo_m2 or 0.0) + _area_where(
                block["bulldozing_nogo"], nogo, row_area, False)

    def median_go_speed(self) -> float | None:
        n = int(self.speed_hist.sum())
        if n == 0:
            return None
        cum = np.cumsum(self.speed_hist)
        lo = int(np.searchsorted(cum, (n - 1) // 2 + 1))
        hi = int(np.searchsorted(cum, n // 2 + 1))
        return 0.5 * (lo + hi) * SPEED_BIN_KMH

    def as_dict(self) -> dict:
        total = sum(self.area_m2.values())
        mapped = self.area_m2["go"] + self.area_m2["nogo"]
        go_n = self.pixels["go"]
        return {
            "pixels": dict(self.pixels),
            "area_km2": {k: v / 1e6 for k, v in self.area_m2.items()},
            # Two bases, each summing to 100 % (see PERCENT_BASES); a share of the grid
            # must not sit beside shares of the mapped area in one table.
            "area_percent": {"go": 100.0 * self.area_m2["go"] / mapped if mapped else 0.0,
                             "nogo": 100.0 * self.area_m2["nogo"] / mapped if mapped else 0.0},
            "area_percent_of_grid": {k: 100.0 * v / total if total else 0.0
                                     for k, v in self.area_m2.items()},
            "nogo_by_reason_km2": {k: v / 1e6 for k, v in self.nogo_by_reason_m2.items()},
            "nodata_pixels": dict(self.nodata_pixels),
            "mean_go_speed_kmh": self.speed_sum / go_n if go_n else None,
            "median_go_speed_kmh": self.median_go_speed(),
            # % of the mapped area outside the fitted ranges (extrapolated).
            "extrapolated_percent": (
                out_of_range_shares(self.outside_m2, mapped,
                                    tuple(n for _, n in self.validity_bits))
                if self.outside_by_range
                else {"any": 100.0 * self.outside_m2[-1] / mapped if mapped else 0.0}),
            **({} if self.bulldozing_nogo_m2 is None else {
                "nogo_only_through_bulldozing_km2": self.bulldozing_nogo_m2 / 1e6,
                "nogo_only_through_bulldozing_percent_of_nogo":
                    100.0 * self.bulldozing_nogo_m2 / self.area_m2["nogo"]
                    if self.area_m2["nogo"] else 0.0}),
        }


class ChainComparison:
    """Accumulates, block by block, what chains change pixel by pixel.

    The difference of the two scenarios' mean GO speeds would compare different sets of
    pixels (chains add slow GO pixels and lower the mean); this compares each pixel with
    itself.
    """

    def __init__(self):
        self.sums = np.zeros(4)
        # Per pixel, to explain the change of the mean GO speed: pixels GO in both and
        # their speed sums without / with chains, pixels newly GO and their speed sum.
        self.both_pixels = 0
        self.both_speed_sum = {"nochains": 0.0, "chains": 0.0}
        self.newly_go_pixels = 0
        self.newly_go_speed_sum = 0.0

    def add(self, nochains: dict, chains: dict, pixel_area_m2: np.ndarray) -> None:
        """Add the two scenarios' finished blocks of one window."""
        size = nochains["nogo"].size
        both_without, both_with, newly_with = (np.empty(size, np.float32) for _ in range(3))
        both, newly = comparison_kernel(
            nochains["nogo"], nochains["speed"], chains["nogo"], chains["speed"],
            _row_area(pixel_area_m2, nochains["nogo"].shape), self.sums,
            both_without, both_with, newly_with)
        # numpy sums the gathered speeds, as it summed the boolean selections they replace.
        self.both_pixels += both
        self.both_speed_sum["nochains"] += float(both_without[:both].sum(dtype=np.float64))
        self.both_speed_sum["chains"] += float(both_with[:both].sum(dtype=np.float64))
        self.newly_go_pixels += newly
        self.newly_go_speed_sum += float(newly_with[:newly].sum(dtype=np.float64))

    def as_dict(self) -> dict:
        both, gain, gained, lost = self.sums
        n = self.both_pixels
        return {"mean_speed_gain_where_both_go_kmh": gain / both if both else None,
                "newly_go_km2": gained / 1e6, "newly_nogo_km2": lost / 1e6,
                "both_go_pixels": n, "newly_go_pixels": self.newly_go_pixels,
                "mean_speed_where_both_go_kmh": {k: v / n if n else None
                                                 for k, v in self.both_speed_sum.items()},
                "mean_speed_newly_go_kmh": (self.newly_go_speed_sum / self.newly_go_pixels
                                            if self.newly_go_pixels else None)}


def _row_area(pixel_area_m2, shape) -> np.ndarray:
    return np.ascontiguousarray(np.broadcast_to(pixel_area_m2, shape)[:, 0], np.float64)


def _area_where(band, nogo, row_area, mapped_only) -> float:
    """Area [m^2] of the pixels where ``band`` is 1 (and, with ``mapped_only``, ``nogo``
    is not nodata): their areas gathered in one pass, then summed by numpy (a boolean
    selection of the broadcast areas costs a pass per step)."""
    areas = np.empty(band.size)
    n = row_areas_where_kernel(band, 1, nogo, mapped_only, row_area, areas)
    return float(areas[:n].sum())


def nogo_reduction_percent(nochains: dict, chains: dict) -> float | None:
    """NOGO area removed by chains, in % of the NOGO area without chains (Fig. 5: 98 %)."""
    before = nochains["area_km2"]["nogo"]
    if before == 0:
        return None
    return 100.0 * (before - chains["area_km2"]["nogo"]) / before


# What each percentage of summary.json is a share of.
PERCENT_BASES = {
    "area_percent": "mapped area (GO + NOGO pixels; nodata excluded)",
    "area_percent_of_grid": "whole grid (GO + NOGO + nodata)",
    "nogo_reduction_percent": "NOGO area without chains",
}


def run_summary(summaries: dict[str, ScenarioSummary], meta: dict,
                comparison: ChainComparison | None = None) -> dict:
    """The ``summary.json`` document: run metadata, one entry per scenario, and the chain
    comparison of a run with both chain scenarios."""
    doc = {**meta, "percent_bases": dict(PERCENT_BASES),
           "scenarios": {name: s.as_dict() for name, s in summaries.items()}}
    if comparison is not None:
        a, b = doc["scenarios"]["nochains"], doc["scenarios"]["chains"]
        doc["comparison"] = {"nogo_reduction_percent": nogo_reduction_percent(a, b),
                             **comparison.as_dict()}
    return doc


class RunSummary:
    """The summary of a run, window by window: a :class:`ScenarioSummary` per chain
    scenario, the :class:`ChainComparison` when both are mapped, and the catalogue's
    consumers (:func:`snowmap.catalogue.run_consumers`). ``snowmap run`` and
    :func:`snowmap.api.summary` both build their ``summary.json`` document with it."""

    def __init__(self, family, scenarios, consumers=()):
        self.summaries = {s: ScenarioSummary(s, family.reasons, family.validity_bits)
                          for s in scenarios}
        self.comparison = (ChainComparison() if {"nochains", "chains"} <= set(scenarios)
                           else None)
        self.consumers = tuple(consumers)

    def add(self, window, results: dict, pixel_area_m2) -> None:
        """Add one window's results (by ``(product, scenario)``) with its pixel areas."""
        from snowmap.engine.job import scenario_blocks

        for s, summary in self.summaries.items():
            summary.add(scenario_blocks(results, s), pixel_area_m2)
        for consumer in self.consumers:
            consumer.add(window, results, pixel_area_m2)
        if self.comparison is not None:
            self.comparison.add(scenario_blocks(results, "nochains"),
                                scenario_blocks(results, "chains"), pixel_area_m2)

    def document(self, meta: dict) -> dict:
        """The ``summary.json`` document (:func:`run_summary` and each consumer's part)."""
        doc = run_summary(self.summaries, meta, self.comparison)
        for consumer in self.consumers:
            doc.update(consumer.document())
        return doc


def _fmt(value, spec):
    return "-" if value is None else format(value, spec)


def format_summary(doc: dict) -> str:
    """The table printed at the end of a run; every percentage names its base."""
    lines = [f"{doc.get('vehicle', '')}  ({doc.get('model', '')} model)",
             "GO % and NOGO % are shares of the mapped area (GO + NOGO); nodata % is a share"
             " of the whole grid",
             f"{'scenario':<10} {'GO km2':>10} {'GO %':>7} {'NOGO km2':>10} {'NOGO %':>7}"
             f" {'nodata km2':>11} {'nodata %':>9} {'mean km/h':>10} {'median km/h':>12}"
             "  NOGO by reason (km2)"]
    for name, s in doc["scenarios"].items():
        reasons = ", ".join(f"{k} {v:.3f}" for k, v in s["nogo_by_reason_km2"].items())
        grid_pct = s.get("area_percent_of_grid", {}).get("nodata")
        lines.append(
            f"{name:<10} {s['area_km2']['go']:>10.3f} {s['area_percent']['go']:>7.2f}"
            f" {s['area_km2']['nogo']:>10.3f} {s['area_percent']['nogo']:>7.2f}"
            f" {s['area_km2']['nodata']:>11.3f} {_fmt(grid_pct, '.2f'):>9}"
            f" {_fmt(s['mean_go_speed_kmh'], '.2f'):>10}"
            f" {_fmt(s['median_go_speed_kmh'], '.2f'):>12}  {reasons}")
    for name, s in doc["scenarios"].items():
        if "extrapolated_percent" in s:
            shares = s["extrapolated_percent"]
            detail = ", ".join(f"{k} {v:.1f} %" for k, v in shares.items() if k != "any" and v)
            lines.append(f"{name}: {shares['any']:.1f} % of the mapped area is outside the "
                         "models' fitted ranges (extrapolated)" + (f": {detail}" if detail else ""))
        if "nogo_only_through_bulldozing_km2" in s:
            lines.append(f"{name}: {s['nogo_only_through_bulldozing_km2']:.3f} km2 "
                         f"({s['nogo_only_through_bulldozing_percent_of_nogo']:.1f} % of the NOGO "
                         "area) is NOGO only through the Eq. 13 bulldozing term")
    if "dem" not in doc.get("inputs", {"dem": None}):
        lines.append("slope: level everywhere (no DEM given)")
    if "comparison" in doc:
        lines.extend(chain_comparison_text(doc))
    return "\n".join(lines)


def chain_comparison_text(doc: dict) -> list[str]:
    """Sentences on what chains change, including why the mean GO speed moves."""
    c = doc["comparison"]
    lines = [f"with chains: NOGO area {_fmt(c['nogo_reduction_percent'], '.1f')} % smaller "
             f"(share of the NOGO area without chains); {c['newly_go_km2']:.3f} km2 newly GO, "
             f"{c['newly_nogo_km2']:.3f} km2 newly NOGO"]
    before = doc["scenarios"]["nochains"]["mean_go_speed_kmh"]
    after = doc["scenarios"]["chains"]["mean_go_speed_kmh"]
    both = c.get("mean_speed_where_both_go_kmh")
    if before is None or after is None or not both or both.get("chains") is None:
        lines.append(f"{_fmt(c['mean_speed_gain_where_both_go_kmh'], '+.2f')} km/h on average "
                     "where both go")
        return lines
    lines.append(f"mean GO speed {before:.2f} -> {after:.2f} km/h ({after - before:+.2f}), "
                 "because it is taken over different pixels:")
    lines.append(f"  {c['both_go_pixels']} pixels GO in both: {both['nochains']:.2f} -> "
                 f"{both['chains']:.2f} km/h ({c['mean_speed_gain_where_both_go_kmh']:+.2f} "
                 "km/h, each pixel against itself)")
    newly = c.get("mean_speed_newly_go_kmh")
    if newly is not None:
        effect = "lower" if newly < both["chains"] else "raise"
        lines.append(f"  {c['newly_go_pixels']} pixels newly GO with chains: mean "
                     f"{newly:.2f} km/h; they {effect} the mean GO speed")
    return lines


# --- Monte Carlo (runs with [uncertainty] samples > 0) -------------------------------------

class UncertaintySummary:
    """Accumulates, block by block, one chain scenario's Monte Carlo summary: the area of
    each confidence class, the expected NOGO area (sum of (1 - P(GO)) x area) and the NOGO
    area of every realisation (for its 5-95 % interval). Flat memory: 3 + 1 + N numbers."""

    def __init__(self, samples: int):
        self.class_area_m2 = np.zeros(3)
        self.expected_nogo_m2 = np.zeros(1)
        self.realisation_nogo_m2 = np.zeros(samples)

    def add(self, block: dict, pixel_area_m2) -> None:
        """Add a finished block (its ``confidence``, ``p_go`` and ``nogo_counts``)."""
        row_area = _row_area(pixel_area_m2, block["p_go"].shape)
        uncertainty_summary_kernel(block["confidence"], block["p_go"], row_area,
                                   self.class_area_m2, self.expected_nogo_m2)
        self.realisation_nogo_m2 += block["nogo_counts"] @ row_area

    def as_dict(self) -> dict:
        low, high = np.percentile(self.realisation_nogo_m2, [5.0, 95.0]) / 1e6
        return {"area_km2_by_confidence": dict(zip(("go", "uncertain", "nogo"),
                                                   (self.class_area_m2 / 1e6).tolist())),
                "expected_nogo_km2": float(self.expected_nogo_m2[0]) / 1e6,
                "nogo_km2_5_95_percent": [float(low), float(high)]}


class ChainsTurnGoSummary:
    """Accumulates the expected area that chains turn from NOGO to GO (the sum of
    P(chains turn GO) x area)."""

    def __init__(self):
        self.total_m2 = np.zeros(1)

    def add(self, p_turn: np.ndarray, pixel_area_m2) -> None:
        weighted_sum_kernel(p_turn, _row_area(pixel_area_m2, p_turn.shape), self.total_m2)

    def as_dict(self) -> dict:
        return {"expected_chains_turn_go_km2": float(self.total_m2[0]) / 1e6}


def uncertainty_document(uncertainty, summaries: dict[str, UncertaintySummary],
                         turn: ChainsTurnGoSummary | None) -> dict:
    """The ``uncertainty`` entry of ``summary.json``: the Monte Carlo settings, one entry
    per scenario and the chains' expected NOGO-to-GO area."""
    doc = {**dataclasses.asdict(uncertainty),
           "scenarios": {name: s.as_dict() for name, s in summaries.items()}}
    if turn is not None:
        doc.update(turn.as_dict())
    return doc


class RunConsumer:
    """What a run does with a :data:`snowmap.catalogue.CONSUMERS` entry: ``add`` each
    window's results (by ``(product, scenario)``), then merge its :meth:`document` into
    ``summary.json``, print its :meth:`text` and :meth:`write` its ``files``. Every step
    but ``add`` does nothing unless overridden."""

    files: tuple[str, ...] = ()

    def add(self, window, results: dict, pixel_area_m2) -> None:
        raise NotImplementedError

    def document(self) -> dict:
        """Entries of ``summary.json``."""
        return {}

    def text(self, doc: dict) -> str:
        """Lines printed after the run's summary table ('' for none)."""
        return ""

    def write(self, out, doc: dict, heading: tuple[str, str]) -> None:
        """Write :attr:`files` to ``out.staged_path(name)``; ``heading`` is the figures'
        (record description, model words)."""


class MonteCarloSummary(RunConsumer):
    """The ``uncertainty`` entry of ``summary.json`` and its printed table: an
    :class:`UncertaintySummary` per chain scenario and, with both, a
    :class:`ChainsTurnGoSummary`."""

    def __init__(self, context):
        self.uncertainty = context.uncertainty
        self.scenarios = {s: UncertaintySummary(context.uncertainty.samples)
                          for s in context.scenarios}
        self.turn = ChainsTurnGoSummary() if "p_chains_turn_go" in context.products else None

    def add(self, window, results, pixel_area_m2):
        for s, summary in self.scenarios.items():
            summary.add({name: block for (name, key), block in results.items() if key == s},
                        pixel_area_m2)
        if self.turn is not None:
            self.turn.add(results["p_chains_turn_go", None], pixel_area_m2)

    def document(self):
        return {"uncertainty": uncertainty_document(self.uncertainty, self.scenarios, self.turn)}

    def text(self, doc):
        return format_uncertainty(doc)


def format_uncertainty(doc: dict) -> str:
    """The Monte Carlo table printed after :func:`format_summary` (empty without one)."""
    mc = doc.get("uncertainty")
    if not mc:
        return ""
    lines = [f"Monte Carlo: {mc['samples']} realisations (seed {mc['seed']}); confidence: GO "
             "where P(GO) >= 0.9, NOGO where P(GO) <= 0.1",
             f"{'scenario':<10} {'GO km2':>10} {'uncertain km2':>14} {'NOGO km2':>10}"
             f" {'E[NOGO] km2':>12} {'NOGO 5-95 % km2':>18}"]
    for name, s in mc["scenarios"].items():
        c, (low, high) = s["area_km2_by_confidence"], s["nogo_km2_5_95_percent"]
        lines.append(f"{name:<10} {c['go']:>10.3f} {c['uncertain']:>14.3f} {c['nogo']:>10.3f}"
                     f" {s['expected_nogo_km2']:>12.3f} {f'{low:.3f}-{high:.3f}':>18}")
    if "expected_chains_turn_go_km2" in mc:
        lines.append(f"chains turn {mc['expected_chains_turn_go_km2']:.3f} km2 from NOGO to GO "
                     "(expected over the realisations)")
    return "\n".join(lines)
