#!/usr/bin/env bash
# `make test` as CI runs it, on a fresh clone of this repository's main into /tmp/fresh-RUN;
# every output line time-stamped (UTC), then the exit status, wall time and the share of
# CPU time the VM host stole meanwhile (/proc/stat). Usage: tools/fresh_clone_test.sh RUN [BRANCH]
# (BRANCH: another branch of this repository than its checked-out one).
set -uo pipefail
run=${1:?usage: tools/fresh_clone_test.sh RUN}
repository=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
dir=/tmp/fresh-$run
rm -rf "$dir"
git clone -q ${2:+--branch "$2"} "$repository" "$dir"
cd "$dir"
commit=$(git rev-parse --short HEAD)
start=$(date +%s)
echo "fresh clone $run of $commit, start $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
cpu_times() { awk '/^cpu / {print $2+$3+$4+$5+$6+$7+$8+$9, $9}' /proc/stat; }
read -r total_before steal_before < <(cpu_times)
PYTEST_ADDOPTS="--durations=40" CI=true make test 2>&1 | while IFS= read -r line; do
  printf '%s %s\n' "$(date -u +%T)" "$line"
done
rc=${PIPESTATUS[0]}
read -r total_after steal_after < <(cpu_times)
echo "fresh clone $run of $commit: exit $rc, wall $(( $(date +%s) - start )) s," \
     "steal $(( 100 * (steal_after - steal_before) / (total_after - total_before) ))%," \
     "end load $(cut -d' ' -f1-3 /proc/loadavg)"
exit "$rc"
