#!/usr/bin/env bash
# Installs a build tree into a fresh prefix, builds tests/package against it with find_package
# and runs the program: the CMake package works from a clean install.
#   tests/package/check.sh BUILD_DIR WORK_DIR [PYTHON PYTHON_INSTALL_DIR]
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

# The Python package, when the build has one (PYTHON and its folder under the prefix given):
# installed under the prefix, and what imports from there is that copy.
if [[ $# -ge 4 ]]; then
  python="$3" site="$work/prefix/$4"
  [[ -e "$site/ishot/__init__.py" ]] || { echo "check.sh: the install lacks $4/ishot" >&2; exit 1; }
  got="$(cd "$work" && PYTHONPATH="$site" "$python" -c \
         'import ishot; print(ishot.__version__, ishot.__file__)')"
  echo "$got"
  [[ "$got" == "$version $site/ishot/__init__.py" ]] ||
    { echo "check.sh: expected ishot $version imported from $site" >&2; exit 1; }
fi
