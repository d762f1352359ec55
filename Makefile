# The front door: `make run` and `make test` (README Quick start). Each installs what
# is missing, configures with a CMake preset, builds and runs.
SHELL  := /bin/bash
PRESET ?= release
BUILD  := build/$(PRESET)
JOBS   ?= $(shell nproc)
BVHLAB := $(BUILD)/bvhlab

PREFIX ?= /usr/local

.PHONY: all setup configure build run test check test-asan install clean

all: build

setup:
	@bash scripts/setup.sh

# The presets use Ninja, which starts each object as soon as its headers exist (make
# waits for every library below a target first). A build folder made earlier with
# another generator is configured afresh.
configure: setup
	@if [ -f $(BUILD)/CMakeCache.txt ] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$$' $(BUILD)/CMakeCache.txt; then \
	   rm -rf $(BUILD)/CMakeCache.txt $(BUILD)/CMakeFiles; fi
	@cmake --preset $(PRESET) --log-level=WARNING >/dev/null

# The compiler's progress goes to a log; its errors are shown when a build fails.
# One line per stage, so a first build (minutes) is not silence.
build: configure
	@if [ -f $(BUILD)/bvhlab ]; then echo "== build ($(PRESET)): what changed (log: $(BUILD)/build.log)"; \
	 else echo "== build ($(PRESET)) from scratch: $(if $(filter release,$(PRESET)),about 3 minutes,$(if $(filter asan,$(PRESET)),about 4 minutes,several minutes)) on 2 cores (log: $(BUILD)/build.log)"; fi
	@cmake --build $(BUILD) -j $(JOBS) > $(BUILD)/build.log 2>&1 || { cat $(BUILD)/build.log; echo "build failed (log: $(BUILD)/build.log)"; exit 1; }

run: build
	@bash scripts/quickstart.sh $(BVHLAB)

# What CI runs (.ci/run): the whole suite in the release build, then once more under
# ASan + UBSan (the asan preset; what it trims is in docs/robustness.md).
test:
	@if [ "$(origin PRESET)" != file ] && [ "$(PRESET)" != release ]; then \
	   echo "make test always runs the release and asan suites; one preset's suite: make check PRESET=$(PRESET)"; exit 2; fi
	@start=$$(date +%s); \
	 $(MAKE) --no-print-directory PRESET=release check && \
	 $(MAKE) --no-print-directory PRESET=asan check; rc=$$?; \
	 bash scripts/test_report.sh $$start release=build/release/ctest.log asan=build/asan/ctest.log; exit $$rc

# One preset's suite: `make check` (release), `make check PRESET=asan` (= make test-asan).
# Each test has a 900 s limit (tests/CMakeLists.txt); dev (-O0) runs the full sizes
# and takes several times as long as release.
# The test preset carries the sanitizers' options. LeakSanitizer needs ptrace, which
# some containers deny: then it cannot run at all, and only then are leak checks
# turned off (a leak it does find still fails the run).
check: build
	@echo "== ctest ($(PRESET))"
	@if [ "$(PRESET)" = asan ] && ! ASAN_OPTIONS=detect_leaks=1 $(BVHLAB) builders >/dev/null 2>$(BUILD)/lsan_probe.log \
	     && grep -q "LeakSanitizer has encountered a fatal error" $(BUILD)/lsan_probe.log; then \
	   echo "LeakSanitizer cannot run on this machine ($(BUILD)/lsan_probe.log): leak checks off"; \
	   export ASAN_OPTIONS="$${ASAN_OPTIONS:+$$ASAN_OPTIONS:}detect_leaks=0"; \
	 fi; \
	 set -o pipefail; ctest --preset $(PRESET) -j $(JOBS) 2>&1 | tee $(BUILD)/ctest.log

test-asan:
	@$(MAKE) --no-print-directory PRESET=asan check

# The binary into $(PREFIX)/bin, the chart scripts into $(PREFIX)/share/bvhlab/plot and the
# Python package into $(PREFIX)/lib/python3.X/dist-packages (make install PREFIX=~/.local).
install: build
	@cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf build
