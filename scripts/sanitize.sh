#!/usr/bin/env bash
# Build the wcmps core with AddressSanitizer + UndefinedBehaviorSanitizer and run the
# unit tests under it.
#
# Usage:  scripts/sanitize.sh [pytest arguments]      (default: the whole `tests` suite)
#         scripts/sanitize.sh tests/test_neighbors.py tests/test_io.py -x
#
# What it does
#   1. creates a separate virtual environment ($WCMPS_SAN_VENV, default
#      /tmp/wcmps-sanitize-venv) that sees the system site-packages (numpy, h5py, pytest,
#      ...), so the normal installation of wcmps is left alone;
#   2. builds and installs wcmps into it with the CMake option WCMPS_SANITIZE=ON
#      (-fsanitize=address,undefined -fno-omit-frame-pointer -O1 -g, see CMakeLists.txt)
#      in its own build folder (build/sanitize-<tag>), so it never mixes with the
#      release build;
#   3. runs pytest with that interpreter, with libasan preloaded (the Python executable
#      is not instrumented, so the ASan runtime must be the first library loaded):
#        LD_PRELOAD=$(c++ -print-file-name=libasan.so):$(c++ -print-file-name=libstdc++.so)
#          (libstdc++ too, or ASan aborts when another C++ extension throws)
#        ASAN_OPTIONS=detect_leaks=0:...   CPython and numpy keep "leaked" allocations
#                                          alive until exit: LeakSanitizer only reports
#                                          noise there (the memory-growth test in
#                                          tests/test_reliability.py covers leaks)
#        UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
#      `python -P -m pytest` keeps the source tree (which has no compiled core) off
#      sys.path, so the sanitized installed package is the one tested;
#   4. fails if pytest fails or if the log holds any sanitizer report
#      ("ERROR: AddressSanitizer", "runtime error:").
#
# Environment: WCMPS_SAN_VENV (venv path), WCMPS_SAN_JOBS (build jobs, default 2),
# WCMPS_SAN_LOG (log file, default build/sanitize.log), WCMPS_SAN_SKIP_BUILD=1 (reuse
# the last build).  Runtime on 2 cores: ~2-3 min build, the suite ~3-5x slower than a
# release build.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
venv="${WCMPS_SAN_VENV:-/tmp/wcmps-sanitize-venv}"
jobs="${WCMPS_SAN_JOBS:-2}"
log="${WCMPS_SAN_LOG:-$here/build/sanitize.log}"
mkdir -p "$(dirname "$log")"

cxx="${CXX:-c++}"
libasan="$("$cxx" -print-file-name=libasan.so)"
# libstdc++ preloaded too: the Python executable does not link it, and without it ASan
# cannot intercept __cxa_throw ("CHECK failed: ... real___cxa_throw") when another C++
# extension (matplotlib's ft2font) throws
libstdcxx="$("$cxx" -print-file-name=libstdc++.so)"
preload="$libasan:$libstdcxx"
if [[ ! -e "$libasan" ]]; then
  echo "sanitize.sh: libasan.so not found for $cxx (install the compiler's ASan runtime)" >&2
  exit 2
fi

if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv --system-site-packages "$venv"
fi
py="$venv/bin/python"

if [[ "${WCMPS_SAN_SKIP_BUILD:-0}" != 1 ]]; then
  echo "== building the sanitized core into $venv"
  CMAKE_BUILD_PARALLEL_LEVEL="$jobs" "$py" -m pip install . --no-build-isolation --no-deps -q \
    --config-settings=cmake.define.WCMPS_SANITIZE=ON \
    --config-settings=cmake.build-type=RelWithDebInfo \
    --config-settings=build-dir="build/sanitize-{wheel_tag}"
fi

core="$(cd /tmp && LD_PRELOAD="$preload" ASAN_OPTIONS=detect_leaks=0 "$py" -P -c \
  'import wcmps._core as c; print(c.__file__)')"
echo "== core: $core"
case "$core" in "$venv"/*) ;; *) echo "sanitize.sh: imported a core outside $venv" >&2; exit 2 ;; esac
# grep without -q reads all of ldd's output: with pipefail, grep -q exiting at the first
# match could kill ldd by SIGPIPE and fail the check on a sanitized core (seen 2026-12-24)
if ! ldd "$core" | grep libasan > /dev/null; then
  echo "sanitize.sh: $core is not linked with libasan (was WCMPS_SANITIZE applied?)" >&2
  exit 2
fi

args=("$@")
[[ ${#args[@]} -eq 0 ]] && args=(tests)
echo "== pytest ${args[*]} under ASan+UBSan (log: $log)"
set +e
LD_PRELOAD="$preload" \
ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=1" \
UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}" \
  "$py" -P -m pytest -q -p no:cacheprovider "${args[@]}" 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e
if grep -qE "ERROR: AddressSanitizer|runtime error:|ERROR: LeakSanitizer" "$log"; then
  echo "sanitize.sh: sanitizer reports found in $log" >&2
  exit 1
fi
if [[ $rc -ne 0 ]]; then
  echo "sanitize.sh: pytest failed (exit $rc)" >&2
  exit "$rc"
fi
echo "sanitize.sh: clean"
