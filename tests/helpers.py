"""Test helpers: free loopback ports and an env that points every service at them."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from services.runtime.config import BACKEND_NAMES, SERVICE_NAMES

ROOT = Path(__file__).resolve().parents[1]


def free_ports(n: int) -> list[int]:
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def stack_env(log_dir: Path, **extra: str) -> dict[str, str]:
    """Environment giving every service its own free gRPC and metrics port."""
    ports = free_ports(len(SERVICE_NAMES) + len(BACKEND_NAMES) + 1)
    env = {**os.environ, "ADAVLG_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1",
           "ADAVLG_GATEWAY_HISTORY": str(log_dir / "plans.sqlite3"),
           "ADAVLG_REASONER_STORE": str(log_dir / "knowledge.sqlite3")}
    for i, name in enumerate(SERVICE_NAMES):
        env[f"ADAVLG_{name.upper()}_ADDR"] = f"127.0.0.1:{ports[i]}"
    for j, name in enumerate(BACKEND_NAMES):
        env[f"ADAVLG_{name.upper()}_METRICS_PORT"] = str(ports[len(SERVICE_NAMES) + j])
    env["ADAVLG_GATEWAY_HTTP_PORT"] = str(ports[-1])
    env["ADAVLG_GATEWAY_URL"] = f"http://127.0.0.1:{ports[-1]}"
    env.update(extra)
    return env


def port_of(env: dict[str, str], name: str) -> int:
    return int(env[f"ADAVLG_{name.upper()}_ADDR"].rsplit(":", 1)[1])


def listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def spawn(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, *args], env=env, cwd=ROOT,
                            stdout=open(log, "ab"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def wait_until(predicate, timeout_s: float, interval_s: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval_s)
    return False
