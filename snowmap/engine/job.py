"""What one map run computes per window, independent of how windows are scheduled.

A :class:`Job` is a small picklable record: the family's block model (vehicle parameters,
scenario codes, a rover's table) and the products of the run. The block engine calls
:meth:`Job.compute` in a loop, the dask engine in worker tasks, the xarray API per chunk;
all hand it the arrays of :meth:`snowmap.io.prepare.InputRecipe.prepare`, so every path
runs the same kernels on the same numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from snowmap.catalogue import DERIVED, Product, RunContext, output_name
from snowmap.families import BlockModel, ModelFamily
from snowmap.io.write import ProductSpec


@dataclass(frozen=True)
class Job:
    """The per-window computation of one run (see module docstring)."""

    model: BlockModel
    products: tuple[Product, ...]     # filled by the family kernel, per scenario (or run)
    derived: tuple[Product, ...]      # computed from them (e.g. the chains speed gain)
    selected: frozenset[str] | None = None  # the products a user asked for (None: all)
    validity_bits: tuple[tuple[int, str], ...] = ()  # the family's out_of_range flags

    @classmethod
    def for_run(cls, family: ModelFamily, record, settings: Mapping[str, str],
                products=None, uncertainty=None) -> Job:
        """The job of a loaded record with its family's resolved scenario settings;
        ``products`` names the products to output (None: every one); ``uncertainty``
        (:class:`snowmap.scenario.Uncertainty`) adds the Monte Carlo ones."""
        model = family.block_model(record, settings, uncertainty)
        kernel_products = family.products_for(uncertainty, model.scenarios)
        derived = tuple(p for p in DERIVED if set(p.requires) <= set(model.scenarios))
        if products is not None:
            known = [p.name for p in kernel_products + derived if p.raster]
            unknown = [name for name in products if name not in known]
            if unknown:
                from snowmap.scenario import ScenarioError

                raise ScenarioError(f"unknown product {unknown[0]!r} for {record.name} "
                                    f"(its products: {', '.join(known)})")
            products = frozenset(products)
        return cls(model=model, products=kernel_products, derived=derived, selected=products,
                   validity_bits=tuple(family.validity_bits))

    @property
    def scenarios(self) -> tuple[str, ...]:
        return self.model.scenarios

    def outputs(self) -> dict[tuple[str, str | None], Product]:
        """The bands the run outputs by result key ``(product, scenario)``, in file
        order: the kernel's raster products scenario by scenario, then the derived ones
        (all of them, or those in ``selected``). :meth:`compute` still returns every
        product: the summaries read speed, nogo and reason whatever is written."""
        return {k: p for k, p in self._keys().items() if p.raster
                and (self.selected is None or k[0] in self.selected)}

    def tables(self) -> dict[tuple[str, str | None], Product]:
        """The products that are no band (``raster`` False), by result key."""
        return {k: p for k, p in self._keys().items() if not p.raster}

    def _keys(self) -> dict[tuple[str, str | None], Product]:
        keys = {(p.name, s): p for s in self.scenarios for p in self.products if p.per_scenario}
        keys |= {(p.name, None): p for p in self.products + self.derived if not p.per_scenario}
        return keys

    def context(self, grid, uncertainty) -> RunContext:
        """The :class:`~snowmap.catalogue.RunContext` of this job's consumers."""
        return RunContext(self.scenarios, frozenset(p.name for p in self.products), grid,
                          uncertainty)

    def specs(self) -> dict[str, ProductSpec]:
        """The writer's spec of each output band, by file stem, in file order."""
        names = self.output_names()
        return {names[key]: product.spec(key[1], self.validity_bits)
                for key, product in self.outputs().items()}

    def output_names(self) -> dict[tuple[str, str | None], str]:
        """The file stem (and API variable name) of each result key."""
        return {key: output_name(*key) for key in self.outputs()}

    def compute(self, arrays: dict) -> dict[tuple[str, str | None], np.ndarray]:
        """Every product's block for one window's kernel arrays, by ``(product, scenario)``."""
        results = {(name, scenario): block
                   for scenario, blocks in self.model.compute(arrays).items()
                   for name, block in blocks.items()}
        for product in self.derived:
            results[product.name, None] = product.derive(results)
        return results


def scenario_blocks(results: dict, scenario: str) -> dict[str, np.ndarray]:
    """The blocks of one scenario and of the whole run (products of every scenario, such as
    ``out_of_range``), by product name (what summaries and figures read)."""
    return {name: block for (name, s), block in results.items() if s == scenario or s is None}
