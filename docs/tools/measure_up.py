"""Operations check of issue 1, from outside the project's code.

`adavlg up` start time; health of ports 50050-50055 from a plain grpcio-health-checking client;
`GET /readyz`; SIGTERM teardown time (no port, no service process left). Run from the
repository root with no stack running: `.venv/bin/python docs/tools/measure_up.py`.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import grpc
import httpx
from grpc_health.v1 import health_pb2, health_pb2_grpc

PORTS = [8080, *range(50050, 50056), *range(9091, 9096)]


def listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.1)
        return s.connect_ex(("127.0.0.1", port)) == 0


def main() -> int:
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "services.cli", "up"], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env={**os.environ, "ADAVLG_LOG_DIR": "/tmp/measure-logs"})
    assert proc.stdout is not None
    for line in proc.stdout:
        if "SERVING in" in line:
            print(line.strip())
            break
    print(f"launcher ready after {time.monotonic() - t0:.1f} s (wall, incl. interpreter start)")
    for port in range(50050, 50056):
        with grpc.insecure_channel(f"127.0.0.1:{port}") as ch:
            resp = health_pb2_grpc.HealthStub(ch).Check(health_pb2.HealthCheckRequest(),
                                                        timeout=2)
        print(port, health_pb2.HealthCheckResponse.ServingStatus.Name(resp.status))
    print("readyz", httpx.get("http://127.0.0.1:8080/readyz", timeout=5).status_code)
    t1 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    while any(listening(p) for p in PORTS) and time.monotonic() - t1 < 30:
        time.sleep(0.05)
    proc.wait(timeout=30)
    left = subprocess.run(["pgrep", "-f", r"python -m services\."], capture_output=True,
                          text=True).stdout.split()
    print(f"SIGTERM -> no listening port after {time.monotonic() - t1:.2f} s; launcher exit "
          f"{proc.returncode}; service processes left: {left}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
