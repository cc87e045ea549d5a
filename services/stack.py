"""Run a block of work against a live stack, starting one (`adavlg up`) if none answers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from adavlg.client import GraspClient
from services.runtime.config import gateway_http_url, service_addr


@contextmanager
def running_stack(timeout_s: float = 120.0, env: dict[str, str] | None = None,
                  ) -> Iterator[bool]:
    """Yield True when this call started the stack (and stops it afterwards); ``env`` adds
    settings for a stack started here (a running one is used as it is)."""
    with GraspClient(gateway_http_url(), service_addr("gateway")) as client:
        if client.wait_ready(timeout_s=1.0).ready:
            yield False
            return
        proc = subprocess.Popen([sys.executable, "-m", "services.cli", "up", "--timeout",
                                 str(timeout_s)], start_new_session=True,
                                stdout=subprocess.DEVNULL, env={**os.environ, **(env or {})})
        try:
            ready = client.wait_ready(timeout_s)
            if not ready.ready:
                raise RuntimeError(f"stack not ready after {timeout_s:.0f} s: down {ready.down}")
            yield True
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
