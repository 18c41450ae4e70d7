"""``item.json``: the run as a STAC item, so catalogues and data pipelines can index it.

One item per run, one asset per product GeoTIFF (relative href), plus the summary, the
figure, the report and the QGIS project when the run writes them. Every GeoTIFF asset
has the raster extension (data type, nodata, unit, resolution, and the value range of a
continuous band) and every categorical one the classification extension (code, name,
colour). The projection extension gives the map's CRS, shape and transform; geometry and
bbox are in WGS 84, as STAC requires. The item's datetime is the snow date when the
scenario gives one (``snowmap:snow_date``), else the time of the run.
"""

from __future__ import annotations

import datetime
import math

import numpy as np
import pystac
from pystac.extensions.classification import Bitfield, Classification, ClassificationExtension
from pystac.extensions.projection import ProjectionExtension
from pystac.extensions.raster import DataType, NoDataStrings, RasterBand, RasterExtension, Statistics
from rasterio.warp import transform_geom

from snowmap.io.slope import pixel_size_m

COG_MEDIA_TYPE = pystac.MediaType.COG
OTHER_ASSETS = {  # file -> (media type, role, title)
    "summary.json": (pystac.MediaType.JSON, "metadata", "Run summary"),
    "fig5.png": (pystac.MediaType.PNG, "overview", "Speed and NOGO maps"),
    "report.html": (pystac.MediaType.HTML, "metadata", "Run report"),
    "project.qgs": ("application/x-qgis", "metadata", "QGIS project"),
}


def stac_item(doc: dict, grid, specs, value_ranges: dict, files=(), date: str | None = None
              ) -> pystac.Item:
    """The STAC item of a run.

    Parameters
    ----------
    doc : dict   the run's summary document (scenario, vehicle, model, created...).
    grid : Grid   CRS, transform and size of every product.
    specs : {name: ProductSpec}   the products, files ``<name>.tif``.
    value_ranges : {name: (min, max)}   of the continuous products.
    files : names of the run's other files (assets when known in :data:`OTHER_ASSETS`).
    date : str, optional   the snow date (ISO ``YYYY-MM-DD``): the item's datetime; else
        the run's creation time.
    """
    t = grid.transform
    xs = (t.c, t.c + t.a * grid.width)
    ys = (t.f, t.f + t.e * grid.height)
    ring = [(min(xs), min(ys)), (max(xs), min(ys)), (max(xs), max(ys)), (min(xs), max(ys)),
            (min(xs), min(ys))]
    geometry = transform_geom(grid.crs, "EPSG:4326", {"type": "Polygon", "coordinates": [ring]})
    lons = [p[0] for p in geometry["coordinates"][0]]
    lats = [p[1] for p in geometry["coordinates"][0]]
    when = (datetime.datetime.fromisoformat(date).replace(tzinfo=datetime.UTC) if date
            else datetime.datetime.fromisoformat(doc["created"]))
    item = pystac.Item(
        id=f"{doc['scenario']}", geometry=geometry,
        bbox=[min(lons), min(lats), max(lons), max(lats)], datetime=when,
        properties={"title": f"{doc['scenario']}: {doc['vehicle']} ({doc['model']} model)",
                    "created": doc["created"], "snowmap:vehicle": doc["vehicle"],
                    "snowmap:vehicle_kind": doc.get("vehicle_kind"),
                    "snowmap:model": doc["model"], "snowmap:version": doc["snowmap_version"],
                    "snowmap:chain_scenarios": list(doc.get("scenarios", {})),
                    # Without a snow date the item's datetime is the run's (STAC needs one).
                    "snowmap:snow_date": date})
    proj = ProjectionExtension.ext(item, add_if_missing=True)
    epsg = grid.crs.to_epsg()
    if epsg:
        proj.code = f"EPSG:{epsg}"
    else:
        proj.wkt2 = grid.crs.to_wkt()
    proj.shape = [grid.height, grid.width]
    proj.transform = list(t)[:6]
    # Ground resolution [m] at the middle row (a geographic grid's varies with latitude).
    dx, dy = pixel_size_m(grid.crs, t, grid.height // 2, 1)
    resolution = math.sqrt(float(np.mean(dx)) * float(np.mean(dy)))
    for name, spec in specs.items():
        asset = pystac.Asset(href=f"./{name}.tif", media_type=COG_MEDIA_TYPE,
                             title=spec.description, roles=["data"])
        item.add_asset(name, asset)
        band = RasterBand.create(nodata=_nodata(spec.nodata), data_type=DataType(spec.dtype),
                                 spatial_resolution=resolution,
                                 unit=None if spec.units == "-" else spec.units)
        # A bitmask's minimum and maximum say nothing of which bits are set.
        if not (spec.categorical or spec.bitmask) and name in value_ranges:
            lo, hi = value_ranges[name]
            band.statistics = Statistics.create(minimum=float(lo), maximum=float(hi))
        RasterExtension.ext(asset, add_if_missing=True).bands = [band]
        if spec.categorical:
            colors = spec.colors or {}
            ClassificationExtension.ext(asset, add_if_missing=True).classes = [
                Classification.create(value=int(code), name=label,
                                      color_hint=_hex(colors[code]) if code in colors else None)
                for code, label in sorted(spec.categories.items())]
        if spec.bits:
            ClassificationExtension.ext(asset, add_if_missing=True).bitfields = [
                Bitfield.create(offset=value.bit_length() - 1, length=1, name=flag,
                                classes=[Classification.create(value=0, name="inside"),
                                         Classification.create(value=1, name="outside")])
                for value, flag in spec.bits]
    for name in files:
        if name in OTHER_ASSETS:
            media, role, title = OTHER_ASSETS[name]
            item.add_asset(name.replace(".", "_"), pystac.Asset(href=f"./{name}", media_type=media,
                                                                 title=title, roles=[role]))
    return item


def write_item(path, doc: dict, out, date: str | None = None) -> None:
    """Write the item of an entered OutputSet ``out`` to ``path`` (relative asset hrefs)."""
    ranges = {name: out.value_range(name) for name in out.specs
              if out.value_range(name) is not None}
    files = (*out.json_files, *out.extra_files)
    item = stac_item(doc, out.grid, out.specs, ranges, files, date)
    pystac.write_file(item, include_self_link=False, dest_href=str(path))


def _nodata(value: float):
    if math.isnan(value):
        return NoDataStrings.NAN
    return int(value) if float(value).is_integer() else float(value)


def _hex(rgba) -> str:
    return "{:02X}{:02X}{:02X}".format(*rgba[:3])
