"""report.html: self-contained, complete, and shown by a real browser without error."""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from browser import Page, chromium
from engine_scene import make_scene, scenario_toml

from snowmap.engine.run import run_scenario
from snowmap.families import FAMILIES
from snowmap.report.html import render_report
from snowmap.scenario import load_scenario


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    paths = make_scene(folder)
    scenario = load_scenario(scenario_toml(folder, paths))
    doc = run_scenario(scenario, progress=False, echo=lambda *_: None)
    return folder / "out", doc


def test_report_is_self_contained(run):
    out, _ = run
    text = (out / "report.html").read_text(encoding="utf-8")
    # Nothing is fetched: no script, stylesheet link or remote URL; the figure is inline.
    assert "<script" not in text and "<link" not in text
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert text.count('src="data:image/png;base64,') == 1
    for needle in ("Chain comparison", "NOGO by reason", "GO % of mapped", "nodata % of grid",
                   "Newly GO", "depth.tif", "speed_chains.tif"):
        assert needle in text, needle


def test_report_explains_the_chain_comparison(run):
    _, doc = run
    text = render_report(doc)
    c = doc["comparison"]
    assert f"{c['newly_go_pixels']} pixels that only go with chains" in text
    assert f"{c['mean_speed_newly_go_kmh']:.1f} km/h" in text


def test_report_renders_keys_it_does_not_know(run):
    _, doc = run
    doc = json.loads(json.dumps(doc))
    doc["routes"] = [{"route": "A-B", "time_h": 1.25}, {"route": "A-C", "time_h": None}]
    doc["scenarios"]["chains"]["extrapolated_percent"] = {"depth": 12.5}
    text = render_report(doc)
    assert "Route times (routes)" in text and "A-C" in text and "1.25" in text
    assert "Extrapolated" in text and "12.5" in text


def _browser_or_skip() -> str:
    path = chromium()
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is not installed in CI (.ci/run installs it)")
        pytest.skip("chromium is not installed (apt-get install chromium); CI runs this test")
    return path


def test_report_loads_in_chromium_without_error_and_shows_the_figure(run):
    out, _ = run
    from PIL import Image

    with Page(_browser_or_skip()) as page:
        page.load((out / "report.html").as_uri())
        images = page.evaluate("[...document.images].map(i => [i.complete, i.naturalWidth])")
        box = page.evaluate("(() => { const r = document.querySelector('figure img')"
                            ".getBoundingClientRect(); return [r.left, r.top + window.scrollY,"
                            " r.width, r.height]; })()")
        shot = page.screenshot(clip=dict(zip(("x", "y", "width", "height"), box)))
        assert page.messages == []
    assert images and all(done and width > 0 for done, width in images)
    pixels = np.asarray(Image.open(io.BytesIO(shot)).convert("L"), dtype=float)
    assert pixels.shape[0] > 200 and pixels.shape[1] > 400
    # A figure, not a blank or one-colour box: the map's colours vary across the image.
    assert pixels.std() > 20


def test_project_opens_every_layer_grouped_with_nogo_on_top(run):
    import xml.etree.ElementTree as ET

    out, doc = run
    root = ET.parse(out / "project.qgs").getroot()
    tifs = sorted(p.name for p in out.glob("*.tif"))
    layers = root.findall("projectlayers/maplayer")
    assert sorted(m.findtext("datasource") for m in layers) == [f"./{t}" for t in tifs]
    assert root.findtext("properties/Paths/Absolute") == "false"
    assert root.findtext("projectCrs/spatialrefsys/authid") == doc["grid"]["crs"]
    groups = root.findall("layer-tree-group/layer-tree-group")
    assert [g.get("name") for g in groups] == ["without chains", "with chains",
                                               "every scenario", "chain comparison"]
    for group, scen in zip(groups, ("nochains", "chains")):
        sources = [node.get("source") for node in group.findall("layer-tree-layer")]
        assert sources[0] == f"./nogo_{scen}.tif"
        assert len(sources) == len([p for p in FAMILIES["nrmm"].products if p.per_scenario])
    for layer in layers:
        name = layer.findtext("datasource")[2:-4]
        renderer = layer.find("pipe/rasterrenderer")
        style = ET.parse(out / f"{name}.qml").getroot().find("pipe/rasterrenderer")
        assert renderer.get("type") == style.get("type"), name
        assert layer.findtext("srs/spatialrefsys/authid") == doc["grid"]["crs"]
        if name.startswith("nogo_"):  # GO transparent over the speed layer, NOGO as styled
            entries = {e.get("value"): e for e in renderer.iter("paletteEntry")}
            assert entries["0"].get("alpha") == "0"
            assert entries["1"].get("color") == style.find(".//paletteEntry[@value='1']").get("color")
        elif renderer.get("type") == "singlebandpseudocolor":  # the .qml's ramp, stop for stop
            assert ([i.attrib for i in renderer.iter("item")]
                    == [i.attrib for i in style.iter("item")])


