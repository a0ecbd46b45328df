#!/usr/bin/env bash
# Run the test suites in the project's environment: the C++ unit tests, pytest (unit and scenario tests) and every
# rostest file in test/ros/ (each starts its own ROS master; headless). pytest and rostest run with only the
# loopback network where the machine allows it (tools/confined.sh): no node of a test graph can be reached from
# another machine. Usage:
#   tools/run_tests.sh [gtest|pytest|rostest]...   (default: all three)
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
# shellcheck disable=SC1091
source launch_scripts/env.sh || exit 1
export MPLBACKEND=Agg PYTHONDONTWRITEBYTECODE=1
export ROS_LOG_DIR="${ROS_LOG_DIR:-$root/out/test-logs/ros}"
suites=("$@")
((${#suites[@]})) || suites=(gtest pytest rostest)
failed=()
for suite in "${suites[@]}"; do
  case "$suite" in
    gtest)
      for t in .catkin_ws/devel/lib/friction_walk/test_*; do
        echo "== gtest $(basename "$t")"
        "$t" || failed+=("gtest $(basename "$t")")
      done
      ;;
    pytest)
      echo "== pytest"
      # on up to 4 cores (pytest-xdist; PYTEST_WORKERS overrides, 0: in this process): the scenario walks are
      # single-threaded, and on the 2-core CI machine two workers take pytest from ~990 s to ~610 s
      workers=${PYTEST_WORKERS:-$(( $(nproc) < 4 ? $(nproc) : 4 ))}
      tools/confined.sh python -m pytest -q -n "$workers" --dist worksteal test || failed+=("pytest")
      ;;
    rostest)
      for t in test/ros/*.test; do
        echo "== rostest $(basename "$t")"
        tools/confined.sh timeout 600 rostest friction_walk "$(basename "$t")" || failed+=("rostest $(basename "$t")")
      done
      ;;
    *) echo "unknown suite $suite (gtest|pytest|rostest)" >&2; exit 2 ;;
  esac
done
if ((${#failed[@]})); then
  echo "FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "all tests passed"
