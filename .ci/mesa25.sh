#!/usr/bin/env bash
# The ray-query tests on Mesa 25's lavapipe, which has VK_KHR_ray_query (Debian 12's Mesa 22.3
# does not). Fetches mesa-vulkan-drivers and libdrm from bookworm-backports with a private apt
# state (no system package is touched), unpacks them into a folder, points the Vulkan loader
# at that folder's lavapipe and runs ONLY the ray-query tests, with OMMSCOPE_REQUIRE_RAY_QUERY=1
# so that a missing ray query fails instead of skipping.
#
#   bash .ci/mesa25.sh                    # fetch (once) and run `cargo test ... gpu_ray_query::`
#   bash .ci/mesa25.sh -- CMD ARGS...     # fetch (once) and run CMD under Mesa 25 instead,
#                                         # e.g. ./target/release/ommscope bench builtin --traversal both
#
# MESA25_DIR (default target/mesa25) holds the download; a second run reuses it.
set -euo pipefail
cd "$(dirname "$0")/.."

M=$(realpath -m "${MESA25_DIR:-${CARGO_TARGET_DIR:-target}/mesa25}")
MESA_VERSION=25.0.7-2~bpo12+1
ICD="$M/lvp_icd.json"
LIB="$M/root/usr/lib/x86_64-linux-gnu"

if [ ! -e "$LIB/libvulkan_lvp.so" ]; then
  mkdir -p "$M/apt/lists/partial" "$M/apt/cache/archives/partial" "$M/debs" "$M/root"
  echo "deb http://deb.debian.org/debian bookworm-backports main" >"$M/apt/sources.list"
  APTOPT=(-o "Dir::Etc::SourceList=$M/apt/sources.list" -o "Dir::Etc::SourceParts=/dev/null"
    -o "Dir::State::Lists=$M/apt/lists" -o "Dir::Cache=$M/apt/cache"
    -o "APT::Sandbox::User=root")
  apt-get "${APTOPT[@]}" update
  # libvulkan1 and LLVM 15 come from the system (mesa-vulkan-drivers 25 in bookworm-backports
  # links the system's libllvm15); libdrm must be the newer one.
  # The version seen to work first; whatever backports has now if the mirror dropped it.
  (cd "$M/debs" && { apt-get "${APTOPT[@]}" download "mesa-vulkan-drivers=$MESA_VERSION" \
    || apt-get "${APTOPT[@]}" download mesa-vulkan-drivers/bookworm-backports; } \
    && apt-get "${APTOPT[@]}" download libdrm2/bookworm-backports libdrm-amdgpu1/bookworm-backports)
  for d in "$M"/debs/*.deb; do dpkg -x "$d" "$M/root"; done
fi
cat >"$ICD" <<JSON
{ "file_format_version": "1.0.0",
  "ICD": { "library_path": "$LIB/libvulkan_lvp.so", "api_version": "1.4.305" } }
JSON

export VK_ICD_FILENAMES="$ICD"
export LD_LIBRARY_PATH="$LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export WGPU_BACKEND=vulkan
export OMMSCOPE_REQUIRE_RAY_QUERY=1
if [ "${1:-}" = "--" ]; then
  shift
  exec "$@"
fi
# The test binary `cargo test --locked` built already: no second build.
cargo test --locked --test integration -- --nocapture gpu_ray_query:: app_views::rq_
