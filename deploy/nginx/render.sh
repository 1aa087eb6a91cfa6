#!/bin/sh
# render.sh: deploy/nginx/canopy.conf (template) -> a ready nginx server config.
#
#   render.sh LISTEN BACKEND [BACKEND...] > canopy.conf     e.g. render.sh 80 canopy:8080
#   CANOPY_LISTEN=80 CANOPY_BACKENDS="canopy:8080" render.sh > ...   (same, from the environment)
#
# Each BACKEND is HOST:PORT. A host name that resolves to several addresses (a compose service
# with replicas, a headless Kubernetes Service) becomes one upstream server per address when
# nginx starts. POSIX sh + awk only: it also runs inside the nginx image (/docker-entrypoint.d).
# Options: CANOPY_TEMPLATE (default: canopy.conf beside this script),
#          CANOPY_MAX_FAILS (1), CANOPY_FAIL_TIMEOUT (10s).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
template=${CANOPY_TEMPLATE:-$here/canopy.conf}
if [ $# -gt 0 ]; then
  listen=$1; shift
  backends=$*
else
  listen=${CANOPY_LISTEN:-}
  backends=${CANOPY_BACKENDS:-}
fi
[ -n "$listen" ] || { echo "render.sh: no listen address (argument 1 or CANOPY_LISTEN)" >&2; exit 2; }
[ -n "$backends" ] || { echo "render.sh: no backends (arguments or CANOPY_BACKENDS)" >&2; exit 2; }
[ -r "$template" ] || { echo "render.sh: cannot read template $template" >&2; exit 2; }

case "$listen" in
  *[!0-9A-Za-z.:\[\]_-]*) echo "render.sh: bad listen address '$listen'" >&2; exit 2 ;;
esac
for b in $backends; do
  case "$b" in
    *:[0-9]*) ;;
    *) echo "render.sh: backend '$b' is not HOST:PORT" >&2; exit 2 ;;
  esac
done
params="max_fails=${CANOPY_MAX_FAILS:-1} fail_timeout=${CANOPY_FAIL_TIMEOUT:-10s}"
awk -v listen="$listen" -v servers="$backends" -v params="$params" '
  $1 == "@UPSTREAM_SERVERS@" {
    n = split(servers, s, " ")
    for (i = 1; i <= n; i++) printf "    server %s %s;\n", s[i], params
    next
  }
  /^[ \t]*#/ { print; next }
  { gsub(/@LISTEN@/, listen); print }
' "$template"
