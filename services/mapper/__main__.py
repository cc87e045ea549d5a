"""`python -m services.mapper` starts the mapper service."""

from services.mapper.server import definition
from services.runtime.server import run_service

if __name__ == "__main__":
    run_service(definition)
