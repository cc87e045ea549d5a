# One image for every adavlg service; docker-compose.yml picks the command per container.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    ADAVLG_BIND_HOST=0.0.0.0 ADAVLG_LOG_DIR=/var/log/adavlg \
    ADAVLG_GATEWAY_HISTORY=/var/lib/adavlg/plans.sqlite3 \
    ADAVLG_REASONER_STORE=/var/lib/adavlg/knowledge.sqlite3
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app

# Dependencies first so code edits do not bust the layer. torch pinned to the CPU wheel index.
COPY clients/python/pyproject.toml clients/python/pyproject.toml
COPY pyproject.toml ./
RUN pip install --index-url https://download.pytorch.org/whl/cpu "torch==2.13.0"
COPY . .
# The service user owns where logs and the gateway's plan history go (a named volume mounted
# there starts with this ownership).
RUN pip install -e clients/python -e . && useradd --system adavlg \
    && mkdir -p /var/log/adavlg /var/lib/adavlg && chown adavlg /var/log/adavlg /var/lib/adavlg
USER adavlg

EXPOSE 8080 50050 50051 50052 50053 50054 50055
CMD ["adavlg", "up"]
