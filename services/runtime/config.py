"""Environment configuration with typed defaults; addresses of every service in one place."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

# Dependency order: the gateway needs every backend; backends need nothing at start-up.
SERVICE_NAMES: tuple[str, ...] = ("perception", "reasoner", "mapper", "scorer", "tracker",
                                  "gateway")
BACKEND_NAMES: tuple[str, ...] = SERVICE_NAMES[:-1]

DEFAULT_GRPC_PORTS: dict[str, int] = {
    "gateway": 50050, "perception": 50051, "reasoner": 50052, "mapper": 50053, "scorer": 50054,
    "tracker": 50055,
}
DEFAULT_GATEWAY_HTTP_PORT = 8080
# Prometheus scrape port of each gRPC service (the gateway serves /metrics on its HTTP port).
DEFAULT_METRICS_PORTS: dict[str, int] = {
    "perception": 9091, "reasoner": 9092, "mapper": 9093, "scorer": 9094, "tracker": 9095,
}
# Fully qualified gRPC service name each process serves (also its health-check name).
GRPC_SERVICE_NAMES: dict[str, str] = {
    "gateway": "adavlg.v1.GraspService", "perception": "adavlg.v1.PerceptionService",
    "reasoner": "adavlg.v1.ReasonerService", "mapper": "adavlg.v1.MapperService",
    "scorer": "adavlg.v1.ScorerService", "tracker": "adavlg.v1.TrackerService",
}
MAX_MESSAGE_BYTES = 64 * 1024 * 1024


class ConfigError(ValueError):
    """An environment variable holds a value of the wrong type."""


def env_str(name: str, default: str) -> str:
    return os.environ.get(name, default)


def env_int(name: str, default: int) -> int:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return int(raw)
    except ValueError as exc:
        raise ConfigError(f"{name}={raw!r} is not an integer") from exc


def env_float(name: str, default: float) -> float:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return float(raw)
    except ValueError as exc:
        raise ConfigError(f"{name}={raw!r} is not a number") from exc


def env_bool(name: str, default: bool) -> bool:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    low = raw.strip().lower()
    if low in {"1", "true", "yes", "on"}:
        return True
    if low in {"0", "false", "no", "off"}:
        return False
    raise ConfigError(f"{name}={raw!r} is not a boolean (1/0, true/false)")


def bind_host() -> str:
    """Interface servers listen on: loopback unless ADAVLG_BIND_HOST says otherwise."""
    return env_str("ADAVLG_BIND_HOST", "127.0.0.1")


def service_addr(name: str) -> str:
    """Address clients dial for a service: ADAVLG_<NAME>_ADDR or loopback + default port."""
    return env_str(f"ADAVLG_{name.upper()}_ADDR", f"127.0.0.1:{DEFAULT_GRPC_PORTS[name]}")


def listen_port(name: str) -> int:
    """gRPC port a service listens on: ADAVLG_<NAME>_PORT or the port of its address."""
    default = int(service_addr(name).rsplit(":", 1)[1])
    return env_int(f"ADAVLG_{name.upper()}_PORT", default)


def metrics_port(name: str) -> int:
    return env_int(f"ADAVLG_{name.upper()}_METRICS_PORT", DEFAULT_METRICS_PORTS[name])


def gateway_http_port() -> int:
    return env_int("ADAVLG_GATEWAY_HTTP_PORT", DEFAULT_GATEWAY_HTTP_PORT)


def gateway_http_url() -> str:
    return env_str("ADAVLG_GATEWAY_URL", f"http://127.0.0.1:{gateway_http_port()}")


@dataclass(frozen=True)
class RuntimeSettings:
    """Settings common to every service process."""

    log_level: str
    log_format: str  # "json" (default) or "console"
    grace_s: float
    log_dir: Path

    @classmethod
    def from_env(cls) -> RuntimeSettings:
        return cls(
            log_level=env_str("ADAVLG_LOG_LEVEL", "INFO").upper(),
            log_format=env_str("ADAVLG_LOG_FORMAT", "json"),
            grace_s=env_float("ADAVLG_SHUTDOWN_GRACE_S", 5.0),
            log_dir=Path(env_str("ADAVLG_LOG_DIR", ".adavlg/logs")),
        )
