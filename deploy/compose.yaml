# Canopy with Docker Compose: N canopy-server replicas behind nginx (deploy/nginx/canopy.conf).
#
#   docker compose -f deploy/compose.yaml up --build -d                 # CPU (llvmpipe), 2 replicas
#   CANOPY_REPLICAS=4 docker compose -f deploy/compose.yaml up -d
#   docker compose -f deploy/compose.yaml -f deploy/compose.gpu.yaml up -d   # NVIDIA GPUs
#   open http://localhost:8080/   (CANOPY_HTTP_PORT changes the published port)
#
# nginx resolves the service name "canopy" to every replica when it starts: after changing the
# replica count, restart the lb service (docker compose ... restart lb).
name: canopy

x-canopy-server: &canopy-server
  image: ${CANOPY_IMAGE:-canopy-server:latest}
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  command:
    - --host
    - 0.0.0.0
    - --port
    - "8080"
    - --max-sessions
    - ${CANOPY_MAX_SESSIONS:-2}
    - --target-fps
    - ${CANOPY_TARGET_FPS:-15}
  environment:
    CANOPY_TOKEN: ${CANOPY_TOKEN:-}
  expose:
    - "8080"
  # SIGTERM closes every session with 1001 (viewers reconnect through nginx to another
  # replica) and exits within about 3 s.
  stop_signal: SIGTERM
  stop_grace_period: 15s
  restart: unless-stopped
  healthcheck:
    # Healthy = /healthz answers: 200 (ready) or 503 (full). Nothing listens while starting.
    test:
      - CMD-SHELL
      - >-
        code=$$(curl -sS -o /dev/null -w '%{http_code}' http://127.0.0.1:8080/healthz)
        && [ "$$code" = 200 -o "$$code" = 503 ]
    interval: 10s
    timeout: 3s
    retries: 3
    start_period: 120s

services:
  canopy:
    <<: *canopy-server
    deploy:
      replicas: ${CANOPY_REPLICAS:-2}
      resources:
        limits:
          cpus: "${CANOPY_CPUS:-2}"
          memory: 2g

  lb:
    build:
      context: nginx
      dockerfile: Dockerfile
    image: ${CANOPY_LB_IMAGE:-canopy-lb:latest}
    environment:
      CANOPY_LISTEN: "80"
      CANOPY_BACKENDS: canopy:8080
    ports:
      - "${CANOPY_HTTP_PORT:-8080}:80"
    depends_on:
      canopy:
        condition: service_healthy
    restart: unless-stopped
    healthcheck:
      test: [CMD, curl, -fsS, -o, /dev/null, "http://127.0.0.1/lb-healthz"]
      interval: 10s
      timeout: 3s
      retries: 3
