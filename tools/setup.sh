#!/usr/bin/env bash
# Installs the Debian packages cgarods needs. Idempotent: packages already installed are
# skipped, and apt-get (update + install) runs only if something is missing.
#
# Usage: tools/setup.sh
set -euo pipefail

packages=(
    build-essential cmake ninja-build pkg-config python3
    libbullet-dev libeigen3-dev libfcl-dev
    libopencv-dev libegl-dev libgles-dev libgl-dev libegl1-mesa-dev libgl1-mesa-dri libegl-mesa0
    libtbb-dev libgtest-dev libgmock-dev libbenchmark-dev
    nlohmann-json3-dev libcli11-dev libtinyobjloader-dev tetgen
    universal-ctags
)

missing=()
for pkg in "${packages[@]}"; do
    status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
    if [[ "$status" != "install ok installed" ]]; then
        missing+=("$pkg")
    fi
done

if ((${#missing[@]} == 0)); then
    echo "setup.sh: all ${#packages[@]} packages already installed"
    exit 0
fi

echo "setup.sh: installing ${missing[*]}"
sudo=()
if [[ $(id -u) -ne 0 ]]; then
    if ! command -v sudo >/dev/null; then
        echo "setup.sh: not root and no sudo; install as root: ${missing[*]}" >&2
        exit 1
    fi
    sudo=(sudo)
fi
# env: sudo would drop an exported DEBIAN_FRONTEND.
"${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update
"${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y --no-install-recommends "${missing[@]}"
