"""The harness saves the gateway's viewer page of a plan when it can, and never fails a trial
for want of one, but a gateway that is down still stops the run."""

from __future__ import annotations

from pathlib import Path

import pytest

from adavlg.client import AdavlgError, GatewayUnreachableError
from sim_harness.loop import save_viewer_page


class _Client:
    def __init__(self, error: Exception | None = None) -> None:
        self.error = error

    def save_viewer(self, request_id: str, path: Path) -> Path:
        if self.error is not None:
            raise self.error
        path.write_text(f"<html>{request_id}</html>")
        return path


def test_the_page_is_written_where_asked(tmp_path: Path) -> None:
    path, why = save_viewer_page(_Client(), "r1", tmp_path / "deep" / "p.html")  # type: ignore[arg-type]
    assert (path, why) == (str(tmp_path / "deep" / "p.html"), "")
    assert "r1" in Path(path).read_text()


def test_a_gateway_without_history_gives_no_page_and_says_why(tmp_path: Path) -> None:
    client = _Client(AdavlgError(404, "the plan history is off"))
    assert save_viewer_page(client, "r1", tmp_path / "p.html") == (  # type: ignore[arg-type]
        "", "404: the plan history is off")


def test_a_gateway_that_is_down_still_stops_the_run(tmp_path: Path) -> None:
    client = _Client(GatewayUnreachableError("UNAVAILABLE", "gateway HTTP x unreachable"))
    with pytest.raises(GatewayUnreachableError):
        save_viewer_page(client, "r1", tmp_path / "p.html")  # type: ignore[arg-type]
