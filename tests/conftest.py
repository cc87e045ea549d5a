"""Shared fixtures: a whole stack started by the real launcher on free loopback ports."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from services.runtime.config import SERVICE_NAMES
from tests.helpers import listening, port_of, spawn, stack_env, wait_until


@dataclass
class Stack:
    env: dict[str, str]
    log_dir: Path
    http_url: str

    def grpc_target(self, name: str) -> str:
        return f"127.0.0.1:{port_of(self.env, name)}"

    def log_text(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text()


@pytest.fixture(scope="session")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    """`adavlg up` with every service, torn down by SIGTERM after the session."""
    log_dir = tmp_path_factory.mktemp("stack-logs")
    hands_dir = tmp_path_factory.mktemp("user-hands")
    env = stack_env(log_dir, ADAVLG_GATEWAY_MAX_BODY_BYTES=str(8 * 1024 * 1024),
                    ADAVLG_HANDS_DIR=str(hands_dir))
    proc = spawn(["-m", "services.cli", "up", "--timeout", "120"], env, log_dir / "launcher.log")
    url = env["ADAVLG_GATEWAY_URL"]

    def ready() -> bool:
        if proc.poll() is not None:
            raise AssertionError("launcher exited:\n" + (log_dir / "launcher.log").read_text())
        try:
            return httpx.get(f"{url}/readyz", timeout=1.0).status_code == 200
        except httpx.HTTPError:
            return False

    assert wait_until(ready, 150), (log_dir / "launcher.log").read_text()
    yield Stack(env, log_dir, url)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)
    ports = [port_of(env, n) for n in SERVICE_NAMES]
    assert wait_until(lambda: not any(listening(p) for p in ports), 15)
