#!/usr/bin/env bash
# Installs the Debian 12 packages leapscope builds with (only those missing). Needs root or sudo.
#   scripts/install-deps.sh          what the build and the tests need
#   scripts/install-deps.sh --fuzz   and clang with libFuzzer (scripts/fuzz.sh)
#   scripts/install-deps.sh --tsan   and what fetches TBB's source (scripts/tsan.sh)
#   scripts/install-deps.sh --vtk    and VTK 9 (the peer benchmark, scripts/peer-bench.sh)
set -euo pipefail
packages=(
  cmake g++ make pkg-config
  libglm-dev libtbb-dev libopenimageio-dev nlohmann-json3-dev libcli11-dev zlib1g-dev
  libgdcm-dev libnifti2-dev
  libgtest-dev fonts-dejavu-core
  libglfw3-dev libimgui-dev libgl-dev libgl1-mesa-dri xvfb xauth
  libavcodec-dev libavformat-dev libswscale-dev libavutil-dev
)
for option in "$@"; do
  case "$option" in
    --fuzz) packages+=(clang libclang-rt-14-dev llvm) ;;
    --tsan) packages+=(dpkg-dev xz-utils debian-archive-keyring) ;;
    --vtk) packages+=(libvtk9-dev) ;;
    *) echo "install-deps.sh: unknown option '$option' (--fuzz, --tsan or --vtk)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "installing: ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
