#!/usr/bin/env bash
# Install Heliodon into ./.venv on a fresh Debian machine.
#   bash scripts/setup.sh        the package and its runtime needs
#   bash scripts/setup.sh test   also the test tools
# Off-screen VTK rendering needs Mesa's GL and EGL libraries (VTK falls back to an EGL
# window without a display): installed with apt when missing and we are root (CI,
# Docker); otherwise we say what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
for lib in libGL.so.1 libEGL.so.1 libEGL_mesa.so.0 libXrender.so.1; do
  ldconfig -p 2>/dev/null | grep -q "$lib" || need+=("$lib")
done
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends \
      libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri libxrender1 >/dev/null
  else
    echo "warning: missing ${need[*]}; pictures need Mesa (apt-get install libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri)" >&2
  fi
fi

python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
if [ "${1:-}" = test ]; then
  .venv/bin/python -m pip install -q -c constraints.txt -e ".[test]"
else
  .venv/bin/python -m pip install -q -c constraints.txt -e .
fi
