# One image, one container per service, same commands as `adavlg up`.
# `docker compose up` starts the stack; `docker compose --profile sim up` adds the harness.
x-service: &service
  image: adavlg:dev
  build: .
  restart: unless-stopped
  stop_grace_period: 15s
  environment: &env
    ADAVLG_BIND_HOST: 0.0.0.0
    ADAVLG_LOG_LEVEL: INFO
    ADAVLG_PERCEPTION_ADDR: perception:50051
    ADAVLG_REASONER_ADDR: reasoner:50052
    ADAVLG_MAPPER_ADDR: mapper:50053
    ADAVLG_SCORER_ADDR: scorer:50054
    ADAVLG_TRACKER_ADDR: tracker:50055
    ADAVLG_GATEWAY_ADDR: gateway:50050
    ADAVLG_GATEWAY_URL: http://gateway:8080

x-health: &health
  interval: 10s
  timeout: 3s
  retries: 5
  start_period: 60s

services:
  perception:
    <<: *service
    command: ["python", "-m", "services.perception"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.runtime.probe", "127.0.0.1:50051"]

  reasoner:
    <<: *service
    command: ["python", "-m", "services.reasoner"]
    volumes:
      - knowledge:/var/lib/adavlg
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.runtime.probe", "127.0.0.1:50052"]

  mapper:
    <<: *service
    command: ["python", "-m", "services.mapper"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.runtime.probe", "127.0.0.1:50053"]

  scorer:
    <<: *service
    command: ["python", "-m", "services.scorer"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.runtime.probe", "127.0.0.1:50054"]

  tracker:
    <<: *service
    command: ["python", "-m", "services.tracker"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.runtime.probe", "127.0.0.1:50055"]

  gateway:
    <<: *service
    command: ["python", "-m", "services.gateway"]
    volumes:
      - plan-history:/var/lib/adavlg
    ports:
      - "8080:8080"
      - "50050:50050"
    depends_on:
      perception: {condition: service_healthy}
      reasoner: {condition: service_healthy}
      mapper: {condition: service_healthy}
      scorer: {condition: service_healthy}
      tracker: {condition: service_healthy}
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "services.runtime.probe", "127.0.0.1:50050"]

  harness:
    <<: *service
    profiles: [sim]
    restart: "no"
    command: ["python", "-m", "sim_harness"]
    depends_on:
      gateway: {condition: service_healthy}

volumes:
  # The gateway's kept plans (GET /v1/grasps/{id} and its viewer) outlive a container.
  plan-history:
  # Knowledge added to the reasoner (POST /v1/knowledge) outlives a container.
  knowledge:
