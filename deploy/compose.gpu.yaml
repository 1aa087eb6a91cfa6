# GPU variant: one NVIDIA GPU per canopy-server replica, EGL device platform.
#   docker compose -f deploy/compose.yaml -f deploy/compose.gpu.yaml up --build -d
# Needs the NVIDIA Container Toolkit on the host. The image already sets
# NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility and ships the glvnd EGL vendor file.
services:
  canopy:
    command:
      - --host
      - 0.0.0.0
      - --port
      - "8080"
      - --gl
      - device
      - --max-sessions
      - ${CANOPY_MAX_SESSIONS:-32}
      - --target-fps
      - ${CANOPY_TARGET_FPS:-30}
    deploy:
      replicas: ${CANOPY_REPLICAS:-1}
      resources:
        limits:
          cpus: "${CANOPY_CPUS:-4}"
          memory: 4g
        reservations:
          devices:
            - driver: nvidia
              count: ${CANOPY_GPUS_PER_REPLICA:-1}
              capabilities: [gpu]
