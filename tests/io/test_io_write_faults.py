"""OutputSet under faults: full disk, kills at every step of the commit, a second run,
leftovers of killed runs, a folder named like a product, no symbolic links.

Faults are injected through ``snowmap.io.write.fault_hook`` (called at every step of the
writing and of the commit) and, where the machine allows it, a real full tmpfs.
"""

import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
from fault_sets import GRID, SINKAGE, SPECS, TAGS, WIDER, write_set
from rasterio.windows import Window
from rio_cogeo.cogeo import cog_validate

from snowmap.errors import UserError
from snowmap.io import write as write_module
from snowmap.io.read import Grid
from snowmap.io.write import OutputError, OutputSet

HERE = Path(__file__).resolve().parent

# Every step of a commit of WIDER over a set of SPECS, in order.
COMMIT_STEPS = ["converted speed", "converted nogo", "converted sinkage", "verified", "set",
                "linked sinkage.tif", "linked sinkage.qml", "switched", "cleaned"]


def digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).iterdir()) if p.is_file() and not p.name.startswith(".")}


def hidden(folder):
    return sorted(p for p in os.listdir(folder) if p.startswith("."))


def shown_runs(folder):
    """The run each file a user can open comes from (a name that shows nothing is left out)."""
    runs = {}
    for p in sorted(Path(folder).iterdir()):
        if p.name.startswith(".") or not p.exists():
            continue
        if p.suffix == ".tif":
            assert cog_validate(p, quiet=True)[0], p
            with rasterio.open(p) as ds:
                runs[p.name] = ds.tags()["run"]
                run = float(runs[p.name])
                assert (ds.read(1) == (run if p.stem != "nogo" else run % 2)).all()
        elif p.name == "summary.json":
            runs[p.name] = str(json.loads(p.read_text())["run"])
    return runs


def in_child(folder, run, specs, step="never"):
    """Write a set in a child process that SIGKILLs itself at ``step``."""
    return subprocess.run([sys.executable, str(HERE / "fault_sets.py"), str(folder), str(run),
                           specs, step], capture_output=True, text=True, timeout=120)


def raise_at(step, exc):
    def hook(now):
        if now == step:
            raise exc
    return hook


@pytest.fixture
def hook(monkeypatch):
    def install(fn):
        monkeypatch.setattr(write_module, "fault_hook", fn)
    return install


@pytest.fixture
def earlier(tmp_path):
    """A folder holding a committed set of run 1, and its digest."""
    write_set(tmp_path, 1)
    return tmp_path, digest(tmp_path)


@pytest.mark.parametrize("step", COMMIT_STEPS)
def test_sigkill_at_every_commit_step_shows_one_whole_set(earlier, step):
    folder, before = earlier
    assert in_child(folder, 2, "wide", step).returncode == -signal.SIGKILL
    runs = shown_runs(folder)
    if step in ("switched", "cleaned"):
        assert runs == dict.fromkeys(["nogo.tif", "sinkage.tif", "speed.tif", "summary.json"], "2")
    else:
        assert runs == dict.fromkeys(["nogo.tif", "speed.tif", "summary.json"], "1")
        assert digest(folder) == before
    # The next run removes what the killed one left and commits normally.
    write_set(folder, 3)
    assert shown_runs(folder) == dict.fromkeys(["nogo.tif", "speed.tif", "summary.json"], "3")
    current = os.readlink(folder / ".snowmap-current")
    assert [h for h in hidden(folder)
            if h not in (".snowmap.lock", ".snowmap-current")] == [current]
    assert not os.path.lexists(folder / "sinkage.tif")


@pytest.mark.parametrize("step", ["write speed", "converted nogo", "verified", "set",
                                  "linked sinkage.tif"])
def test_a_full_disk_at_any_step_is_one_line_and_keeps_the_earlier_set(earlier, hook, step):
    folder, before = earlier
    hook(raise_at(step, OSError(errno.ENOSPC, "No space left on device")))
    with pytest.raises(OutputError) as info:
        write_set(folder, 2, specs=WIDER)
    assert str(info.value) == (f"output folder '{folder}': writing the outputs failed "
                               f"(No space left on device); nothing was replaced")
    assert info.value.exit_code == 1
    assert digest(folder) == before and shown_runs(folder)["speed.tif"] == "1"
    assert not os.path.lexists(folder / "sinkage.tif")
    assert [h for h in hidden(folder) if h.startswith((".snowmap-staging", ".snowmap-link"))] == []


