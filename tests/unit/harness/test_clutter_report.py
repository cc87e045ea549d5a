"""The clutter report: tables and chart come from the rows alone, so the committed results
can be redrawn without running a trial."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from services.commands import write_clutter_report
from sim_harness.loop import wilson_interval
from tests.helpers import ROOT


def test_the_committed_tables_are_redrawn_exactly_from_their_rows(tmp_path: Path) -> None:
    src = ROOT / "docs" / "results" / "clutter.json"
    out = tmp_path / "clutter.json"
    shutil.copy(src, out)
    md = write_clutter_report(json.loads(out.read_text())["rows"], out)
    assert md == src.with_suffix(".md").read_text()
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("wins", "n", "lo", "hi"), [
    (217, 240, 0.861, 0.935), (0, 20, 0.0, 0.161), (20, 20, 0.839, 1.0)])
def test_wilson_intervals_match_the_textbook(wins: int, n: int, lo: float, hi: float) -> None:
    got = wilson_interval(wins, n)
    assert got == pytest.approx((lo, hi), abs=1e-3)
