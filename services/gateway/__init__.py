"""Gateway: FastAPI HTTP API and its gRPC twin (GraspService), orchestrating the backends."""
