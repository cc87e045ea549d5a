"""`python -m services.gateway` starts the gateway: HTTP on 8080 and gRPC GraspService on 50050."""

from __future__ import annotations

import uvicorn

from services.gateway.app import create_app
from services.runtime.config import RuntimeSettings, bind_host, gateway_http_port
from services.runtime.logs import configure_logging


def main() -> None:
    settings = RuntimeSettings.from_env()
    configure_logging("gateway", settings.log_level, settings.log_format)
    uvicorn.run(create_app(), host=bind_host(), port=gateway_http_port(), log_config=None,
                access_log=False, timeout_graceful_shutdown=int(settings.grace_s))


if __name__ == "__main__":
    main()
