"""Python API for notebooks: xarray DataArrays in, an xarray Dataset of products out.

    import rioxarray
    import snowmap.api

    depth = rioxarray.open_rasterio("depth.tif", masked=True).squeeze("band", drop=True)
    density = rioxarray.open_rasterio("density.tif", masked=True).squeeze("band", drop=True)
    ds = snowmap.api.mobility(depth, "hemtt", density=density)
    ds["speed_chains"].plot()

The arrays must share the depth array's grid (use ``other.rio.reproject_match(depth)``
first if they do not). The same input edge (:class:`~snowmap.io.prepare.InputRecipe`),
:class:`~snowmap.engine.job.Job` and numba kernels as ``snowmap run`` compute every
pixel, so the numbers equal the GeoTIFFs'. Arrays opened
with ``chunks=`` (dask) give a lazy Dataset computed chunk by chunk (``xarray``/``dask``
``map_blocks``, the DEM slope through ``map_overlap`` with a one-pixel halo); numpy
arrays are computed at once.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from dataclasses import replace
from pathlib import Path

import dask.array
import numpy as np
import rioxarray  # noqa: F401  (registers the .rio accessor used for CRS and transform)
import xarray as xr

from snowmap.catalogue import RunContext, output_name, run_consumers
from snowmap.codes import BASE_SCENARIO, CHAINS
from snowmap.engine.job import Job
from snowmap.errors import UserError
from snowmap.families import FAMILIES, family_of, resolve_model
from snowmap.io.prepare import slope_from_dem
from snowmap.io.read import check_unit, input_recipe
from snowmap.io.slope import nominal_pixel_m
from snowmap.scenario import scenario_from_table
from snowmap.vehicles import Vehicle, VehicleError, params_problem

SCENARIOS = (*CHAINS["both"], BASE_SCENARIO)


def _plain(da: xr.DataArray, name: str, like: xr.DataArray | None):
    """The 2-D float64 values of ``da`` (numpy, or dask chunked like ``like``), nodata NaN."""
    if "band" in da.dims:
        if da.sizes["band"] != 1:
            raise UserError(f"{name}: expected one band, got {da.sizes['band']}")
        da = da.squeeze("band", drop=True)
    if da.ndim != 2:
        raise UserError(f"{name}: expected a 2-D (y, x) array, got dims {da.dims}")
    if like is not None and (da.shape != like.shape or any(
            not np.allclose(da[d].values, like[d].values) for d in like.dims if d in da.coords)):
        raise UserError(f"{name}: not on the depth grid; use {name}.rio.reproject_match(depth)")
    values = da.data.astype(np.float64)
    if like is not None and like.chunks is not None:
        values = dask.array.asarray(values).rechunk(like.data.chunks)
    nodata = da.attrs.get("_FillValue", da.rio.nodata)
    if nodata is not None and not np.isnan(nodata):
        values = np.where(values == nodata, np.nan, values)
    return values


def _slope(dem, depth: xr.DataArray):
    """Steepest slope [rad] of the DEM values, edge-replicated at the border like the reader;
    dask arrays get the same one-pixel halo through ``map_overlap``."""
    crs, transform = depth.rio.crs, depth.rio.transform()
    if crs is None:
        raise UserError("depth: no CRS (set one with depth.rio.write_crs(...))")
    if not isinstance(dem, dask.array.Array):
        return slope_from_dem(np.pad(dem, 1, mode="edge"), crs, transform, 0)

    def block(z, block_info=None):
        # The overlapped chunk i starts 2 i rows later than chunk i of the original array.
        row0 = block_info[0]["array-location"][0][0] - 2 * block_info[0]["chunk-location"][0]
        return np.pad(slope_from_dem(z, crs, transform, row0), 1)

    return dem.map_overlap(block, depth=1, boundary="nearest", dtype=np.float64)


def _sample(values, side: int = 1024) -> np.ndarray:
    """Finite values of a decimated sample of a (numpy or dask) 2-D array, about
    ``side`` x ``side`` pixels, as the reader samples a file for its unit checks."""
    step = max(1, int(np.ceil(max(values.shape) / side)))
    sample = np.asarray(values[::step, ::step])
    return sample[np.isfinite(sample)].ravel()


def _flag_attrs(spec) -> dict:
    """CF flag attributes of a categorical band (``flag_values``) or a bitmask
    (``flag_masks``), with their ``flag_meanings``."""
    if spec.categorical:
        return {"flag_values": list(spec.categories),
                "flag_meanings": " ".join(v.replace(" ", "_") for v in spec.categories.values())}
    if spec.bits:
        return {"flag_masks": [value for value, _ in spec.bits],
                "flag_meanings": " ".join(name for _, name in spec.bits)}
    return {}


def _compute(job: Job, recipe, raw: dict, pixel_m: float, samples: int) -> dict:
    """The input edge and ``job.compute`` on numpy arrays, or lazily per dask chunk: every
    band of :meth:`Job.outputs` and table of :meth:`Job.tables` (``samples`` rows each,
    summed over the chunks of a row), by result key."""
    roles = list(raw)
    bands, tables = job.outputs(), job.tables()

    def run(*blocks, origin=(0, 0)):
        # origin: the chunk's first row and column, the Monte Carlo generator's counters.
        return job.compute({**recipe.prepare(**dict(zip(roles, blocks))), "origin": origin,
                            "pixel_m": pixel_m})

    def run_chunk(*blocks, block_info=None):
        location = block_info[0]["array-location"]
        return run(*blocks, origin=(location[0][0], location[1][0]))

    inputs = list(raw.values())
    if not isinstance(raw["depth"], dask.array.Array):
        results = run(*inputs)
        return {key: results[key] for key in (*bands, *tables)}
    # One task per chunk computes all its results (a dict); the products take theirs.
    chunks = dask.array.map_blocks(run_chunk, *inputs, dtype=object,
                                   meta=np.empty((0, 0), object))
    out = {key: chunks.map_blocks(operator.itemgetter(key), dtype=product.dtype,
                                  meta=np.empty((0, 0), product.dtype))
           for key, product in bands.items()}
    rows, cols = chunks.chunks
    for key, product in tables.items():
        per_chunk = chunks.map_blocks(lambda results, key=key: results[key][:, :, None],
                                      new_axis=0, chunks=((samples,), rows, (1,) * len(cols)),
                                      dtype=product.dtype, meta=np.empty((0, 0, 0), product.dtype))
        out[key] = per_chunk.sum(axis=2, dtype=product.dtype)
    return out


def mobility(depth: xr.DataArray, vehicle, *, density: xr.DataArray | None = None,
             swe: xr.DataArray | None = None, dem: xr.DataArray | None = None,
             sturm: tuple[str, int] | None = None, chains: str | None = None,
             model: str | None = None, surface: str | None = None,
             substrate: str | None = None, depth_unit: str = "m",
             density_unit: str = "kg/m3", swe_unit: str = "mm",
             snow: str | None = None, products=None, samples: int | None = None,
             seed: int | None = None, uncertainty: dict | None = None) -> xr.Dataset:
    """Speed, NOGO and the other products of ``snowmap run`` for xarray rasters.

    Parameters
    ----------
    depth : DataArray (y, x)   snow depth in ``depth_unit``; NaN or ``_FillValue`` = nodata.
    vehicle : str, Vehicle or Rover   a name in configs/vehicles or configs/rovers, a vehicle
        or rover file, or a loaded one.
    density, swe : DataArray, optional   one of them, on the depth grid (or ``sturm``).
    dem : DataArray, optional   elevation [m]; slope = steepest ascent (level without it).
    sturm : (snow_class, day_of_year), optional   density from depth by Sturm et al. (2010).
    chains : {"none", "with", "both"}   NRMM vehicles (default both).
    model : {"updated", "legacy"}   NRMM vehicles (default updated).
    surface, substrate : NRMM vehicles: scenario-wide classes (see ``snowmap.codes``).
    snow : str, optional   rovers only: snow preset of configs/snow (default dry-snow-by-density).
    products : list of str, optional   the products to return (default all).
    samples, seed : int, optional   Monte Carlo realisations and seed (as ``--samples`` and
        ``--seed``); with samples > 0 the Dataset also holds ``p_go``, ``speed_p10/p50/p90``
        and ``confidence`` per scenario and ``p_chains_turn_go`` (both chain scenarios).
    uncertainty : dict, optional   the ``[uncertainty]`` table of a scenario file (keys of
        :class:`snowmap.scenario.Uncertainty`); ``samples`` and ``seed`` override its own.

    Options of another family than the vehicle's are an error, as in a scenario file, and
    values that look like another unit than the declared one are an error, as for files
    (``snowmap.io.read``'s unit rules, on a sample of the values).

    Returns
    -------
    Dataset with ``<product>_<scenario>`` variables (the family's products, e.g. speed
    [km/h], nogo, reason, sinkage [m], resistance [N], drawbar [-], valid_range) and
    ``comparison_speed`` when both chain scenarios run, on the depth array's coordinates
    (CRS kept). Every band has its ``_FillValue``, so ``rio.to_raster`` writes the
    nodata tag. With samples > 0 also ``nogo_counts_<scenario>`` (dims ``realisation``,
    y: the NOGO pixels of each row in each realisation, what :func:`summary` turns into
    the NOGO area's interval) and the ``uncertainty_*`` settings as attributes.
    """
    if isinstance(vehicle, Vehicle) and (problem := params_problem(vehicle.params)):
        raise VehicleError(f"vehicle {vehicle.name!r}: {problem}")
    # Validate the options exactly as a scenario file would be.
    inputs = {"depth": "in-memory", "depth_unit": depth_unit, "density_unit": density_unit,
              "swe_unit": swe_unit}
    if density is not None:
        inputs["density"] = "in-memory"
    if swe is not None:
        inputs["swe"] = "in-memory"
    if sturm is not None:
        inputs["sturm"] = {"snow_class": sturm[0], "day_of_year": int(sturm[1])}
    family_fields = {"chains": chains, "model": model, "surface": surface,
                     "substrate": substrate, "snow": snow}
    name = vehicle if isinstance(vehicle, (str, Path)) else vehicle.name
    table = {"name": "api", "vehicle": str(name), "output": ".", "inputs": inputs,
             **{k: v for k, v in family_fields.items() if v is not None}}
    mc = {**(uncertainty or {}), **{k: v for k, v in (("samples", samples), ("seed", seed))
                                    if v is not None}}
    if mc:
        table["uncertainty"] = mc
    scenario = scenario_from_table(table, path=Path("snowmap.api.mobility"))
    if isinstance(vehicle, (str, Path)):
        family, record, settings = resolve_model(scenario)
    else:
        family, record = family_of(vehicle), vehicle
        settings = family.settings(scenario.family_fields, str(scenario.path), record)
    job = Job.for_run(family, record, settings, products, scenario.uncertainty)
    recipe = input_recipe(scenario.inputs)

    depth2d = depth.squeeze("band", drop=True) if "band" in depth.dims else depth
    raw = {"depth": _plain(depth, "depth", None)}
    for role, da in (("density", density), ("swe", swe)):
        if da is not None:
            raw[role] = _plain(da, role, depth2d)
    for role, values in raw.items():
        check_unit(role, f"{role} (array)", recipe, _sample(values))
    raw["slope_rad"] = (np.zeros(depth2d.shape) if dem is None
                        else _slope(_plain(dem, "dem", depth2d), depth2d))
    if isinstance(raw["depth"], dask.array.Array) and dem is None:
        raw["slope_rad"] = dask.array.zeros_like(raw["depth"])

    outputs = job.outputs()
    names = job.output_names()
    crs = depth2d.rio.crs
    pixel_m = math.nan  # only a correlated Monte Carlo needs it (and says so if missing)
    if crs is not None:
        try:
            pixel_m = nominal_pixel_m(crs, depth2d.rio.transform(), depth2d.shape[0])
        except ValueError:
            pass
    values = _compute(job, recipe, raw, pixel_m, scenario.uncertainty.samples)
    data_vars = {}
    specs = job.specs()
    for key in outputs:
        spec = specs[names[key]]
        data_vars[names[key]] = xr.DataArray(
            values[key].astype(spec.dtype), coords=depth2d.coords, dims=depth2d.dims,
            attrs={"long_name": spec.description, "units": spec.units, "_FillValue": spec.nodata,
                   **_flag_attrs(spec)})
    y = depth2d.dims[0]
    for key, product in job.tables().items():  # by (realisation, row): no band
        spec = product.spec(key[1])
        data_vars[output_name(*key)] = xr.DataArray(
            values[key], coords={y: depth2d[y]}, dims=("realisation", y),
            attrs={"long_name": spec.description, "units": spec.units})
    # As the GeoTIFF tags, and the Monte Carlo settings (numbers: netCDF has no booleans).
    mc_attrs = ({f"uncertainty_{k}": int(v) if isinstance(v, bool) else v
                 for k, v in dataclasses.asdict(scenario.uncertainty).items()}
                if scenario.uncertainty.samples else {})
    return xr.Dataset(data_vars, attrs={"vehicle": record.name, **family.tags(record, settings),
                                        **mc_attrs})


def summary(ds: xr.Dataset) -> dict:
    """The ``summary.json`` document of a Dataset that :func:`mobility` returned: its
    ``scenarios`` (areas GO / NOGO / nodata, NOGO by reason, GO speeds), ``comparison``
    with both chain scenarios and, with Monte Carlo samples, ``uncertainty`` (area by
    confidence class, expected NOGO area and its 5-95 % interval over the realisations,
    what chains turn GO), with the same summary code as ``snowmap run`` (ground areas from
    the Dataset's CRS).

    The Dataset must hold each scenario's speed, nogo and reason (and for the Monte Carlo
    summary its p_go, confidence and nogo_counts).
    """
    from rasterio.windows import Window

    from snowmap.engine.run import pixel_area_m2
    from snowmap.io.read import Grid
    from snowmap.products import RunSummary
    from snowmap.scenario import Uncertainty

    family = FAMILIES[ds.attrs["family"]]
    scenarios = tuple(s for s in SCENARIOS if output_name("nogo", s) in ds)
    crs, transform = ds.rio.crs, ds.rio.transform()
    height, width = ds.sizes[ds.rio.y_dim], ds.sizes[ds.rio.x_dim]
    grid = Grid(crs, transform, width, height)
    window = Window(0, 0, width, height)
    area = pixel_area_m2(grid, window)
    # The Dataset's results by (product, scenario), as a run's window hands them over.
    defaults = Uncertainty()
    uncertainty = Uncertainty(**{k: type(v)(ds.attrs.get(f"uncertainty_{k}", v))
                                 for k, v in dataclasses.asdict(defaults).items()})
    wanted = {p.name for p in family.products_for(replace(uncertainty, samples=1), scenarios)}
    results = {(p, s): np.asarray(ds[output_name(p, s)].values)
               for p in wanted for s in (*scenarios, None) if output_name(p, s) in ds}
    context = RunContext(scenarios, frozenset(p for p, _ in results), grid, uncertainty)
    summary = RunSummary(family, scenarios, run_consumers(context, figures=False))
    summary.add(window, results, area)
    return summary.document({k: v for k, v in ds.attrs.items()
                             if not k.startswith("uncertainty_")})
