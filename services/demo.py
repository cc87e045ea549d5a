"""`adavlg demo` / `make demo`: bring the stack up, verify it end to end, shut it down."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from adavlg.client import GraspClient
from services.runtime.config import gateway_http_url, service_addr


def _start_stack(timeout_s: float) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "services.cli", "up", "--timeout",
                             str(timeout_s)], start_new_session=True)


def _stop_stack(proc: subprocess.Popen[bytes]) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            return proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            return proc.wait()
    return proc.returncode or 0


def run_demo(out_dir: str = "docs/demo", timeout_s: float = 90.0) -> int:
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    stack = _start_stack(timeout_s)
    client = GraspClient(gateway_http_url(), service_addr("gateway"))
    try:
        ready = client.wait_ready(timeout_s)
        if stack.poll() is not None or not ready.ready:
            print(f"demo: stack not ready (down: {ready.down})", file=sys.stderr)
            return 1
        print(f"\ndemo: all backends SERVING after {time.monotonic() - t0:.1f} s: "
              f"{ready.backends}")
        print(f"demo: gateway gRPC health: {client.grpc_health('adavlg.v1.GraspService')}")
        from services.demo_jobs import dynamic_job, functional_job, main_job

        code = main_job(client, Path(out_dir))
        code = functional_job(client, Path(out_dir)) or code
        return dynamic_job(client, Path(out_dir)) or code
    finally:
        client.close()
        code = _stop_stack(stack)
        print(f"demo: stack stopped (launcher exit {code})")
