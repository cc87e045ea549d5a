"""A stack started for a benchmark that cannot come up says so at once, naming why."""

from __future__ import annotations

import subprocess
import sys

import pytest

from adavlg.client import Readiness
from services.stack import StackStartError, _await_ready


class _NeverReady:
    def __init__(self) -> None:
        self.asked = 0

    def wait_ready(self, timeout_s: float) -> Readiness:
        self.asked += 1
        return Readiness(False, ["gateway"], {})


def test_a_launcher_that_died_fails_the_wait_with_its_exit_code() -> None:
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    proc.wait()
    client = _NeverReady()
    with pytest.raises(StackStartError, match="exited with code 3 during start-up"):
        _await_ready(client, proc, timeout_s=600)  # type: ignore[arg-type]
    assert client.asked == 1  # not polled until the timeout


def test_a_launcher_still_starting_fails_at_the_timeout_naming_what_is_down() -> None:
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        with pytest.raises(StackStartError, match="not ready after 0 s: down gateway"):
            _await_ready(_NeverReady(), proc, timeout_s=0.0)  # type: ignore[arg-type]
    finally:
        proc.kill()
        proc.wait()
