#!/usr/bin/env bash
# One-step, idempotent set-up of a Debian 12 machine for widebvh:
# system packages (Mesa 25 lavapipe from bookworm-backports), the Python
# virtual environment in .venv, and nothing else. Safe to run repeatedly:
# each step checks the state first and changes nothing when it already holds.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config python3-venv
  libvulkan-dev vulkan-tools vulkan-validationlayers
  glslang-tools spirv-tools spirv-headers
  libembree-dev nlohmann-json3-dev libcli11-dev libgtest-dev libssl-dev
  poppler-utils libegl1 libosmesa6
  chromium chromium-driver
)
# From bookworm-backports: Debian 12's own Mesa 22.3 lavapipe silently cuts
# long loops (see shared notes); Mesa 25 does not.
BACKPORTS_PACKAGES=(mesa-vulkan-drivers)
MIN_MESA_MAJOR=25
BACKPORTS_FILE=/etc/apt/sources.list.d/bookworm-backports.sources

log() { printf '[setup] %s\n' "$*"; }

need_root() {
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: installing system packages needs root. Run: sudo make setup" >&2
    exit 1
  fi
}

missing_packages() {
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || echo "$p"
  done
}

mesa_is_new_enough() {
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  [ -n "$v" ] && [ "${v%%.*}" -ge "$MIN_MESA_MAJOR" ]
}

backports_sources() {
  # The mirror already configured for the main suite, never a hard-coded host.
  local uris
  uris=$(awk '/^URIs:/ {u=$2} /^Suites:/ && / bookworm( |$)/ {print u; exit}' \
           /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
  if [ -z "$uris" ] && [ -f /etc/apt/sources.list ]; then
    uris=$(awk '$1=="deb" && $3=="bookworm" {print $2; exit}' /etc/apt/sources.list)
  fi
  if [ -z "$uris" ]; then
    echo "setup: cannot find the Debian mirror for bookworm in /etc/apt" >&2
    exit 1
  fi
  printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' "$uris"
}

setup_system() {
  local missing
  missing=$(missing_packages "${APT_PACKAGES[@]}" "${BACKPORTS_PACKAGES[@]}")
  if [ -z "$missing" ] && mesa_is_new_enough; then
    log "system packages: present (Mesa $(dpkg-query -W -f='${Version}' mesa-vulkan-drivers))"
    return
  fi
  need_root
  local wanted
  wanted=$(backports_sources)
  if [ "$(cat "$BACKPORTS_FILE" 2>/dev/null)" != "$wanted" ]; then
    log "adding bookworm-backports ($BACKPORTS_FILE)"
    printf '%s\n' "$wanted" > "$BACKPORTS_FILE"
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${APT_PACKAGES[@]}"
  apt-get install -y -q --no-install-recommends -t bookworm-backports "${BACKPORTS_PACKAGES[@]}"
  mesa_is_new_enough || { echo "setup: Mesa >= $MIN_MESA_MAJOR was not installed" >&2; exit 1; }
}

setup_python() {
  local stamp=.venv/.requirements.sha256 want
  want=$(sha256sum requirements.lock | cut -d' ' -f1)
  if [ -x .venv/bin/python ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ]; then
    log "python venv: up to date"
    return
  fi
  log "python venv: installing requirements.lock into .venv"
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.lock
  echo "$want" > "$stamp"
}

# The one package the core's build needs (the Slang compiler inside slangpy's wheel, pinned in
# requirements.lock), alone and without its dependencies, so that make test can compile the
# core while setup_python installs the rest.
setup_slang() {
  local pin
  pin=$(grep -i '^slangpy==' requirements.lock)
  if [ -x .venv/bin/python ] && [ "$(.venv/bin/python -m pip show slangpy 2>/dev/null | awk '/^Version:/ {print $2}')" = "${pin#*==}" ]; then
    log "slang compiler: present ($pin)"
    return
  fi
  log "slang compiler: installing $pin into .venv"
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps "$pin"
}

case "${1:-all}" in
  system) setup_system ;;
  slang) setup_slang ;;
  python) setup_python ;;
  all) setup_system; setup_python ;;
  *) echo "usage: tools/setup.sh [system|slang|python|all]" >&2; exit 2 ;;
esac
