#!/usr/bin/env bash
# Installs a build tree into a fresh prefix, builds tests/package against it with find_package
# and runs the program: the CMake package works from a clean install.
#   tests/package/check.sh BUILD_DIR WORK_DIR
set -euo pipefail
build="$1" work="$2"
here="$(cd "$(dirname "$0")" && pwd)"
rm -rf "$work"
mkdir -p "$work"

# Runs one step with its output into a log, shown when the step fails.
step() {
  local log="$work/$1.log"
  shift
  "$@" > "$log" 2>&1 || { cat "$log" >&2; echo "check.sh: '$*' failed" >&2; exit 1; }
}
step install cmake --install "$build" --prefix "$work/prefix"
step configure cmake -S "$here" -B "$work/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo
step build cmake --build "$work/consumer"

version="$(sed -n 's/^project(ishot VERSION \([0-9.]*\).*/\1/p' "$here/../../CMakeLists.txt")"
expected="ishot $version: 16 lasers, 3 voxels"
out="$("$work/consumer/ishot_consumer")"
echo "$out"
[[ "$out" == "$expected" ]] || { echo "check.sh: expected '$expected'" >&2; exit 1; }
for f in include/ishot/version.hpp include/ishot/localizer/localize/localizer.hpp \
         lib/cmake/ishot/ishotConfig.cmake bin/ishot; do
  [[ -e "$work/prefix/$f" ]] || { echo "check.sh: the install lacks $f" >&2; exit 1; }
done
