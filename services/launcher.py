"""`adavlg up`: every service in its own spawned process, started in dependency order.

Each child is exec'd (``python -m services.<name>``; gRPC forbids fork after channels exist) in
its own session so a terminal Ctrl-C reaches only the launcher, which then stops the children in
reverse order. Any child dying stops the whole stack and makes the launcher exit non-zero.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from services.runtime import probe
from services.runtime.config import (
    GRPC_SERVICE_NAMES,
    SERVICE_NAMES,
    RuntimeSettings,
    bind_host,
    gateway_http_port,
    listen_port,
    metrics_port,
)


@dataclass
class Child:
    name: str
    process: subprocess.Popen[bytes]
    log_path: Path
    log_file: IO[bytes]
    grpc_port: int


class LaunchError(RuntimeError):
    pass


def _endpoints(name: str, grpc_port: int) -> str:
    if name == "gateway":
        return f"http://127.0.0.1:{gateway_http_port()}  grpc 127.0.0.1:{grpc_port}"
    return f"grpc 127.0.0.1:{grpc_port}  metrics :{metrics_port(name)}"


def wait_serving(child: Child, timeout_s: float) -> None:
    """Poll the child's gRPC health (its full service name) until SERVING or it dies."""
    deadline = time.monotonic() + timeout_s
    target = f"127.0.0.1:{child.grpc_port}"
    while time.monotonic() < deadline:
        if child.process.poll() is not None:
            raise LaunchError(f"{child.name} exited with code {child.process.returncode} during "
                              f"start-up; see {child.log_path}")
        try:
            if probe.check(target, GRPC_SERVICE_NAMES[child.name], timeout_s=0.5) == "SERVING":
                return
        except Exception:
            pass
        time.sleep(0.1)
    raise LaunchError(f"{child.name} not SERVING on {target} after {timeout_s:.0f} s; "
                      f"see {child.log_path}")


def service_ports(name: str) -> dict[str, int]:
    """Every port a service listens on, by what it is for."""
    ports = {"gRPC": listen_port(name)}
    if name == "gateway":
        ports["HTTP"] = gateway_http_port()
    else:
        ports["metrics"] = metrics_port(name)
    return ports


def ports_in_use(names: list[str], host: str) -> list[str]:
    """"name kind port" for each port of ``names`` something already answers on: a stack left
    running would otherwise look healthy to the health checks of the new one."""
    probe_host = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1"}.get(host, host)
    taken = []
    for name in names:
        for kind, port in service_ports(name).items():
            try:
                socket.create_connection((probe_host, port), timeout=0.2).close()
            except OSError:  # refused, unreachable or unresolvable: nothing answers there
                continue
            taken.append(f"{name} {kind} {port}")
    return taken


class Launcher:
    def __init__(self, names: list[str], log_dir: Path, start_timeout_s: float = 60.0) -> None:
        unknown = [n for n in names if n not in SERVICE_NAMES]
        if unknown:
            raise LaunchError(f"unknown service(s) {unknown}; choose from {list(SERVICE_NAMES)}")
        self.names = [n for n in SERVICE_NAMES if n in names]  # dependency order
        self.log_dir = log_dir
        self.start_timeout_s = start_timeout_s
        self.children: list[Child] = []
        self._stopping = False

    def spawn(self, name: str) -> Child:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f"{name}.log"
        log_file = open(log_path, "ab")  # noqa: SIM115 - lives as long as the child
        process = subprocess.Popen(
            [sys.executable, "-m", f"services.{name}"], stdout=log_file,
            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"})
        child = Child(name, process, log_path, log_file, listen_port(name))
        self.children.append(child)
        return child

    def start(self) -> None:
        taken = ports_in_use(self.names, bind_host())
        if taken:
            raise LaunchError(f"port(s) already in use: {', '.join(taken)}; another stack is "
                              "running (stop it, or give this one other ports: "
                              "ADAVLG_<SERVICE>_ADDR / _METRICS_PORT / ADAVLG_GATEWAY_HTTP_PORT)")
        t0 = time.monotonic()
        for name in self.names:
            child = self.spawn(name)
            wait_serving(child, self.start_timeout_s - (time.monotonic() - t0))
            print(f"  {name:<11} SERVING  (pid {child.process.pid})", flush=True)
        self.print_table(time.monotonic() - t0)

    def print_table(self, elapsed_s: float) -> None:
        print(f"\nadavlg up: {len(self.children)} service(s) SERVING in {elapsed_s:.1f} s\n")
        print(f"  {'service':<11} {'pid':>7}  {'endpoints':<52} log")
        for c in self.children:
            print(f"  {c.name:<11} {c.process.pid:>7}  {_endpoints(c.name, c.grpc_port):<52} "
                  f"{c.log_path}")
        print("\nCtrl-C or SIGTERM stops everything.", flush=True)

    def stop(self, grace_s: float = 10.0) -> None:
        """SIGTERM children in reverse start order, SIGKILL whatever outlives the grace."""
        self._stopping = True
        for c in reversed(self.children):
            if c.process.poll() is None:
                c.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for c in reversed(self.children):
            try:
                c.process.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                os.killpg(c.process.pid, signal.SIGKILL)
                c.process.wait()
            c.log_file.close()

    def monitor(self) -> int:
        """Block until a signal (exit 0) or a child's death (exit 1)."""
        received: list[int] = []

        def on_signal(signum: int, _frame: object) -> None:
            received.append(signum)

        signal.signal(signal.SIGTERM, on_signal)
        signal.signal(signal.SIGINT, on_signal)
        while not received:
            for c in self.children:
                if c.process.poll() is not None:
                    print(f"adavlg up: {c.name} exited with code {c.process.returncode}; "
                          f"stopping the stack (log: {c.log_path})", file=sys.stderr, flush=True)
                    self.stop()
                    return 1
            time.sleep(0.2)
        print(f"adavlg up: {signal.Signals(received[0]).name}, stopping", flush=True)
        self.stop()
        return 0


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def up(only: list[str] | None = None, start_timeout_s: float = 60.0) -> int:
    settings = RuntimeSettings.from_env()
    launcher = Launcher(list(only or SERVICE_NAMES), settings.log_dir, start_timeout_s)
    # A SIGTERM during start-up must still tear down what already runs.
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        launcher.start()
    except (LaunchError, KeyboardInterrupt) as exc:
        print(f"adavlg up: {exc or 'interrupted'}", file=sys.stderr, flush=True)
        launcher.stop()
        return 1
    return launcher.monitor()
