"""Launcher and readiness behaviour when processes die."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import httpx

from services.runtime.config import BACKEND_NAMES
from tests.conftest import Stack
from tests.helpers import ROOT, listening, port_of, spawn, stack_env, wait_until


def test_readyz_names_a_killed_backend(tmp_path) -> None:
    env = stack_env(tmp_path)
    procs = {n: spawn(["-m", f"services.{n}"], env, tmp_path / f"{n}.log")
             for n in ("reasoner", "scorer", "gateway")}
    url = env["ADAVLG_GATEWAY_URL"]
    try:
        def down_set() -> set[str] | None:
            try:
                body = httpx.get(f"{url}/readyz", timeout=2).json()
            except httpx.HTTPError:
                return None
            return set(body.get("down", []))

        not_started = set(BACKEND_NAMES) - {"reasoner", "scorer"}
        assert wait_until(lambda: down_set() == not_started, 60)
        procs["scorer"].send_signal(signal.SIGKILL)
        assert wait_until(lambda: down_set() == not_started | {"scorer"}, 10)
        resp = httpx.get(f"{url}/readyz", timeout=2)
        assert resp.status_code == 503 and "scorer" in resp.json()["detail"]
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs.values():
            p.wait(timeout=20)


def test_launcher_stops_everything_when_a_child_dies(tmp_path) -> None:
    env = stack_env(tmp_path)
    proc = spawn(["-m", "services.cli", "up", "--only", "reasoner,tracker"], env,
                 tmp_path / "launcher.log")
    ports = [port_of(env, "reasoner"), port_of(env, "tracker")]
    assert wait_until(lambda: all(listening(p) for p in ports), 60)
    assert wait_until(lambda: "SERVING in" in (tmp_path / "launcher.log").read_text(), 30)
    tracker_pid = int(next(line.split()[1] for line in
                           (tmp_path / "launcher.log").read_text().splitlines()
                           if line.strip().startswith("tracker") and "grpc" in line))
    os.kill(tracker_pid, signal.SIGKILL)
    assert proc.wait(timeout=20) != 0
    assert wait_until(lambda: not any(listening(p) for p in ports), 15)


def test_sigterm_leaves_no_process_or_port(tmp_path) -> None:
    env = stack_env(tmp_path)
    proc = spawn(["-m", "services.cli", "up", "--only", "reasoner,scorer"], env,
                 tmp_path / "launcher.log")
    assert wait_until(lambda: "SERVING in" in (tmp_path / "launcher.log").read_text(), 60)
    pids = [int(line.split()[1]) for line in (tmp_path / "launcher.log").read_text().splitlines()
            if line.strip().startswith(("reasoner ", "scorer ")) and "grpc" in line]
    assert len(pids) == 2
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=15) == 0

    def gone(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        return False

    assert wait_until(lambda: all(gone(p) for p in pids), 15)
    assert not any(listening(port_of(env, n)) for n in ("reasoner", "scorer"))


def test_a_second_stack_on_the_same_ports_refuses_to_start(stack: Stack, tmp_path) -> None:
    # It used to print "mapper SERVING" (the health check reached the running stack's mapper)
    # and then die; and gRPC's SO_REUSEPORT let a service bind beside the running one, the
    # kernel splitting calls between the two.
    second = subprocess.run(
        [sys.executable, "-m", "services.cli", "up", "--only", "mapper", "--timeout", "60"],
        env={**stack.env, "ADAVLG_LOG_DIR": str(tmp_path)}, cwd=ROOT, capture_output=True,
        text=True, timeout=120)
    assert second.returncode == 1
    mapper_port = port_of(stack.env, "mapper")
    assert f"port(s) already in use: mapper gRPC {mapper_port}" in second.stderr
    assert "SERVING" not in second.stdout


def test_a_service_never_binds_a_port_already_taken(stack: Stack, tmp_path) -> None:
    mapper = subprocess.run([sys.executable, "-m", "services.mapper"],
                            env={**stack.env, "ADAVLG_MAPPER_METRICS_PORT": "0"}, cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    assert mapper.returncode != 0
    assert f"cannot bind 127.0.0.1:{port_of(stack.env, 'mapper')}" in mapper.stderr + mapper.stdout
