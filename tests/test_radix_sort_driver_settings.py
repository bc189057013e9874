"""The device radix sort against std::stable_sort (the gtest RadixSortTest.*),
and the build with each sort shape against the CPU reference, under every
CPU driver setting the suite uses: lavapipe with 1, 2 and 4
threads and subgroups of 4, 8 and 16 lanes, the widths its ballots and
shared subgroup counts depend on. LP_* are read when the driver loads, so
each setting is a process of its own."""
import os
import subprocess

import pytest

SETTINGS = [(1, 256), (2, 256), (4, 256), (2, 128), (2, 512)]


@pytest.mark.parametrize("threads,vector_width", SETTINGS)
def test_radix_sort_equals_stable_sort(wbvh, threads, vector_width):
    tests = wbvh.parent / "wbvh_tests"
    if not tests.exists():
        pytest.fail(f"the core's tests {tests} are missing: run `make build`")
    env = {**os.environ, "LP_NUM_THREADS": str(threads), "LP_NATIVE_VECTOR_WIDTH": str(vector_width)}
    result = subprocess.run([str(tests), "--gtest_filter=RadixSortTest.*:DeviceBuild.BothRadixShapesEqualCpuReference"], capture_output=True, text=True,
                            timeout=600, env=env)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert "[  PASSED  ] 5 tests" in result.stdout, result.stdout[-2000:]
