"""`python -m services.scorer` starts the scorer service."""

from services.runtime.server import run_service
from services.scorer.server import definition

if __name__ == "__main__":
    run_service(definition)
