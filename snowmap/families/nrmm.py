"""The NRMM vehicle family: trucks and tracked vehicles of configs/vehicles, the NRMM
cold-regions snow models (:mod:`snowmap.physics.nrmm`), without and with tire chains."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from snowmap.catalogue import OUT_OF_RANGE
from snowmap.codes import BASE_SCENARIO, CHAINS, MODELS, NOGO_NODATA, NRMM_REASONS, SINKAGES, SUBSTRATES, SURFACES
from snowmap.families.base import BlockModel, ModelFamily
from snowmap.kernels import nrmm as kernel
from snowmap.kernels.uncertainty import run_uncertainty_block
from snowmap.kernels.validity import nrmm_out_of_range
from snowmap.physics.nrmm.validity import BITS
from snowmap.vehicles import Vehicle, available_vehicles, load_vehicle


@dataclass(frozen=True)
class NrmmBlocks(BlockModel):
    """:func:`snowmap.kernels.nrmm.run_nrmm_block` for one vehicle and scenario."""

    vehicle: object          # VehicleParams
    model: int
    surface: int
    substrate: int
    scenarios: tuple[str, ...]
    sinkage: int             # codes.SINKAGE_*
    uncertainty: object = None  # snowmap.scenario.Uncertainty: Monte Carlo when samples > 0

    def compute(self, arrays):
        chains = [int(name == "chains") for name in self.scenarios]
        blocks = kernel.run_nrmm_block(
            arrays["depth_m"], arrays["density_kg_m3"], arrays["slope_rad"], self.vehicle,
            chains=chains, model=self.model,
            default_surface=self.surface, default_substrate=self.substrate,
            surface=arrays["surface"], substrate=arrays["substrate"], sinkage=self.sinkage)
        out = dict(zip(self.scenarios, blocks))
        # Which fitted range each pixel leaves, one band for the run (the ranges do not
        # depend on chains), nodata where the kernel maps nothing.
        mask = nrmm_out_of_range(arrays["depth_m"], arrays["density_kg_m3"], self.vehicle,
                                 self.surface, arrays["surface"])
        mask[blocks[0]["nogo"] == NOGO_NODATA] = OUT_OF_RANGE.nodata
        out[None] = {OUT_OF_RANGE.name: mask}
        if self.uncertainty is not None and self.uncertainty.samples > 0:
            mc, run = run_uncertainty_block(
                arrays, blocks[0]["nogo"], self.vehicle, chains, self.model, self.surface,
                self.substrate, arrays.get("origin", (0, 0)), self.uncertainty, self.sinkage)
            for name, extra in zip(self.scenarios, mc):
                out[name].update(extra)
            out[None].update(run)
        return out


class NrmmFamily(ModelFamily):
    name = "nrmm"
    record_kind = "vehicle"
    config_folder = "vehicles"
    reasons = NRMM_REASONS
    validity_bits = tuple((bit, name) for name, bit in BITS.items())
    products = kernel.PRODUCTS + (OUT_OF_RANGE,)
    map_kernel = kernel.MAP_KERNEL
    scenario_fields = {"chains": "both", "model": "updated", "sinkage": "bounded",
                       "surface": "undisturbed", "substrate": "soil"}
    title_words = " NRMM snow"

    def available(self):
        return available_vehicles()

    def owns(self, table):
        return "wheel_radius_m" not in table

    def load(self, name_or_path: str | Path) -> Vehicle:
        return load_vehicle(name_or_path)

    def is_record(self, obj):
        return isinstance(obj, Vehicle)

    def settings(self, given, origin, record):
        """As :meth:`ModelFamily.settings`; a vehicle that cannot fit tire chains (a
        tracked one) runs without, and asking for chains is an error."""
        settings = super().settings(given, origin, record)
        if not record.params.chains_fit:
            if given.get("chains") not in (None, "none"):
                from snowmap.scenario import ScenarioError

                raise ScenarioError(f"{origin}: field 'chains' = {given['chains']!r}: "
                                    f"{record.name} is {record.kind_name} and cannot fit tire "
                                    "chains (use chains = \"none\" or leave it out)")
            settings["chains"] = "none"
        return settings

    def block_model(self, record: Vehicle, settings: Mapping[str, str],
                    uncertainty=None) -> NrmmBlocks:
        scenarios = CHAINS[settings["chains"]] if record.params.chains_fit else (BASE_SCENARIO,)
        return NrmmBlocks(vehicle=record.params, model=MODELS[settings["model"]],
                          surface=SURFACES[settings["surface"]],
                          substrate=SUBSTRATES[settings["substrate"]], scenarios=scenarios,
                          sinkage=SINKAGES[settings["sinkage"]],
                          uncertainty=uncertainty)

    def model_label(self, settings):
        return settings["model"]

    def tags(self, record, settings):
        return {**super().tags(record, settings), "sinkage": settings["sinkage"],
                "surface": settings["surface"], "substrate": settings["substrate"]}
