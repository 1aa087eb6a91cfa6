# syntax=docker/dockerfile:1
# Canopy server image. Build from the repository root:
#   docker build -f deploy/Dockerfile -t canopy-server .
#   docker run --rm -p 8080:8080 canopy-server                       # CPU (Mesa llvmpipe)
#   docker run --rm --gpus all -p 8080:8080 canopy-server --host 0.0.0.0 --gl device   # NVIDIA
# Stage "build": the same dependency list (deploy/install-deps.sh) and the same CMake preset
# (release) as ./canopy. Stage "runtime": only what canopy-server needs at run time
# (deploy/install-deps.sh --runtime), non-root, port 8080, HEALTHCHECK on /healthz.

FROM debian:bookworm AS build
WORKDIR /src/canopy
# The dependency list first, so the package layer is cached until the list changes.
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# Exactly ./canopy's build: the release preset (build/, RelWithDebInfo), then only the
# executables the image ships.
RUN cmake --preset release \
 && cmake --build --preset release --target canopy-server canopy-load

FROM debian:bookworm-slim AS runtime
COPY deploy/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
# NVIDIA container toolkit: with NVIDIA_DRIVER_CAPABILITIES including "graphics" it mounts the
# host driver's libEGL_nvidia.so.0; glvnd finds it through this vendor file (Mesa's 50_mesa.json
# stays as the fallback, so the same image runs on llvmpipe where there is no GPU).
RUN mkdir -p /usr/share/glvnd/egl_vendor.d \
 && printf '{\n  "file_format_version": "1.0.0",\n  "ICD": {"library_path": "libEGL_nvidia.so.0"}\n}\n' \
      > /usr/share/glvnd/egl_vendor.d/10_nvidia.json
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility \
    XDG_CACHE_HOME=/tmp/canopy-cache
# The repository's layout, so canopy-server finds client-web/ and protocol/ next to build/bin.
WORKDIR /opt/canopy
COPY --from=build /src/canopy/build/bin/canopy-server /src/canopy/build/bin/canopy-load build/bin/
COPY client-web/ client-web/
COPY protocol/canopy-protocol.mjs protocol/
COPY server/scenes/ server/scenes/
RUN groupadd --gid 10001 canopy \
 && useradd --uid 10001 --gid 10001 --no-create-home --home-dir /opt/canopy --shell /usr/sbin/nologin canopy
USER 10001:10001
EXPOSE 8080
# SIGTERM (docker stop, Kubernetes) closes every session with 1001 and exits 0.
STOPSIGNAL SIGTERM
# Healthy = /healthz answers: 200 (ready) or 503 (full: healthy, just not taking viewers).
# Nothing listens while the GL context and the scene are being built: 12 retries x 10 s cover
# that start (no --start-period: dockerfilelint 1.8 misparses it; compose.yaml sets one).
HEALTHCHECK --interval=10s --timeout=3s --retries=12 \
  CMD code=$(curl -sS -o /dev/null -w '%{http_code}' http://127.0.0.1:8080/healthz) && [ "$code" = 200 -o "$code" = 503 ]
ENTRYPOINT ["/opt/canopy/build/bin/canopy-server"]
CMD ["--host", "0.0.0.0", "--port", "8080"]
