"""The shape every model family has: what the CLI, API, engines, writers, summaries and
figures need from a family, and nothing family-specific above it.

A family (NRMM vehicles, rigid-wheel rovers, ...) is one :class:`ModelFamily` object in
:data:`snowmap.families.FAMILIES`. It loads its records (vehicle files), says which
scenario fields it accepts and which chain scenarios a run has, and builds the picklable
:class:`BlockModel` the engines run per window: its kernel, the products the kernel fills
and the reasons of its ``reason`` band.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from snowmap.catalogue import UNCERTAINTY_PRODUCTS, UNCERTAINTY_RUN_PRODUCTS, Product


class BlockModel(ABC):
    """A family's per-window computation for one scenario: small and picklable (the dask
    engine ships it to workers)."""

    scenarios: tuple[str, ...]

    @abstractmethod
    def compute(self, arrays: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
        """``{scenario: {product name: block}}`` for one window's kernel arrays
        (:meth:`snowmap.io.prepare.InputRecipe.prepare`, with the window's grid
        ``origin``); a product of the whole run (``per_scenario`` False) under the scenario
        None."""


class ModelFamily(ABC):
    """One model family (see module docstring).

    Attributes
    ----------
    name : str   e.g. ``"nrmm"``; the ``family`` tag of every output.
    record_kind : str   what one of its records is called in messages ("vehicle", "rover").
    config_folder : str   its folder under configs/.
    reasons : {code: name}   the classes of its ``reason`` band and the summary's keys.
    products : tuple of Product   the products its kernel fills (one band per scenario, or
        one for the run where ``per_scenario`` is False).
    validity_bits : ((bit, name), ...)   the fitted ranges of the block's ``out_of_range``
        bitmask, when its block model hands one out (the summary's and Fig. 5's share of
        the map outside each range); empty: only the ``valid_range`` band's "any".
    scenario_fields : {field: default}   the scenario fields it accepts, with their defaults;
        any other family field in a scenario is an error.
    title_words : str   what figure titles add after the model label ("NRMM snow").
    map_kernel : numba dispatcher or None   the kernel whose cache entry tells whether a
        first map of the family will compile (``snowmap run`` then says so); a family whose
        kernel depends on the scenario's settings leaves it None and overrides
        :meth:`map_kernel_for`.
    """

    name: str
    record_kind: str
    config_folder: str
    reasons: Mapping[int, str]
    products: tuple[Product, ...]
    scenario_fields: Mapping[str, str]
    title_words: str = ""
    validity_bits: tuple[tuple[int, str], ...] = ()
    map_kernel: object = None

    @abstractmethod
    def available(self) -> list[str]:
        """Names of the shipped records."""

    @abstractmethod
    def owns(self, table: dict) -> bool:
        """Whether a parsed record file belongs to this family."""

    @abstractmethod
    def load(self, name_or_path: str | Path):
        """Load and validate a record (a shipped name or a file)."""

    @abstractmethod
    def is_record(self, obj) -> bool:
        """Whether ``obj`` is a loaded record of this family."""

    @abstractmethod
    def block_model(self, record, settings: Mapping[str, str], uncertainty=None) -> BlockModel:
        """The per-window computation for a record and resolved scenario settings;
        ``uncertainty`` (:class:`snowmap.scenario.Uncertainty`) adds the Monte Carlo
        products when its ``samples`` > 0."""

    def products_for(self, uncertainty, scenarios) -> tuple[Product, ...]:
        """The products a block model of this family fills: :attr:`products`, and with
        Monte Carlo samples the uncertainty products (per scenario, then those of the
        run whose scenarios are all present)."""
        if uncertainty is None or uncertainty.samples == 0:
            return self.products
        return (self.products + UNCERTAINTY_PRODUCTS
                + tuple(p for p in UNCERTAINTY_RUN_PRODUCTS if set(p.requires) <= set(scenarios)))

    @abstractmethod
    def model_label(self, settings: Mapping[str, str]) -> str:
        """The model as a run's tags and titles name it, e.g. ``"updated"``."""

    def settings(self, given: Mapping[str, str | None], origin: str, record) -> dict[str, str]:
        """This family's scenario settings: the given fields with defaults for the rest.

        A field of another family (not None in ``given``) is a one-line error naming
        ``origin`` (the scenario file).
        """
        from snowmap.scenario import ScenarioError

        for key, value in given.items():
            if value is not None and key not in self.scenario_fields:
                raise ScenarioError(f"{origin}: field '{key}' does not apply to "
                                    f"{record.name}, a {self.record_kind} of the {self.name} "
                                    f"family (its fields: {', '.join(self.scenario_fields)})")
        return {key: given.get(key) or default for key, default in self.scenario_fields.items()}

    def map_kernel_for(self, settings: Mapping[str, str]):
        """The numba dispatcher a map with these settings compiles first (its cache entry
        says whether it will): :attr:`map_kernel`, unless the family compiles a kernel per
        setting."""
        return self.map_kernel

    def tags(self, record, settings: Mapping[str, str]) -> dict[str, str]:
        """The family's tags of every output file and the summary."""
        return {"family": self.name, "model": self.model_label(settings)}
