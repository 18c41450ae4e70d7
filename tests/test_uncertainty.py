"""The Monte Carlo (probability of GO): exact limits, an exact probability, and draws that
do not depend on how the map is computed."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
import rasterio
from engine_scene import make_scene, scenario_toml
from scipy.stats import norm

from snowmap.codes import (
    MODEL_UPDATED,
    NOGO_GO,
    NOGO_NODATA,
    REASON_GO,
    SINKAGE_BOUNDED,
    SUBSTRATE_SOIL,
    SURFACE_UNDISTURBED,
)
from snowmap.engine import dask as dask_engine
from snowmap.engine.job import Job
from snowmap.engine.run import run_scenario
from snowmap.families import load_model
from snowmap.kernels.uncertainty import (
    _minus_two_log,
    _sort_columns,
    _uniform32,
    _unit_circle,
    input_deviates,
    merge_exchange_network,
    model_multipliers,
    normal_pair,
    pixel_key,
    row_key,
)
from snowmap.physics.nrmm import nrmm_point
from snowmap.physics.nrmm.model import belly_table
from snowmap.scenario import ScenarioError, Uncertainty, load_scenario, scenario_from_table

ZERO = dict(depth_sd_m=0.0, depth_rel_sd=0.0, density_sd_kg_m3=0.0, slope_sd_deg=0.0,
            model=False)
MC_PRODUCTS = ("p_go", "speed_p10", "speed_p50", "speed_p90", "confidence")


def quiet(*_):
    pass


def _job(uncertainty, vehicle="hemtt"):
    family, record = load_model(vehicle)
    return Job.for_run(family, record, family.settings({}, "test", record),
                       uncertainty=uncertainty)


def _arrays(shape=(40, 60), seed=3):
    rng = np.random.default_rng(seed)
    arrays = {"depth_m": rng.uniform(0.0, 1.0, shape),
              "density_kg_m3": rng.uniform(80.0, 450.0, shape),
              "slope_rad": rng.uniform(0.0, 0.4, shape),
              "surface": np.full(shape, -1, np.int8), "substrate": np.full(shape, -1, np.int8)}
    arrays["depth_m"][0, :3] = [np.nan, -0.2, 0.0]  # nodata, invalid, snow-free
    return arrays


def test_zero_spread_gives_the_deterministic_map():
    results = _job(Uncertainty(samples=7, seed=5, **ZERO)).compute(_arrays())
    for s in ("nochains", "chains"):
        mapped = results["nogo", s] != NOGO_NODATA
        p = results["p_go", s]
        assert np.array_equal(p[mapped], (results["nogo", s][mapped] == NOGO_GO).astype(np.float32))
        assert np.isnan(p[~mapped]).all() and (results["confidence", s][~mapped] == 255).all()
        assert set(np.unique(results["confidence", s][mapped])) <= {0, 2}
        for band in ("speed_p10", "speed_p50", "speed_p90"):
            assert np.array_equal(results[band, s][mapped], results["speed", s][mapped])
    turned = (results["nogo", "nochains"] == 1) & (results["nogo", "chains"] == 0)
    mapped = results["nogo", "chains"] != NOGO_NODATA
    assert np.array_equal(results["p_chains_turn_go", None][mapped],
                          turned[mapped].astype(np.float32))


def _go(depth, density, vehicle):
    r = nrmm_point(depth, density, 0.0, SURFACE_UNDISTURBED, SUBSTRATE_SOIL, 0, MODEL_UPDATED,
                   vehicle, SINKAGE_BOUNDED, belly_table(vehicle, MODEL_UPDATED, SINKAGE_BOUNDED))
    return r.reason == REASON_GO


def test_p_go_of_an_uncertain_depth_matches_the_normal_probability():
    """Uniform snow of depth h, depth error sigma only: P(GO) = Phi((h_thr - h) / sigma)."""
    family, record = load_model("hemtt")
    density = 250.0
    lo, hi = 0.05, 2.5  # GO at lo, NOGO at hi (the HEMTT high-centres from about 1.67 m)
    assert _go(lo, density, record.params) and not _go(hi, density, record.params)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _go(mid, density, record.params) else (lo, mid)
    threshold, sigma = lo, 0.05
    # GO everywhere below the threshold and NOGO above, within 5 sigma of it.
    for h in np.linspace(threshold - 5 * sigma, threshold + 5 * sigma, 41):
        assert _go(h, density, record.params) == (h <= threshold)
    depth = threshold + 0.3 * sigma
    shape, samples = (30, 40), 150
    arrays = {"depth_m": np.full(shape, depth), "density_kg_m3": np.full(shape, density),
              "slope_rad": np.zeros(shape), "surface": np.full(shape, -1, np.int8),
              "substrate": np.full(shape, -1, np.int8)}
    u = Uncertainty(samples=samples, seed=11, **{**ZERO, "depth_sd_m": sigma})
    results = _job(u).compute(arrays)
    want = norm.cdf((threshold - depth) / sigma)
    draws = shape[0] * shape[1] * samples  # independent Bernoulli draws
    error = math.sqrt(want * (1 - want) / draws)
    assert abs(float(results["p_go", "nochains"].mean()) - want) < 4 * error


@numba.njit
def _pairs(n):
    key = row_key(7, 3, 12)
    out = np.empty((n, 2))
    for j in range(n):
        out[j] = normal_pair(pixel_key(key, j), 1)
    return out


def test_normal_deviates_are_standard_normal_pairs():
    pairs = _pairs(20000)
    tol = 4 / math.sqrt(pairs.shape[0])
    for z in pairs.T:
        assert abs(z.mean()) < tol and abs(z.std() - 1.0) < tol / math.sqrt(2)
        assert abs(np.mean(z < -1.0) - norm.cdf(-1.0)) < tol * math.sqrt(0.16 * 0.84)
    assert abs(np.corrcoef(pairs.T)[0, 1]) < tol


@numba.njit
def _transforms(bits):
    out = np.empty((bits.size, 4))
    for j in range(bits.size):
        u = _uniform32(bits[j])
        out[j, 0], out[j, 1] = u, _minus_two_log(u)
        out[j, 2], out[j, 3] = _unit_circle(bits[j])
    return out


def test_box_muller_transforms_are_as_accurate_as_their_docstrings_say():
    # Every 32-bit pattern's extremes and quarter-turn edges, and a spread between.
    edges = [0, 1, 2, 2**30 - 1, 2**30, 2**31 - 1, 2**31, 3 * 2**30, 2**32 - 2, 2**32 - 1]
    bits = np.concatenate([np.array(edges, np.uint64),
                           np.random.default_rng(3).integers(0, 2**32, 100_000, dtype=np.uint64)])
    u, minus_two_log, x, y = _transforms(bits).T
    assert ((u > 0.0) & (u < 1.0)).all()
    assert np.allclose(minus_two_log, -2.0 * np.log(u), rtol=2.5e-9, atol=0.0)
    # The angle: the quarter turn from the top two bits, the offset from the other 30.
    quarter = (bits >> np.uint64(30)).astype(np.float64)
    offset = ((bits & np.uint64(2**30 - 1)).astype(np.float64) + 0.5) / 2**30 - 0.5
    theta = (quarter + offset) * (math.pi / 2.0)
    assert np.abs(x - np.cos(theta)).max() < 2e-9 and np.abs(y - np.sin(theta)).max() < 2e-9


@pytest.mark.parametrize("n", [1, 2, 3, 7, 16, 33, 100, 129])
def test_the_sorting_network_sorts_every_column(n):
    values = np.random.default_rng(n).uniform(0.0, 30.0, (n, 150)).astype(np.float32)
    values[:, :5] = 0.0  # ties
    values[::2, 5] = 7.5
    network = merge_exchange_network(n)
    assert (network[:, 0] < network[:, 1]).all()
    want = np.sort(values, axis=0)
    _sort_columns(values, network, np.empty((n, 64), np.float32))
    assert np.array_equal(values, want)


def test_model_multipliers_are_one_without_model_error():
    resistance, traction = model_multipliers(3, 5, 0.0, 0.0)
    assert resistance.tolist() == [1.0] * 5 and traction.tolist() == [1.0] * 5
    resistance, traction = model_multipliers(3, 5, 0.28, 0.1)
    assert len(set(resistance)) == 5 and not np.array_equal(resistance, traction)


def test_seeds_reproduce_and_differ():
    arrays = _arrays()
    a = _job(Uncertainty(samples=20, seed=1)).compute(arrays)
    b = _job(Uncertainty(samples=20, seed=1)).compute(arrays)
    c = _job(Uncertainty(samples=20, seed=2)).compute(arrays)
    for name in MC_PRODUCTS:
        assert np.array_equal(a[name, "chains"], b[name, "chains"], equal_nan=True)
    assert not np.array_equal(a["p_go", "chains"], c["p_go", "chains"], equal_nan=True)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mc-scene")
    paths = make_scene(folder)
    text = "block_size = 64\n[uncertainty]\nsamples = 24\nseed = 9\ndepth_rel_sd = 0.2\n"
    return folder, load_scenario(scenario_toml(folder, paths, extra=text))


def _bands(folder):
    names = [f"{p}_{s}" for p in MC_PRODUCTS for s in ("nochains", "chains")]
    out = {}
    for name in names + ["p_chains_turn_go"]:
        with rasterio.open(folder / f"{name}.tif") as ds:
            out[name] = ds.read(1)
    return out


def test_maps_are_bit_identical_across_blocks_threads_and_engines(scene):
    folder, scenario = scene
    threads = numba.get_num_threads()
    runs = {"blocks-64": dict(block_size=64), "blocks-1024": dict(block_size=1024),
            "dask-threads": dict(engine="dask", scheduler=dask_engine.THREADS, block_size=128)}
    docs = {}
    try:
        for name, options in runs.items():
            docs[name] = run_scenario(scenario.with_overrides(output=folder / name, **options),
                                      progress=False, echo=quiet)
        numba.set_num_threads(1)
        run_scenario(scenario.with_overrides(output=folder / "one-thread"), progress=False,
                     echo=quiet)
    finally:
        numba.set_num_threads(threads)
    reference = _bands(folder / "blocks-64")
    assert 0.0 < np.nanmean(reference["p_go_nochains"]) < 1.0
    for name in ("blocks-1024", "dask-threads", "one-thread"):
        for band, values in _bands(folder / name).items():
            assert np.array_equal(values, reference[band], equal_nan=True), (name, band)
    mc = docs["blocks-64"]["uncertainty"]
    for s in ("nochains", "chains"):
        low, high = mc["scenarios"][s]["nogo_km2_5_95_percent"]
        assert low <= mc["scenarios"][s]["expected_nogo_km2"] <= high
    assert (folder / "blocks-64" / "pgo.png").stat().st_size > 0


def test_zero_spread_summary_is_the_deterministic_one(scene, tmp_path):
    folder, scenario = scene
    table = dict(samples=5, seed=1, **ZERO)
    zero = scenario.with_overrides(output=tmp_path / "zero", uncertainty=Uncertainty(**table))
    doc = run_scenario(zero, progress=False, echo=quiet)
    for s in ("nochains", "chains"):
        mc, det = doc["uncertainty"]["scenarios"][s], doc["scenarios"][s]["area_km2"]
        assert mc["expected_nogo_km2"] == pytest.approx(det["nogo"], rel=1e-12)
        assert mc["nogo_km2_5_95_percent"] == pytest.approx([det["nogo"]] * 2, rel=1e-12)
        assert mc["area_km2_by_confidence"]["go"] == pytest.approx(det["go"], rel=1e-12)
        assert mc["area_km2_by_confidence"]["uncertain"] == 0.0


def test_api_takes_the_same_options_and_gives_the_runs_pixels(scene, tmp_path):
    xr = pytest.importorskip("xarray")
    import rioxarray  # noqa: F401

    import snowmap.api

    folder, scenario = scene

    def open_da(name, chunks=None):
        return rioxarray.open_rasterio(folder / f"{name}.tif", masked=True,
                                       chunks=chunks).squeeze("band", drop=True)

    options = dict(samples=12, seed=4, uncertainty={"depth_rel_sd": 0.2})
    at_once = snowmap.api.mobility(open_da("depth"), "hemtt", density=open_da("density"),
                                   dem=open_da("dem"), **options)
    chunked = snowmap.api.mobility(open_da("depth", 64), "hemtt",
                                   density=open_da("density", 64), dem=open_da("dem", 64),
                                   **options).compute()
    run = scenario.with_overrides(output=tmp_path / "run", samples=12, seed=4)
    run_scenario(run, progress=False, echo=quiet)
    assert isinstance(at_once, xr.Dataset)
    for name in ("p_go_nochains", "speed_p90_chains", "confidence_chains", "p_chains_turn_go"):
        assert np.array_equal(at_once[name].values, chunked[name].values, equal_nan=True)
        with rasterio.open(tmp_path / "run" / f"{name}.tif") as ds:
            assert np.array_equal(at_once[name].values, ds.read(1), equal_nan=True), name
    assert at_once["confidence_chains"].attrs["flag_meanings"] == "GO uncertain NOGO"


def test_uncertainty_table_errors_name_the_field(tmp_path):
    base = {"name": "a", "vehicle": "hemtt", "output": "o",
            "inputs": {"depth": "d.tif", "density": "r.tif"}}
    path = tmp_path / "s.toml"
    for table, message in (({"samples": "10"}, "'uncertainty.samples' must be int"),
                           ({"samples": -1}, "'uncertainty.samples' must be in"),
                           ({"depth_sd": 0.1}, "unknown field 'uncertainty.depth_sd'"),
                           ({"slope_sd_deg": -2.0}, "'uncertainty.slope_sd_deg' must be"),
                           ({"model": 1}, "'uncertainty.model' must be bool")):
        with pytest.raises(ScenarioError, match=message):
            scenario_from_table({**base, "uncertainty": table}, path)
    scenario = scenario_from_table({**base, "uncertainty": {"samples": 3, "depth_sd_m": 0}},
                                   path)
    assert scenario.uncertainty == Uncertainty(samples=3, depth_sd_m=0.0)
    assert scenario.with_overrides(samples=50, seed=8).uncertainty == Uncertainty(
        samples=50, seed=8, depth_sd_m=0.0)
    with pytest.raises(ScenarioError, match="--seed must be"):
        scenario.with_overrides(seed=-1)


def test_products_of_a_run_without_samples_are_unchanged():
    names = {name for name, _ in _job(Uncertainty()).outputs()}
    assert not names & {"p_go", "confidence", "p_chains_turn_go"}
    one_scenario = _job(Uncertainty(samples=4), vehicle="m113").outputs()
    assert ("p_go", "base") in one_scenario and ("p_chains_turn_go", None) not in one_scenario


def test_rover_zero_spread_is_deterministic_and_draws_do_not_depend_on_threads():
    family, record = load_model("frostyboy")
    settings = family.settings({}, "t", record)
    arrays = _arrays((24, 30))
    arrays["depth_m"] *= 0.6  # a light rover: mostly shallow snow
    zero = Job.for_run(family, record, settings, uncertainty=Uncertainty(samples=4, **ZERO))
    results = zero.compute(arrays)
    mapped = results["nogo", "base"] != NOGO_NODATA
    assert np.array_equal(results["p_go", "base"][mapped],
                          (results["nogo", "base"][mapped] == NOGO_GO).astype(np.float32))
    assert np.array_equal(results["speed_p50", "base"][mapped], results["speed", "base"][mapped])
    job = Job.for_run(family, record, settings, uncertainty=Uncertainty(samples=6, seed=2))
    threads = numba.get_num_threads()
    try:
        many = job.compute(arrays)
        numba.set_num_threads(1)
        one = job.compute(arrays)
    finally:
        numba.set_num_threads(threads)
    for name in MC_PRODUCTS:
        assert np.array_equal(many[name, "base"], one[name, "base"], equal_nan=True)
    assert 0.0 < np.nanmean(many["p_go", "base"]) < 1.0


def _uniform_arrays(shape, depth, density=250.0):
    return {"depth_m": np.full(shape, depth), "density_kg_m3": np.full(shape, density),
            "slope_rad": np.zeros(shape), "surface": np.full(shape, -1, np.int8),
            "substrate": np.full(shape, -1, np.int8), "pixel_m": 3.0}


def test_correlated_deviates_do_not_depend_on_the_window_and_are_standard_normal():
    cell = 7.3  # lattice spacing [pixels]
    whole = np.empty((3, 120))
    input_deviates(5, 2, 41, 0, cell, whole)
    for col0, n in ((37, 83), (64, 20), (119, 1)):
        part = np.empty((3, n))
        input_deviates(5, 2, 41, col0, cell, part)
        assert np.array_equal(part, whole[:, col0:col0 + n])
    # Each pixel's deviate is standard normal, on a node and between nodes alike.
    draws = np.empty((4000, 3, 6))
    for r in range(draws.shape[0]):
        input_deviates(9, r, 3, 0, cell, draws[r])
    tol = 4 / math.sqrt(draws.shape[0])
    assert np.abs(draws.mean(axis=0)).max() < tol
    assert np.abs(draws.std(axis=0) - 1.0).max() < tol
    # Neighbours err alike, inputs independently.
    assert np.corrcoef(draws[:, 0, 0], draws[:, 0, 1])[0, 1] > 0.9
    assert abs(np.corrcoef(draws[:, 0, 0], draws[:, 1, 0])[0, 1]) < tol


def test_correlated_maps_are_bit_identical_across_windows():
    u = Uncertainty(samples=9, seed=3, correlation_length_m=25.0)
    arrays = _arrays((40, 60))
    arrays["pixel_m"] = 3.0
    whole = _job(u).compute(arrays)
    for rows, cols in ((slice(0, 17), slice(0, 60)), (slice(17, 40), slice(0, 23)),
                       (slice(17, 40), slice(23, 60))):
        part = {k: v[rows, cols] for k, v in arrays.items() if isinstance(v, np.ndarray)}
        results = _job(u).compute({**part, "pixel_m": 3.0, "origin": (rows.start, cols.start)})
        for name in MC_PRODUCTS:
            for s in ("nochains", "chains"):
                assert np.array_equal(results[name, s], whole[name, s][rows, cols],
                                      equal_nan=True), (name, s)


def test_correlation_raises_the_spread_of_the_nogo_area():
    """Independent pixel errors average out over a map; errors correlated over 30 m do
    not, so the NOGO area varies more from realisation to realisation."""
    family, record = load_model("hemtt")
    lo, hi = 0.05, 2.5
    assert _go(lo, 250.0, record.params) and not _go(hi, 250.0, record.params)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _go(mid, 250.0, record.params) else (lo, mid)
    arrays = _uniform_arrays((48, 48), lo)
    spread = {}
    for length in (0.0, 30.0):
        u = Uncertainty(samples=60, seed=4, correlation_length_m=length, **ZERO | {
            "depth_sd_m": 0.05})
        counts = _job(u).compute(arrays)["nogo_counts", "nochains"].sum(axis=1)
        spread[length] = counts.var()
    assert spread[30.0] > 20 * spread[0.0]


def test_a_correlation_shorter_than_a_pixel_is_independent_per_pixel():
    arrays = _arrays((10, 12))
    arrays["pixel_m"] = 3.0
    a = _job(Uncertainty(samples=5, seed=2)).compute(arrays)
    b = _job(Uncertainty(samples=5, seed=2, correlation_length_m=2.9)).compute(arrays)
    for name in MC_PRODUCTS:
        assert np.array_equal(a[name, "chains"], b[name, "chains"], equal_nan=True)


def test_api_summary_is_the_runs_monte_carlo_summary(scene, tmp_path):
    pytest.importorskip("xarray")
    import rioxarray  # noqa: F401

    import snowmap.api

    folder, scenario = scene

    def open_da(name, chunks=None):
        return rioxarray.open_rasterio(folder / f"{name}.tif", masked=True,
                                       chunks=chunks).squeeze("band", drop=True)

    options = dict(samples=10, seed=6, uncertainty={"depth_rel_sd": 0.2,
                                                     "correlation_length_m": 40.0})
    u = Uncertainty(samples=10, seed=6, depth_rel_sd=0.2, correlation_length_m=40.0)
    doc = run_scenario(scenario.with_overrides(output=tmp_path / "run", uncertainty=u),
                       progress=False, echo=quiet)
    for chunks in (None, 64):
        ds = snowmap.api.mobility(open_da("depth", chunks), "hemtt",
                                  density=open_da("density", chunks),
                                  dem=open_da("dem", chunks), **options)
        got = snowmap.api.summary(ds.compute())["uncertainty"]
        assert got.keys() == doc["uncertainty"].keys()
        assert got["correlation_length_m"] == 40.0 and got["samples"] == 10
        for s in ("nochains", "chains"):
            for key, value in doc["uncertainty"]["scenarios"][s].items():
                assert got["scenarios"][s][key] == pytest.approx(value, rel=1e-9), (s, key)
        assert got["expected_chains_turn_go_km2"] == pytest.approx(
            doc["uncertainty"]["expected_chains_turn_go_km2"], rel=1e-9)
