"""`python -m services.tracker` starts the tracker service."""

from services.runtime.server import run_service
from services.tracker.server import definition

if __name__ == "__main__":
    run_service(definition)
