# syntax=docker/dockerfile:1
# The load balancer of deploy/compose.yaml: Debian's nginx-light (the nginx the loopback test
# runs) with deploy/nginx/canopy.conf rendered by render.sh at start from CANOPY_LISTEN and
# CANOPY_BACKENDS. Build context: deploy/nginx/.
FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends nginx-light curl \
 && rm -rf /var/lib/apt/lists/* /etc/nginx/sites-enabled/default \
 && ln -sf /dev/stdout /var/log/nginx/access.log \
 && ln -sf /dev/stderr /var/log/nginx/error.log
COPY canopy.conf render.sh /etc/canopy-lb/
ENV CANOPY_LISTEN=80 \
    CANOPY_BACKENDS=canopy:8080
EXPOSE 80
STOPSIGNAL SIGQUIT
HEALTHCHECK --interval=10s --timeout=3s CMD ["curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1/lb-healthz"]
CMD ["sh", "-c", "/etc/canopy-lb/render.sh > /etc/nginx/conf.d/canopy.conf && exec nginx -g 'daemon off;'"]
