"""`python -m services.reasoner` starts the reasoner service."""

from services.reasoner.server import definition
from services.runtime.server import run_service

if __name__ == "__main__":
    run_service(definition)
