# widebvh: `make demo` and `make test` each work alone on a fresh Debian 12
# machine; both run the idempotent set-up first.
SHELL := /bin/bash
BUILD_DIR ?= build
PYTHON := .venv/bin/python
WBVH := $(BUILD_DIR)/wbvh
JOBS ?= $(shell nproc)

.PHONY: setup build test test-core test-python test-regress demo readme-images report baseline clean

setup:
	bash tools/setup.sh
	$(MAKE) --no-print-directory build

build:
	cmake -S vulkan_core -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: setup
	$(MAKE) --no-print-directory test-core test-python test-regress

test-core:
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

test-python:
	WBVH=$(WBVH) $(PYTHON) -m pytest -q

# configs/ci.yaml on this machine's default device against the committed
# baseline: exact BVH statistics and counters, generous speed check.
test-regress:
	rm -rf $(BUILD_DIR)/ci-results
	$(PYTHON) -m harness sweep configs/ci.yaml --wbvh $(WBVH) --results-dir $(BUILD_DIR)/ci-results --fail-fast
	$(PYTHON) -m harness regress $(BUILD_DIR)/ci-results/ci --baseline results/baselines/ci.parquet

# The demo study (configs/demo.yaml) on the default device and its report; writes only
# ignored paths (results/, scenes/cache/, reports/demo.pdf, reports/generated/).
demo: setup
	$(PYTHON) -m harness sweep configs/demo.yaml --wbvh $(WBVH)
	$(PYTHON) -m harness report results/demo -o reports/demo.pdf
	@echo "report: $(CURDIR)/reports/demo.pdf"

# The two pictures the README shows, from the demo's report (commit them on purpose).
readme-images: demo
	mkdir -p docs/images
	cp reports/generated/demo/figure5.png docs/images/demo_figure5.png
	cp "$$(ls reports/generated/demo/renders/*.png | head -n 1)" docs/images/demo_render.png

# Regenerates a report from existing results only (RESULTS=results/<sweep>...).
RESULTS ?= results/demo
REPORT ?= reports/report.pdf
report:
	$(PYTHON) -m harness report $(RESULTS) -o $(REPORT)

# Rewrites the CI regression baseline on purpose (commit the result).
baseline: setup
	rm -rf results/ci
	$(PYTHON) -m harness sweep configs/ci.yaml --wbvh $(WBVH)
	$(PYTHON) -m harness regress results/ci --baseline results/baselines/ci.parquet --write-baseline

clean:
	rm -rf $(BUILD_DIR)

.PHONY: bench-build
# Build benchmark: device build vs Embree, SAH vs binned SAH (figures, not a test).
bench-build: setup
	$(PYTHON) tools/bench_build.py --wbvh $(WBVH)

.PHONY: bench-trace
# Traversal benchmark: every arity and kernel mode vs Embree, same run (figures, not a test).
bench-trace: setup
	$(PYTHON) tools/bench_trace.py --wbvh $(WBVH)
