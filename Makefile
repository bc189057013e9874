# widebvh: `make demo` and `make test` each work alone on a fresh Debian 12
# machine; both run the idempotent set-up first.
SHELL := /bin/bash
BUILD_DIR ?= build
PYTHON := .venv/bin/python
WBVH := $(BUILD_DIR)/wbvh
JOBS ?= $(shell nproc)

.PHONY: setup build test test-core test-python demo clean

setup:
	bash tools/setup.sh
	$(MAKE) --no-print-directory build

build:
	cmake -S vulkan_core -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: setup
	$(MAKE) --no-print-directory test-core test-python

test-core:
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

test-python:
	WBVH=$(WBVH) $(PYTHON) -m pytest -q

demo: setup
	$(WBVH) info

clean:
	rm -rf $(BUILD_DIR)

.PHONY: bench-build
# Build benchmark: device build vs Embree, SAH vs binned SAH (figures, not a test).
bench-build: setup
	$(PYTHON) tools/bench_build.py --wbvh $(WBVH)