def test_a_full_disk_under_the_callers_own_staged_files_is_one_line(earlier):
    # summary.json and fig5.png are written by the caller into the staging folder.
    folder, before = earlier
    with pytest.raises(OutputError, match="writing the outputs failed .No space left on device."):
        with OutputSet(folder, GRID, SPECS, TAGS, overwrite=True, extra_files=("fig5.png",)):
            raise OSError(errno.ENOSPC, "No space left on device")
    assert digest(folder) == before


def test_a_cog_cut_short_by_a_full_disk_is_never_committed(earlier, hook):
    # GDAL can report success on a full disk and leave a truncated file: the read-back
    # verification catches it before the commit.
    folder, before = earlier

    def truncate(step):
        if step == "converted speed":
            (cog,) = folder.glob(".snowmap-staging-*/speed.tif")
            os.truncate(cog, cog.stat().st_size // 2)

    hook(truncate)
    with pytest.raises(OutputError, match="writing the outputs failed .*nothing was replaced"):
        write_set(folder, 2, noise=True)
    assert digest(folder) == before


@pytest.mark.parametrize("size, phase", [("2m", "staging"), ("7m", "converting")])
def test_a_real_full_disk(tmp_path, monkeypatch, size, phase):
    # A small tmpfs: run 1 (two products of 300 x 200, staged in 1.3 MB, committed in a few
    # kB) fits; run 2 (three noise products of 1024 x 512, 4.5 MB staged uncompressed
    # plus their overview levels, 1.1 MB, then converted to COGs as large) fills it while
    # staging (2 MB) or while converting (7 MB).
    # Needs root and mount.
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(disk)],
                             capture_output=True)
    if mounted.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        write_set(disk / "out", 1)
        before = digest(disk / "out")
        steps = []
        monkeypatch.setattr(write_module, "fault_hook", steps.append)
        to_cog = OutputSet._to_cog  # called once every band is staged in full

        def converting(self, *args):
            steps.append("overviews")
            return to_cog(self, *args)

        monkeypatch.setattr(OutputSet, "_to_cog", converting)
        big = Grid(GRID.crs, GRID.transform, 1024, 512)
        with pytest.raises(OutputError, match="writing the outputs failed"):
            write_set(disk / "out", 2, specs=WIDER, grid=big, noise=True)
        assert "verified" not in steps
        assert ("overviews" in steps) == (phase == "converting")
        assert digest(disk / "out") == before
        assert [h for h in hidden(disk / "out") if h.startswith(".snowmap-staging")] == []
    finally:
        subprocess.run(["umount", str(disk)], check=True)


def test_a_second_run_into_the_folder_is_refused_in_one_line(earlier):
    folder, before = earlier
    with pytest.raises(RuntimeError, match="first run fails"):
        with OutputSet(folder, GRID, SPECS, TAGS, overwrite=True):
            with pytest.raises(UserError) as info:
                OutputSet(folder, GRID, WIDER, TAGS, overwrite=True)
            assert str(info.value) == (f"output folder '{folder}' is being written by another "
                                       f"snowmap run; wait for it to end or choose another "
                                       f"output folder")
            # ... and from another process (the lock is the kernel's, not this process's).
            child = in_child(folder, 2, "narrow")
            assert "is being written by another snowmap run" in child.stderr
            raise RuntimeError("first run fails")
    assert digest(folder) == before
    write_set(folder, 2)  # the lock went with the first set
    assert shown_runs(folder)["speed.tif"] == "2"


def test_leftovers_of_killed_runs_are_removed_by_the_next_run(earlier):
    folder, _ = earlier
    for name in (".snowmap-staging-dead", ".snowmap-set-dead"):
        (folder / name).mkdir()
        (folder / name / "speed.tif").write_bytes(b"x" * 1000)
    os.symlink(".snowmap-current/ghost.tif", folder / "ghost.tif")  # of a set never committed
    os.symlink(".snowmap-set-dead", folder / ".snowmap-current.dead")
    write_set(folder, 2)
    current = os.readlink(folder / ".snowmap-current")
    assert hidden(folder) == sorted([".snowmap.lock", ".snowmap-current", current])
    assert not os.path.lexists(folder / "ghost.tif")


def test_leftovers_stay_while_a_run_holds_the_folder(earlier):
    folder, _ = earlier
    with pytest.raises(RuntimeError, match="stop"):
        with OutputSet(folder, GRID, SPECS, TAGS, overwrite=True):
            (folder / ".snowmap-staging-live").mkdir()
            with pytest.raises(UserError, match="being written by another snowmap run"):
                OutputSet(folder, GRID, SPECS, TAGS, overwrite=True)
            assert (folder / ".snowmap-staging-live").is_dir()  # maybe a live run's: kept
            raise RuntimeError("stop")


