"""``project.qgs``: a QGIS project that opens every product of a run, styled.

One layer group per chain scenario (``without chains``, ``with chains``), the chain
comparison and the bands of the whole run in their own groups (each band's
:attr:`~snowmap.io.write.ProductSpec.group`, from the catalogue); in each group the
NOGO layer is on top, then the reason, the speed and the validity-range layers, then the
rest. The project CRS is the map's.
Each layer carries the style of its ``.qml`` file, embedded (QGIS reads a project's
layer styles from the project, not from the ``.qml`` beside the file), except that in
the project the GO class of the NOGO layer is transparent, so the NOGO layer on top of
the speed layer shows where the vehicle stops and the speed where it goes. Paths are
relative: the folder can be moved or copied as a whole.

Checked with QGIS itself by ``make check-qgis`` (:mod:`snowmap.report.qgis_check`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from snowmap.catalogue import SCENARIO_LABELS
from snowmap.codes import NOGO_GO
from snowmap.io.styles import paletted_qml

# The groups of the chain scenarios, in the order they are listed (the first is shown).
SCENARIO_GROUPS = tuple(label for label in SCENARIO_LABELS.values() if label)
# Order inside a group, top first: what a planner reads first is drawn on top.
PRODUCT_ORDER = ("nogo", "reason", "speed", "valid_range")
VISIBLE = ("nogo", "speed")
GO_COLOUR_IN_PROJECT = (0, 0, 0, 0)
PROJECT_VERSION = "3.22.0"  # QGIS of Debian 12, the oldest we check the project with


def project_qgs(title: str, grid, specs, styles) -> str:
    """The project XML.

    Parameters
    ----------
    title : str   project title.
    grid : Grid   the run's CRS, transform and size.
    specs : {name: ProductSpec}   the products (files ``<name>.tif``).
    styles : {name: str}   each product's ``.qml`` text.
    """
    root = ET.Element("qgis", projectname=title, version=PROJECT_VERSION)
    ET.SubElement(root, "homePath", path="")
    ET.SubElement(root, "title").text = title
    ET.SubElement(root, "projectCrs").append(_srs(grid.crs))
    tree = ET.SubElement(root, "layer-tree-group")
    ET.SubElement(tree, "customproperties")
    groups = _groups(specs)
    for g, (label, names) in enumerate(groups.items()):
        group = ET.SubElement(tree, "layer-tree-group", name=label, expanded="1",
                              checked="Qt::Checked" if g == 0 else "Qt::Unchecked")
        ET.SubElement(group, "customproperties")
        for name in names:
            visible = specs[name].style_group in VISIBLE or len(names) == 1
            node = ET.SubElement(group, "layer-tree-layer", id=_layer_id(name),
                                 name=specs[name].description, source=f"./{name}.tif",
                                 providerKey="gdal", expanded="0", legend_exp="",
                                 checked="Qt::Checked" if visible else "Qt::Unchecked")
            ET.SubElement(node, "customproperties")
    canvas = ET.SubElement(root, "mapcanvas", name="theMapCanvas", annotationsVisible="1")
    ET.SubElement(canvas, "units").text = "degrees" if grid.crs.is_geographic else "meters"
    canvas.append(_extent(grid))
    ET.SubElement(canvas, "rotation").text = "0"
    ET.SubElement(canvas, "destinationsrs").append(_srs(grid.crs))
    layers = ET.SubElement(root, "projectlayers")
    for names in groups.values():
        for name in names:
            layers.append(_maplayer(name, specs[name], grid, styles[name]))
    props = ET.SubElement(root, "properties")
    ET.SubElement(ET.SubElement(props, "Paths"), "Absolute", type="bool").text = "false"
    # Without this flag QGIS ignores the projectCrs element.
    ET.SubElement(ET.SubElement(props, "SpatialRefSys"), "ProjectionsEnabled",
                  type="int").text = "1"
    ET.indent(root)
    return ("<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
            + ET.tostring(root, encoding="unicode") + "\n")


def write_project(path, title: str, out) -> None:
    """Write the project of an entered OutputSet ``out`` (styles from its written values)."""
    styles = {name: out.style(name) for name in out.specs}
    with open(path, "w", encoding="utf-8") as f:
        f.write(project_qgs(title, out.grid, out.specs, styles))


def _groups(specs) -> dict[str, list[str]]:
    """Layer names by group (:attr:`ProductSpec.group`), each group in PRODUCT_ORDER."""
    groups: dict[str, list[str]] = {}
    for name, spec in specs.items():
        groups.setdefault(spec.group or "every scenario", []).append(name)

    def rank(name):
        product = specs[name].style_group
        return PRODUCT_ORDER.index(product) if product in PRODUCT_ORDER else len(PRODUCT_ORDER)

    # Scenario groups first (the first is shown), then the comparison and other layers.
    order = [label for label in SCENARIO_GROUPS if label in groups]
    order += [label for label in groups if label not in order]
    return {label: sorted(groups[label], key=rank) for label in order}


def _layer_id(name: str) -> str:
    return f"snowmap_{name}"


def _srs(crs) -> ET.Element:
    srs = ET.Element("spatialrefsys", nativeFormat="Wkt")
    ET.SubElement(srs, "wkt").text = crs.to_wkt()
    ET.SubElement(srs, "proj4").text = crs.to_proj4().replace("=True", "")
    epsg = crs.to_epsg()
    ET.SubElement(srs, "srid").text = str(epsg or 0)
    ET.SubElement(srs, "authid").text = f"EPSG:{epsg}" if epsg else ""
    ET.SubElement(srs, "geographicflag").text = "true" if crs.is_geographic else "false"
    return srs


def _extent(grid) -> ET.Element:
    t = grid.transform
    xs = (t.c, t.c + t.a * grid.width)
    ys = (t.f, t.f + t.e * grid.height)
    extent = ET.Element("extent")
    for tag, value in (("xmin", min(xs)), ("ymin", min(ys)), ("xmax", max(xs)),
                       ("ymax", max(ys))):
        ET.SubElement(extent, tag).text = repr(float(value))
    return extent


def _maplayer(name, spec, grid, qml) -> ET.Element:
    layer = ET.Element("maplayer", type="raster", hasScaleBasedVisibilityFlag="0",
                       styleCategories="AllStyleCategories", minScale="1e+08", maxScale="0",
                       refreshOnNotifyEnabled="0", autoRefreshEnabled="0", autoRefreshTime="0")
    layer.append(_extent(grid))
    ET.SubElement(layer, "id").text = _layer_id(name)
    ET.SubElement(layer, "datasource").text = f"./{name}.tif"
    ET.SubElement(layer, "layername").text = spec.description
    ET.SubElement(layer, "srs").append(_srs(grid.crs))
    ET.SubElement(layer, "provider").text = "gdal"
    no_data = ET.SubElement(layer, "noData")
    ET.SubElement(no_data, "noDataList", bandNo="1", useSrcNoData="1")
    if spec.style_group == "nogo":
        qml = _nogo_over_speed(spec)
    style = ET.fromstring(qml.split("\n", 1)[1])  # drop the DOCTYPE line
    for child in style:  # the pipe (renderer) and the blend mode
        layer.append(child)
    return layer


def _nogo_over_speed(spec) -> str:
    colors = spec.colors or {}
    entries = []
    for code, label in sorted(spec.categories.items()):
        if code == NOGO_GO:
            entries.append((code, GO_COLOUR_IN_PROJECT, "GO (transparent: see the speed layer)"))
        else:
            entries.append((code, colors.get(code, (128, 128, 128, 255)), label))
    return paletted_qml(entries)
