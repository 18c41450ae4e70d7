"""BENCHMARKS.md: a rerun of one figure replaces its row and section only."""

from __future__ import annotations

from snowmap.bench.__main__ import FIGURES, report, update
from snowmap.bench.cases import Section


def _section(name, value):
    return Section(f"Figure {name}", f"{value} s", "<= 1 s", "met" if value <= 1 else "missed",
                   f"python -m snowmap.bench --only {name}", [f"details of {name}: {value}"])


def test_update_replaces_one_figure_and_keeps_the_rest():
    whole = report({name: _section(name, 1) for name in FIGURES}, 60.0, ("0.5", "0.7"))
    assert whole.count("Measured on ") == len(FIGURES)
    rover = FIGURES.index("rover") + 1
    updated = update(whole, {"rover": _section("rover", 7)}, ("3.0", "4.0"))
    new_lines, old_lines = updated.splitlines(), whole.splitlines()
    changed = [(a, b) for a, b in zip(old_lines, new_lines) if a != b]
    assert len(new_lines) == len(old_lines)
    assert f"| {rover} | Figure rover | 7 s | <= 1 s | missed |" in new_lines
    assert "details of rover: 7" in new_lines
    assert any("load average (1 min) of 3.0 at the start" in b for _, b in changed)
    # Only the rover's row, provenance, verdict and details changed.
    assert [b.split(" ")[0] for _, b in changed] == ["|", "Measured", "Goal:", "details"]
    assert update(updated, {"rover": _section("rover", 1)}, ("0.5", "0.7")).count(
        "details of rover: 1") == 1
