# widebvh: `make demo` and `make test` each work alone on a fresh Debian 12
# machine; both run the idempotent set-up first.
SHELL := /bin/bash
BUILD_DIR ?= build
PYTHON := .venv/bin/python
WBVH := $(BUILD_DIR)/wbvh
JOBS ?= $(shell nproc)

.PHONY: install install-system install-python setup build build-cli build-sanitized test gpu-check test-core test-python test-regress fuzz demo readme-images report baseline clean

# System packages and the Python environment (idempotent).
install:
	bash tools/setup.sh

setup: install
	$(MAKE) --no-print-directory build

# BUILD_TARGET=wbvh builds the CLI alone (the demo needs no test binaries). -O2 (Debian's
# packages' level) rather than CMake's -O3 for Release: what is timed runs on the device or in
# Embree, and -O3 costs about a fifth more compile time on the host code's JSON and CLI
# templates; -ffp-contract=off (vulkan_core/CMakeLists.txt) keeps the host's floats the same.
build:
	cmake -S vulkan_core -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" >/dev/null
	cmake --build $(BUILD_DIR) -j $(JOBS) $(if $(BUILD_TARGET),--target $(BUILD_TARGET))

# `make test` on 2 CPUs: the Python environment installs while the core compiles (pip waits on
# the network, the compiler on the CPUs; the Slang compiler, the one package the build needs,
# goes first), and the core's sanitized tests run beside the Python tests, which share the
# CPUs among $(JOBS) pytest workers (pytest-xdist, one test file per worker at a time: module
# fixtures are built once). The Release CLI serves the Python tests, the CI regression check
# among them (tests/test_sweep_e2e.py: configs/ci.yaml against the committed baseline, whose
# speed was measured with it); the core's own tests run once, under the sanitizers. Each
# target's output is printed whole when it ends (--output-sync).
test: install-system
	bash tools/setup.sh slang
	$(MAKE) --no-print-directory -j3 --output-sync=target install-python build-cli build-sanitized
	$(MAKE) --no-print-directory -j2 --output-sync=target test-core test-python

install-system:
	bash tools/setup.sh system

install-python:
	bash tools/setup.sh python

build-cli:
	$(MAKE) --no-print-directory build BUILD_TARGET=wbvh

