"""The device radix sort against std::stable_sort (the gtest RadixSortTest.*),
and the build with each sort shape against the CPU reference, under every
CPU driver setting the suite uses: lavapipe with 1, 2 and 4
threads and subgroups of 4, 8 and 16 lanes, the widths its ballots and
shared subgroup counts depend on. LP_* are read when the driver loads, so
each setting is a process of its own. The core's tests are the sanitized build that
`make test-core` makes (WBVH_TESTS, default build-asan/wbvh_tests), run with its options."""
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

SETTINGS = [(1, 256), (2, 256), (4, 256), (2, 128), (2, 512)]


@pytest.mark.parametrize("threads,vector_width", SETTINGS)
def test_radix_sort_equals_stable_sort(threads, vector_width):
    tests = Path(os.environ.get("WBVH_TESTS", REPO / "build-asan" / "wbvh_tests"))
    if not tests.is_absolute():
        tests = REPO / tests
    if not tests.exists():
        pytest.fail(f"the core's tests {tests} are missing: run `make test-core` (or set WBVH_TESTS)")
    env = {**os.environ, "LP_NUM_THREADS": str(threads), "LP_NATIVE_VECTOR_WIDTH": str(vector_width),
           "ASAN_OPTIONS": "abort_on_error=0:detect_stack_use_after_return=1",
           "LSAN_OPTIONS": f"suppressions={REPO / 'vulkan_core' / 'tests' / 'lsan.supp'}:print_suppressions=0",
           "UBSAN_OPTIONS": "print_stacktrace=1"}
    result = subprocess.run([str(tests), "--gtest_filter=RadixSortTest.*:DeviceBuild.BothRadixShapesEqualCpuReference"], capture_output=True, text=True,
                            timeout=600, env=env)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert "[  PASSED  ] 5 tests" in result.stdout, result.stdout[-2000:]
