"""QGIS layer styles (``.qml``) written beside each product, and the colour ramps they use.

QGIS loads ``<name>.qml`` automatically as the default style of ``<name>.tif``. A
categorical product gets a paletted style (one colour and label per code); a continuous
one gets an interpolated pseudocolour ramp stretched over the product's value range.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

# Ramps as (position in [0, 1] of the value range, RGBA). Colours from ColorBrewer
# (C. Brewer, colorbrewer2.org): Blues for the GO speeds, from the slowest to the fastest
# pixel, with NOGO (0 km/h) a separate red stop (P. Tol's colour-blind-safe red), so no GO
# pixel is ever painted red or green-against-red (the fig5.png default palette); RdBu for
# signed quantities such as the drawbar coefficient, centred on 0. "sequential" is the
# perceptually uniform viridis (matplotlib). "probability" (P(GO), on a fixed 0-1 range)
# runs from PuOr's orange (certain NOGO) over RdYlBu's pale yellow (even odds) to its
# blue (certain GO): a diverging ramp with no red against green, which readers with a
# colour vision deficiency tell apart (both ColorBrewer schemes are marked colour-blind
# safe); plots/pgo.py draws pgo.png with the same stops.
RAMPS = {
    "speed": ((0.0, (198, 219, 239, 255)), (1 / 3, (107, 174, 214, 255)),
              (2 / 3, (33, 113, 181, 255)), (1.0, (8, 48, 107, 255))),
    "diverging": ((0.0, (202, 0, 32, 255)), (0.25, (244, 165, 130, 255)),
                  (0.5, (247, 247, 247, 255)), (0.75, (146, 197, 222, 255)),
                  (1.0, (5, 113, 176, 255))),
    "sequential": ((0.0, (68, 1, 84, 255)), (0.25, (59, 82, 139, 255)), (0.5, (33, 145, 140, 255)),
                   (0.75, (94, 201, 98, 255)), (1.0, (253, 231, 37, 255))),
    "probability": ((0.0, (230, 97, 1, 255)), (0.25, (253, 184, 99, 255)),
                    (0.5, (255, 255, 191, 255)), (0.75, (171, 217, 233, 255)),
                    (1.0, (44, 123, 182, 255))),
}
NOGO_SPEED_RGBA = (204, 51, 17, 255)
# A bitmask's flags: P. Tol's colour-blind-safe "muted" qualitative scheme, in bit order;
# a pixel inside every range (0) is pale grey.
FLAG_COLOURS = ((204, 102, 119, 255), (51, 34, 136, 255), (221, 204, 119, 255),
                (17, 119, 51, 255), (136, 204, 238, 255), (136, 34, 85, 255),
                (68, 170, 153, 255), (153, 153, 51, 255), (170, 68, 153, 255))
INSIDE_RGBA = (240, 240, 240, 255)

QGIS_VERSION = "3.28.0"  # the oldest long-term release whose style format this follows


def ramp_stops(ramp: str, vmin: float | None, vmax: float | None, units: str = ""):
    """Absolute ramp stops ``[(value, rgba, label), ...]`` for a product's value range.

    ``speed`` has a red stop at 0 km/h, labelled NOGO, then its GO ramp again from 0 to
    the largest value: two stops at 0, so QGIS paints exactly 0 red and any speed above
    0 in the GO colours (an interpolated ramp from red would paint slow GO pixels
    nearly red); ``diverging`` is symmetric about 0; ``sequential`` spans [vmin, vmax];
    ``probability`` spans [0, 1] whatever the values.
    An empty product (no valid pixel, ``vmin`` None) gets the range [0, 1].
    """
    if vmin is None or vmax is None:
        vmin, vmax = 0.0, 1.0
    if ramp == "speed":
        vmin = 0.0
    elif ramp == "probability":
        vmin, vmax = 0.0, 1.0
    elif ramp == "diverging":
        vmax = max(abs(vmin), abs(vmax))
        vmin = -vmax
    if not vmax > vmin:
        vmax = vmin + 1.0
    stops = []
    for f, rgba in RAMPS[ramp]:
        value = vmin + f * (vmax - vmin)
        stops.append((value, rgba, f"{value:.3g} {units}".strip()))
    if ramp == "speed":
        stops[0] = (0.0, stops[0][1], "GO, slowest")
        stops.insert(0, (0.0, NOGO_SPEED_RGBA, f"0 {units} (NOGO)".replace("  ", " ")))
    return stops


def paletted_qml(entries) -> str:
    """A paletted QGIS style from ``[(code, (r, g, b, a), label), ...]``."""
    renderer = _renderer("paletted")
    palette = ET.SubElement(renderer, "colorPalette")
    for code, rgba, label in entries:
        ET.SubElement(palette, "paletteEntry", value=str(code), color=_hex(rgba),
                      alpha=str(rgba[3]), label=label)
    return _document(renderer, resampling="nearestNeighbour")


def pseudocolor_qml(stops) -> str:
    """An interpolated single-band pseudocolour QGIS style from ``[(value, rgba, label), ...]``
    (see :func:`ramp_stops`)."""
    vmin, vmax = stops[0][0], stops[-1][0]
    renderer = _renderer("singlebandpseudocolor", classificationMin=_num(vmin),
                         classificationMax=_num(vmax))
    shader = ET.SubElement(ET.SubElement(renderer, "rastershader"), "colorrampshader",
                           colorRampType="INTERPOLATED", classificationMode="1", clip="0",
                           minimumValue=_num(vmin), maximumValue=_num(vmax), labelPrecision="2")
    for value, rgba, label in stops:
        ET.SubElement(shader, "item", value=_num(value), color=_hex(rgba), alpha=str(rgba[3]),
                      label=label)
    return _document(renderer, resampling="bilinear")


def bitmask_qml(bits) -> str:
    """A QGIS style for a bitmask band whose flags are ``bits`` (``((1 << i, name), ...)``).

    QGIS styles cannot test a bit, so the classes go by the highest flag set: a discrete
    ramp whose class i holds the values 2^i to 2^(i+1) - 1, labelled with flag i's name (the
    lower flags may be set too: the pixel's value says which). 0 is "inside every range".
    """
    stops = [(0.0, INSIDE_RGBA, "0: inside every fitted range")]
    for i, (value, name) in enumerate(sorted(bits)):
        stops.append((float(2 * value - 1), FLAG_COLOURS[i % len(FLAG_COLOURS)],
                      f"{name} ({value}), maybe with flags listed above"))
    vmax = stops[-1][0]
    renderer = _renderer("singlebandpseudocolor", classificationMin="0",
                         classificationMax=_num(vmax))
    shader = ET.SubElement(ET.SubElement(renderer, "rastershader"), "colorrampshader",
                           colorRampType="DISCRETE", classificationMode="1", clip="0",
                           minimumValue="0", maximumValue=_num(vmax), labelPrecision="0")
    for value, rgba, label in stops:
        ET.SubElement(shader, "item", value=_num(value), color=_hex(rgba), alpha=str(rgba[3]),
                      label=label)
    return _document(renderer, resampling="nearestNeighbour")


def _renderer(kind, **attrs):
    renderer = ET.Element("rasterrenderer", type=kind, band="1", opacity="1", alphaBand="-1",
                          nodataColor="", **attrs)
    ET.SubElement(renderer, "rasterTransparency")
    origin = ET.SubElement(renderer, "minMaxOrigin")
    for tag, text in (("limits", "None"), ("extent", "WholeRaster"), ("statAccuracy", "Estimated")):
        ET.SubElement(origin, tag).text = text
    return renderer


def _document(renderer, resampling) -> str:
    root = ET.Element("qgis", version=QGIS_VERSION, styleCategories="Symbology")
    pipe = ET.SubElement(root, "pipe")
    ET.SubElement(pipe, "provider").append(
        ET.Element("resampling", enabled="false", maxOversampling="2",
                   zoomedInResamplingMethod="nearestNeighbour",
                   zoomedOutResamplingMethod=resampling))
    pipe.append(renderer)
    ET.SubElement(pipe, "brightnesscontrast", brightness="0", contrast="0", gamma="1")
    ET.SubElement(pipe, "huesaturation", saturation="0", colorizeOn="0", grayscaleMode="0")
    ET.SubElement(pipe, "rasterresampler", maxOversampling="2")
    ET.SubElement(root, "blendMode").text = "0"
    ET.indent(root)
    return ("<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
            + ET.tostring(root, encoding="unicode") + "\n")


def _hex(rgba) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgba[:3])


def _num(value: float) -> str:
    return repr(float(value))
