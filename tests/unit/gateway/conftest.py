"""Gateway unit tests keep their plan history in a temporary file, not in the checkout."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def _plan_history(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    path = tmp_path / "plans.sqlite3"
    monkeypatch.setenv("ADAVLG_GATEWAY_HISTORY", str(path))
    return path