QGIS_PYTHON = "/usr/bin/python3"


def test_qgis_loads_the_project_and_renders_it(run, tmp_path):
    import subprocess

    out, _ = run
    has_qgis = os.path.exists(QGIS_PYTHON) and subprocess.run(
        [QGIS_PYTHON, "-c", "import qgis.core"], capture_output=True).returncode == 0
    if not has_qgis:
        pytest.skip("QGIS is not installed (apt-get install python3-qgis qgis-providers)")
    script = Path(__file__).parents[1] / "snowmap" / "report" / "qgis_check.py"
    result = subprocess.run([QGIS_PYTHON, str(script), str(out), "--png",
                             str(tmp_path / "qgis.png")], capture_output=True, text=True,
                            env={**os.environ, "QT_QPA_PLATFORM": "offscreen"}, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    layers = len(list(out.glob("*.tif")))  # every product of both scenarios and the comparison
    assert f"{layers} valid, styled layers" in result.stdout


def test_stac_item_validates_and_describes_every_product(run):
    pystac = pytest.importorskip("pystac")
    rio_stac = pytest.importorskip("rio_stac")
    out, _ = run
    item = pystac.Item.from_file(str(out / "item.json"))
    item.validate()  # core, projection, raster and classification schemas (shipped with pystac)
    tifs = sorted(p.stem for p in out.glob("*.tif"))
    data = sorted(k for k, a in item.assets.items() if "data" in (a.roles or []))
    assert data == tifs
    for name in ("summary_json", "fig5_png", "report_html", "project_qgs"):
        assert item.assets[name].href.startswith("./")
    for name in tifs:
        asset = item.assets[name].to_dict()
        # rio-stac reads the committed file; the item written before the commit agrees.
        theirs = rio_stac.create_stac_item(str(out / f"{name}.tif"), with_proj=True,
                                           with_raster=True)
        band, their_band = asset["raster:bands"][0], theirs.assets["asset"].to_dict()[
            "raster:bands"][0]
        assert band["data_type"] == their_band["data_type"]
        assert str(float(band["nodata"])) == str(float(their_band["nodata"]))  # "nan" too
        assert item.bbox == pytest.approx(theirs.bbox, abs=1e-9)
        assert item.properties["proj:shape"] == theirs.properties["proj:shape"]
        if name.startswith(("nogo_", "reason_", "valid_range_")):
            names = {c["value"]: c["name"] for c in asset["classification:classes"]}
            assert names[1] in ("NOGO", "traction", "outside")
        elif name == "out_of_range":  # a bitmask: no min/max that would read as a scale
            assert "statistics" not in band
            fields = asset["classification:bitfields"]  # one named flag per fitted range
            assert [(f["offset"], f["name"]) for f in fields] == [
                (bit.bit_length() - 1, flag) for bit, flag in FAMILIES["nrmm"].validity_bits]
        else:
            stats = band["statistics"]
            assert stats["minimum"] <= their_band["statistics"]["minimum"] + 1e-6
            assert stats["maximum"] >= their_band["statistics"]["maximum"] - 1e-6


def test_report_of_one_scenario_has_no_chain_section(run):
    _, doc = run
    doc = json.loads(json.dumps(doc))
    del doc["comparison"], doc["scenarios"]["chains"]
    doc["inputs"].pop("dem")
    text = render_report(doc)
    assert "Chain comparison" not in text and "without chains" in text
    assert "level everywhere: no DEM was given" in text


ROUTE_DOC = {
    "scenario": "s", "vehicle": "hemtt", "cost_model": "grade along each move", "crs": "EPSG:32611",
    "points": [{"name": "from", "x": 1.0, "y": 2.0, "row": 3, "col": 4},
               {"name": "to", "x": 5.0, "y": 6.0, "row": 7, "col": 8}],
    "isochrones_h": [0.05, 0.1],
    "scenarios": {"nochains": {"route": True, "time_h": 0.2, "length_km": 8.0,
                               "mean_speed_kmh": 40.0, "share_by_speed_kmh": {"40+": 0.6}},
                  "chains": {"route": True, "time_h": 0.15, "length_km": 6.5,
                             "mean_speed_kmh": 43.3, "share_by_speed_kmh": {"40+": 0.7}}},
    "comparison": {"time_saved_h": 0.05, "time_saved_percent": 25.0, "length_change_km": -1.5},
}


def test_route_report_gives_times_and_what_chains_save():
    from snowmap.report.html import render_route_report

    text = render_route_report(ROUTE_DOC)
    assert "Route times" in text and "12.0" in text and "9.0" in text  # minutes
    assert "3.0 min less (25 % of the time without chains)" in text
    assert "1.50 km shorter" in text and "3 min, 6 min" in text


def test_run_report_points_to_the_route_report(run):
    _, doc = run
    text = render_report(doc, context={"route_report": "route/report.html"})
    assert '<a href="route/report.html">' in text
