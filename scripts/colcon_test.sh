#!/usr/bin/env bash
# `make colcon-test`: the package as a ROS user builds and tests it. In a colcon workspace (.colcon/,
# gitignored) with the working tree's files under src/ (those git tracks plus new ones it does not ignore,
# as a clean clone has them), it runs `colcon build` plain and with --symlink-install (side by side, two
# install bases), then in each sourced install `colcon test`: the unit tests and test_colcon_install.py
# (every node started from <prefix>/lib/garment_insertion_ros/, as `ros2 run` does) after the plain build,
# the install and shipped-file tests after the symlink build. `colcon test` exits 0 on failures:
# `colcon test-result --verbose` decides the exit code.
#
# PYTHONSAFEPATH=1 keeps the source folder (pytest's working directory under colcon) off sys.path, so the
# tests import the package colcon installed, compiled kernel included, not the source copy.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
venv=${1:-.venv}
case $venv in /*) ;; *) venv=$root/$venv ;; esac
ws=$root/${COLCON_WS:-.colcon}
src=$ws/src/garment_insertion_ros
export PATH="$venv/bin:$PATH"

"$venv/bin/python" -m pip install -q -r scripts/colcon_requirements.txt
# Both builds compile the attention kernel (a minute of CPU each); ccache serves every compile after the
# first of these sources, here and in later runs (CCACHE_BASEDIR: also from another clone).
if bash scripts/debian_packages.sh ccache >/dev/null 2>&1 && [ -d /usr/lib/ccache ]; then
  export PATH="/usr/lib/ccache:$PATH" CCACHE_BASEDIR="$root"
fi

rm -rf "$ws"
mkdir -p "$src"
git ls-files -z --cached --others --exclude-standard \
  | tar --null -T - --ignore-failed-read -cf - 2>/dev/null | tar -xf - -C "$src"
cd "$ws"

build() {   # flavour [colcon build options]
  local flavour=$1
  shift
  colcon --log-base "log-$flavour" build --base-paths src --build-base "build-$flavour" \
    --install-base "install-$flavour" --parallel-workers 1 --event-handlers console_cohesion- status- "$@" \
    > "build-$flavour.log" 2>&1
}

run_tests() {   # flavour pytest-marker-expression [test files]; fails on a failed or an empty run
  local flavour=$1 markers=$2 summary rc=0 count
  shift 2
  (
    set +u  # install/setup.bash reads unset variables (COLCON_TRACE)
    # shellcheck disable=SC1090
    source "install-$flavour/setup.bash"
    set -u
    PYTHONSAFEPATH=1 GIR_REQUIRE_COLCON_INSTALL=1 colcon --log-base "log-$flavour" test --base-paths src \
      --build-base "build-$flavour" --install-base "install-$flavour" --event-handlers console_direct+ \
      --pytest-args -m "$markers" "$@"
  ) || { echo "[colcon-test] colcon test did not run ($flavour)"; return 1; }
  summary=$(colcon test-result --test-result-base "build-$flavour" --verbose) || rc=$?
  echo "$summary"
  count=$(sed -n 's/^Summary: \([0-9]*\) tests.*/\1/p' <<< "$summary")
  [ "${count:-0}" -gt 0 ] || { echo "[colcon-test] no test result ($flavour)"; return 1; }
  return "$rc"
}

start=$SECONDS
echo "[colcon-test] colcon build and colcon build --symlink-install in $ws"
build plain & plain_pid=$!
build symlink --symlink-install & symlink_pid=$!
status=0
wait "$plain_pid" || { echo "[colcon-test] colcon build failed:"; tail -40 build-plain.log; status=1; }
wait "$symlink_pid" || { echo "[colcon-test] colcon build --symlink-install failed:"; tail -40 build-symlink.log; status=1; }
[ "$status" -eq 0 ] || exit 1
echo "[colcon-test] built in $((SECONDS - start)) s"

echo "[colcon-test] colcon test (plain install): unit tests and the install tests"
run_tests plain 'not slow and (not integration or colcon_install)' -n 2 --dist loadfile || status=1
echo "[colcon-test] colcon test (--symlink-install): the install and shipped-file tests"
run_tests symlink 'not slow' test/test_colcon_install.py test/test_package_files.py test/test_package.py || status=1
if [ "$status" -ne 0 ]; then
  echo "[colcon-test] FAILED after $((SECONDS - start)) s (colcon test-result above)"
  exit 1
fi
echo "[colcon-test] passed in $((SECONDS - start)) s"
