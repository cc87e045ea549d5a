"""`python -m sim_harness` (compose profile `sim`): connect to the gateway like a robot would.

Waits for readiness, then lists the hands the deployment serves. The scene generation, camera
rig and grasp execution of the harness land with the harness issue (3) and extend this entry.
"""

from __future__ import annotations

import sys

from adavlg.client import AdavlgError, GraspClient
from services.runtime.config import gateway_http_url, service_addr

READY_TIMEOUT_S = 120.0


def main(ready_timeout_s: float = READY_TIMEOUT_S) -> int:
    with GraspClient(gateway_http_url(), service_addr("gateway")) as client:
        ready = client.wait_ready(timeout_s=ready_timeout_s)
        if not ready.ready:
            why = ready.error or f"backends not serving: {', '.join(ready.down)}"
            print(f"harness: gateway {client.http_url} not ready after {ready_timeout_s:g} s: "
                  f"{why}", file=sys.stderr)
            return 1
        try:
            hands = client.list_hands()
        except AdavlgError as exc:
            print(f"harness: listing hands failed: {exc}", file=sys.stderr)
            return 1
        print(f"harness: gateway ready; hands: {', '.join(h['name'] for h in hands)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