# The core's tests (and the code they test) under AddressSanitizer + UndefinedBehaviorSanitizer,
# from a build folder of their own: every test, in one process (a process per test, as
# ctest runs them, spends more on starting Vulkan than most tests take). -O1 and line tables
# only (-g1) keep the build short; ASan's reports still name file and line. A unity build
# compiles the core in a few large units. Leaks are reported for project code; the Vulkan
# driver's and loader's are suppressed (vulkan_core/tests/lsan.supp).
SANITIZE_BUILD_DIR ?= build-asan
build-sanitized:
	cmake -S vulkan_core -B $(SANITIZE_BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWBVH_SANITIZE=ON \
	  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_UNITY_BUILD=ON >/dev/null
	cmake --build $(SANITIZE_BUILD_DIR) -j $(JOBS) --target wbvh_tests

test-core: build-sanitized
	ASAN_OPTIONS=abort_on_error=0:detect_stack_use_after_return=1 \
	LSAN_OPTIONS=suppressions=$(CURDIR)/vulkan_core/tests/lsan.supp:print_suppressions=0 \
	UBSAN_OPTIONS=print_stacktrace=1 \
	$(SANITIZE_BUILD_DIR)/wbvh_tests --gtest_brief=1

# tests/test_radix_sort_driver_settings.py runs the sanitized core tests (WBVH_TESTS) under
# the CPU driver's settings.
PYTEST_WORKERS ?= $(JOBS)
test-python: build-sanitized
	WBVH=$(WBVH) WBVH_TESTS=$(SANITIZE_BUILD_DIR)/wbvh_tests $(PYTHON) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile

# configs/ci.yaml against the committed baseline: exact BVH statistics and counters, generous
# speed check (make test runs the same two commands in tests/test_sweep_e2e.py). On the CPU
# driver, as the baseline was measured, whatever the default device is (WBVH_DEVICE_TYPE=cpu;
# WBVH_DEVICE cleared); the tests pin it likewise.
ON_CPU_DRIVER := env -u WBVH_DEVICE WBVH_DEVICE_TYPE=cpu
test-regress:
	rm -rf $(BUILD_DIR)/ci-results
	$(ON_CPU_DRIVER) $(PYTHON) -m harness sweep configs/ci.yaml --wbvh $(WBVH) --results-dir $(BUILD_DIR)/ci-results --fail-fast
	$(ON_CPU_DRIVER) $(PYTHON) -m harness regress $(BUILD_DIR)/ci-results/ci --baseline results/baselines/ci.parquet --wbvh $(WBVH)

# libFuzzer on the core's PLY and views readers, FUZZ_SECONDS (60) each; not
# part of `make test` (installs clang's fuzzer runtime when missing).
FUZZ_SECONDS ?= 60
fuzz:
	FUZZ_SECONDS=$(FUZZ_SECONDS) JOBS=$(JOBS) bash vulkan_core/fuzz/run.sh

# The demo study (configs/demo.yaml) on the default device and its report, as the PDF and
# the interactive page; writes only ignored paths (results/, scenes/cache/, reports/demo.pdf,
# reports/demo.html, reports/generated/).
demo: install
	$(MAKE) --no-print-directory build BUILD_TARGET=wbvh
	$(PYTHON) -m harness sweep configs/demo.yaml --wbvh $(WBVH)
	$(PYTHON) -m harness report results/demo -o reports/demo.pdf -o reports/demo.html
	@echo "report: $(CURDIR)/reports/demo.pdf"
	@echo "interactive report (opens from disk): $(CURDIR)/reports/demo.html"

# The two pictures the README shows, from the demo's report (commit them on purpose).
readme-images: demo
	mkdir -p docs/images
	cp reports/generated/demo/figure5.png docs/images/demo_figure5.png
	cp "$$(ls reports/generated/demo/renders/*.png | head -n 1)" docs/images/demo_render.png

# Regenerates a report from existing results only (RESULTS=results/<sweep>...; REPORT
# ends in .pdf or .html).
RESULTS ?= results/demo
REPORT ?= reports/report.pdf
report:
	$(PYTHON) -m harness report $(RESULTS) -o $(REPORT)

# Rewrites the CI regression baseline on purpose (commit the result).
baseline: setup
	rm -rf results/ci
	$(ON_CPU_DRIVER) $(PYTHON) -m harness sweep configs/ci.yaml --wbvh $(WBVH)
	$(ON_CPU_DRIVER) $(PYTHON) -m harness regress results/ci --baseline results/baselines/ci.parquet --write-baseline

clean:
	rm -rf $(BUILD_DIR)

.PHONY: bench-build
# Build benchmark: device build vs Embree, SAH vs binned SAH (figures, not a test).
bench-build: setup
	$(PYTHON) tools/bench_build.py --wbvh $(WBVH)

.PHONY: bench-cwbvh
# CWBVH encode benchmark: the device encoder vs the host encoder on the same tree (figures, not a test).
bench-cwbvh: setup
	$(PYTHON) tools/bench_cwbvh_encode.py --wbvh $(WBVH)

.PHONY: bench-trace
# Traversal benchmark: every arity and kernel mode vs Embree, same run (figures, not a test).
bench-trace: setup
	$(PYTHON) tools/bench_trace.py --wbvh $(WBVH)

# The one check to run on a machine with a GPU (tools/gpu_check.py; not part of `make test`, CI
# does not run it): build, wbvh info, selftest under validation, every variant against Embree,
# the staged study of configs/gpu_check.yaml, Table 1, Table 5, Figure 5 and the PDF into
# GPU_CHECK_OUT. On lavapipe: GPU_CHECK_TRIANGLES=20000 GPU_CHECK_RESOLUTION=96x96 GPU_CHECK_DEVICE_TYPE=cpu.
GPU_CHECK_TRIANGLES ?= 1000000
GPU_CHECK_RESOLUTION ?=
GPU_CHECK_DEVICE_TYPE ?= discrete
GPU_CHECK_OUT ?= results/gpu-check
gpu-check: install
	$(PYTHON) tools/gpu_check.py --triangles $(GPU_CHECK_TRIANGLES) --device-type $(GPU_CHECK_DEVICE_TYPE) \
	  --out $(GPU_CHECK_OUT) $(if $(GPU_CHECK_RESOLUTION),--resolution $(GPU_CHECK_RESOLUTION))
