"""`python -m services.perception` starts the perception service."""

from services.perception.server import definition
from services.runtime.server import run_service

if __name__ == "__main__":
    run_service(definition)
