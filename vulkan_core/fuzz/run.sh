#!/usr/bin/env bash
# `make fuzz`: builds the libFuzzer targets with clang (installing clang and
# its fuzzer runtime through apt when missing) and runs each for
# FUZZ_SECONDS (default 60) from the seed corpus in fuzz/corpus/<target>.
# New inputs go to BUILD/corpus/<target>, crashes to BUILD/artifacts/; a crash
# fails the run. Not part of `make test`: a finding becomes a regression input
# in vulkan_core/tests/data/ that the normal tests load.
set -euo pipefail
cd "$(dirname "$0")"
BUILD=${FUZZ_BUILD_DIR:-../../build-fuzz}
SECONDS_EACH=${FUZZ_SECONDS:-60}
CLANG_VERSION=14  # Debian 12's clang
CXX=clang++-$CLANG_VERSION

# libclang_rt.fuzzer (-fsanitize=fuzzer) comes with libclang-rt-N-dev.
fuzzer_runtime() { ls /usr/lib/llvm-$CLANG_VERSION/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a 2>/dev/null; }
if ! command -v "$CXX" >/dev/null || [ -z "$(fuzzer_runtime)" ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "fuzz: needs $CXX and libclang-rt-$CLANG_VERSION-dev; installing them needs root: sudo make fuzz" >&2
    exit 1
  fi
  echo "[fuzz] installing clang-$CLANG_VERSION libclang-rt-$CLANG_VERSION-dev"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    "clang-$CLANG_VERSION" "libclang-rt-$CLANG_VERSION-dev"
fi

cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$CXX" >/dev/null
cmake --build "$BUILD" -j "${JOBS:-$(nproc)}"
mkdir -p "$BUILD/artifacts"
for target in ply_fuzz views_fuzz; do
  seeds=corpus/${target%_fuzz}
  mkdir -p "$BUILD/corpus/$target"
  echo "[fuzz] $target for ${SECONDS_EACH} s (seeds: fuzz/$seeds)"
  "$BUILD/$target" -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix="$BUILD/artifacts/$target-" "$BUILD/corpus/$target" "$seeds"
done
