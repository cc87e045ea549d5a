"""Sim tests build procedural objects into a per-session cache, never into ~/.cache."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest


@pytest.fixture(scope="session", autouse=True)
def object_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    path = str(tmp_path_factory.mktemp("objects"))
    previous = os.environ.get("ADAVLG_OBJECT_CACHE")
    os.environ["ADAVLG_OBJECT_CACHE"] = path
    yield path
    if previous is None:
        os.environ.pop("ADAVLG_OBJECT_CACHE", None)
    else:
        os.environ["ADAVLG_OBJECT_CACHE"] = previous