@pytest.mark.parametrize("name", ["nogo.tif", "speed.qml", "nogo.tif.aux.xml", "summary.json"])
def test_a_folder_named_like_a_product_is_refused_before_anything_is_replaced(earlier, name):
    folder, before = earlier
    (folder / name).unlink()
    (folder / name).mkdir()
    before.pop(name, None)
    with pytest.raises(UserError) as info:
        write_set(folder, 2)
    assert str(info.value) == (f"output path '{folder / name}' is a folder, not a file; "
                               f"move it away or choose another output folder")
    assert digest(folder) == before


def test_without_overwrite_an_earlier_set_of_other_products_is_refused(earlier):
    folder, before = earlier
    with pytest.raises(UserError, match="holds the outputs of an earlier run; use --overwrite"):
        with OutputSet(folder, GRID, {"sinkage": SINKAGE}, TAGS):
            pass
    assert digest(folder) == before


def test_the_output_folder_removed_mid_run_is_one_line(tmp_path, hook):
    folder = tmp_path / "out"
    hook(lambda step: shutil.rmtree(folder) if step == "verified" else None)
    with pytest.raises(OutputError, match=f"output folder '{folder}': writing the outputs failed"):
        write_set(folder, 1)


def test_an_interrupt_during_the_commit_commits_nothing(earlier, hook):
    folder, before = earlier
    hook(raise_at("linked sinkage.qml", KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        write_set(folder, 2, specs=WIDER)
    assert digest(folder) == before and not os.path.lexists(folder / "sinkage.tif")


def test_without_symbolic_links_files_are_renamed_into_place(tmp_path, monkeypatch):
    monkeypatch.setattr(write_module, "_symlinks_work", lambda folder: False)
    write_set(tmp_path, 1)
    write_set(tmp_path, 2)
    assert not any(p.is_symlink() for p in tmp_path.iterdir())
    assert shown_runs(tmp_path) == dict.fromkeys(["nogo.tif", "speed.tif", "summary.json"], "2")
    # An older snowmap's plain files become the links of the next set.
    monkeypatch.undo()
    write_set(tmp_path, 3)
    assert (tmp_path / "speed.tif").is_symlink()
    assert shown_runs(tmp_path) == dict.fromkeys(["nogo.tif", "speed.tif", "summary.json"], "3")


@pytest.mark.parametrize("width, height", [(1, 1200), (1200, 1), (2, 700)])
def test_a_one_pixel_strip_gives_valid_cogs(tmp_path, width, height):
    grid = Grid(GRID.crs, GRID.transform, width, height)
    with OutputSet(tmp_path, grid, SPECS, TAGS) as out:
        w = Window(0, 0, width, height)
        out.write("speed", w, np.full((height, width), 5.0))
        out.write("nogo", w, np.zeros((height, width), np.uint8))
    for name in SPECS:
        valid, errors, warnings = cog_validate(tmp_path / f"{name}.tif", quiet=True)
        assert valid and errors == [], errors


@pytest.mark.parametrize("failing", [1, "last"])
def test_a_failure_on_a_writer_thread_is_one_line_at_the_next_write_or_the_commit(
        earlier, monkeypatch, failing):
    # The windows are encoded and appended on writer threads: an I/O error there surfaces
    # at the caller's next write, or at the commit for the last window.
    folder, before = earlier
    calls = []
    encode = write_module.encode_tile

    def failing_encode(tile, compress):
        calls.append(tile.shape)
        if len(calls) == (3 if failing == "last" else 1):  # one tile a product
            raise OSError(errno.EIO, "Input/output error")
        return encode(tile, compress)

    monkeypatch.setattr(write_module, "encode_tile", failing_encode)
    monkeypatch.setattr(write_module, "WRITERS", 1)  # the windows in order: "last" is the last
    with pytest.raises(OutputError) as info:
        write_set(folder, 2, specs=WIDER)
    assert str(info.value) == (f"output folder '{folder}': writing the outputs failed "
                               f"(Input/output error); nothing was replaced")
    assert digest(folder) == before and not os.path.lexists(folder / "sinkage.tif")
    assert [h for h in hidden(folder) if h.startswith((".snowmap-staging", ".snowmap-link"))] == []
