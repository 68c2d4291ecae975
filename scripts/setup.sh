#!/usr/bin/env bash
# Installs every Debian package lsf builds against (DESIGN.md section 2).
# Idempotent: skips apt entirely when everything is already present.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git clang-format
  clang libclang-rt-14-dev  # the fuzz harnesses (scripts/fuzz.sh): libFuzzer, ASan, UBSan
  libeigen3-dev
  libopenimageio-dev openimageio-tools libopenexr-dev
  libtinygltf-dev libdraco-dev libtinyobjloader-dev
  libceres-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libspdlog-dev libfmt-dev
  libembree-dev
  libtbb-dev
  libcli11-dev nlohmann-json3-dev
  fonts-dejavu-core
  assimp-testmodels  # lsf bench generalization: a mesh from outside the generator
  libopenmpi-dev openmpi-bin  # LSF_MPI: sharded datasets, data-parallel training (mpirun)
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
