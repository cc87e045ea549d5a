"""`python -m sim_harness` (compose profile `sim`): connect to the gateway like a robot would.

Waits for readiness, then lists the hands the deployment serves. The scene generation, camera
rig and grasp execution of the harness land with the harness issue (3) and extend this entry.
"""

from __future__ import annotations

import sys

from adavlg.client import GraspClient
from services.runtime.config import gateway_http_url, service_addr


def main() -> int:
    with GraspClient(gateway_http_url(), service_addr("gateway")) as client:
        ready = client.wait_ready(timeout_s=120)
        if not ready.ready:
            print(f"harness: gateway not ready, down: {ready.down}", file=sys.stderr)
            return 1
        hands = client.list_hands()
        print(f"harness: gateway ready; hands: {', '.join(h['name'] for h in hands)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
