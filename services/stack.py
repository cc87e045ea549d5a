"""Run a block of work against a live stack, starting one (`adavlg up`) if none answers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

from adavlg.client import GraspClient
from services.runtime.config import RuntimeSettings, gateway_http_url, service_addr


class StackStartError(RuntimeError):
    """The stack this process started did not come up."""


def _await_ready(client: GraspClient, proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    """Until the gateway is ready; fails at once when the launcher exits (a service died
    during start-up) instead of waiting out the timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        ready = client.wait_ready(timeout_s=min(1.0, max(deadline - time.monotonic(), 0.1)))
        if ready.ready:
            return
        code = proc.poll()
        if code is not None:
            raise StackStartError(f"`adavlg up` exited with code {code} during start-up "
                                  f"(its message names the service; logs in "
                                  f"{RuntimeSettings.from_env().log_dir}/)")
        if time.monotonic() >= deadline:
            raise StackStartError(f"stack not ready after {timeout_s:.0f} s: down "
                                  f"{', '.join(ready.down)}")


@contextmanager
def stack_client(timeout_s: float = 120.0) -> Iterator[GraspClient]:
    """A client of the configured stack (`running_stack`: started here when none answers),
    with ``timeout_s`` per call."""
    with running_stack() as _, GraspClient(gateway_http_url(), service_addr("gateway"),
                                           timeout_s=timeout_s) as client:
        yield client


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
            _await_ready(client, proc, timeout_s)
            yield True
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
