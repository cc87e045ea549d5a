"""Kept plans are addressed by the client's own request id, whatever it holds."""

from __future__ import annotations

import pytest

from adavlg.codecs import plan_id_from_path, plan_path

ODD_IDS = ["plain", "a/b", "cam/viewer", "x/request", ".", "..", "../etc", "a b;c\"d",
           "%2F", "naïve-ü", "?q=1", "#frag", "v" * 128]


@pytest.mark.parametrize("request_id", ODD_IDS)
@pytest.mark.parametrize("view", ["", "viewer", "request"])
def test_every_id_and_view_round_trips(request_id: str, view: str) -> None:
    path = plan_path(request_id) + (f"/{view}" if view else "")
    encoded = path.removeprefix("/v1/grasps/")
    assert "/" not in encoded.removesuffix(f"/{view}")  # the id is one path step
    assert "." not in encoded.removesuffix(f"/{view}")  # no dot segment to normalise away
    assert plan_id_from_path(path + "?top=3") == (request_id, view)


def test_an_encoded_suffix_belongs_to_the_id() -> None:
    assert plan_id_from_path("/v1/grasps/cam%2Fviewer") == ("cam/viewer", "")
    assert plan_id_from_path("/v1/grasps/cam/viewer") == ("cam", "viewer")
