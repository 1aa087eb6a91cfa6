#!/usr/bin/env bash
# install-deps.sh: the one list of Debian (bookworm) packages Canopy needs to build, test and run.
# Installs, with apt, only the packages that are missing; safe to run again. Needs root (or sudo).
#
#   deploy/install-deps.sh            build + test + run (what ./canopy uses)
#   deploy/install-deps.sh --runtime  only what canopy-server needs at run time (Docker runtime stage)
#   deploy/install-deps.sh --list     print the package list and exit
set -euo pipefail

runtime=(
  libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libgbm1   # EGL + GL 4.5 through glvnd, llvmpipe
  libepoxy0 libopenimageio2.4 libwebsockets17 libturbojpeg0 ca-certificates
  curl                                                  # the Docker image's HEALTHCHECK
)
build=(
  build-essential cmake ninja-build pkg-config git
  libegl-dev libgl-dev libepoxy-dev libglm-dev
  # openimageio-tools: oiiotool/idiff for inspecting reference images and diffs
  libopenimageio-dev openimageio-tools libwebsockets-dev nlohmann-json3-dev libturbojpeg0-dev
  libtinygltf-dev libstb-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev                               # libFuzzer + sanitizer runtimes
)
tools=(
  chromium nginx-light curl python3 procps gnuplot-nox   # gnuplot: benchmark plots
  yamllint                                               # deploy-static: compose + k8s YAML
)
# Node.js may come from another source (NodeSource bundles npm and conflicts with Debian's npm):
# take Debian's only when the command is missing.
command -v node >/dev/null || tools+=(nodejs)
command -v npm >/dev/null || tools+=(npm)
# kubectl (kustomize built in) for deploy-static: Debian's kubernetes-client unless one is there.
command -v kubectl >/dev/null || tools+=(kubernetes-client)

case "${1:-}" in
  --runtime) want=("${runtime[@]}") ;;
  --list) printf '%s\n' "${runtime[@]}" "${build[@]}" "${tools[@]}"; exit 0 ;;
  ""|--all) want=("${runtime[@]}" "${build[@]}" "${tools[@]}") ;;
  -h|--help) sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) echo "install-deps.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
esac

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps.sh: missing packages (${missing[*]}) and not root" >&2; exit 1; }
  sudo=sudo
fi
echo "install-deps.sh: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
