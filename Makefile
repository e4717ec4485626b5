# Two commands on a fresh Debian 12 machine:
#   make demo   install dependencies, build, and start splatcast with the built-in demo avatar
#   make test   install dependencies, build, and run every test
# Also: make build, make bench, make clean, make deploy-check (manifest schemas),
#   make chroot-test (install + build + /healthz in a fresh debootstrap'ed Debian 12; slow, not CI).
# Reliability (docs/reliability.md): make fuzz [FUZZ_SECONDS=60] [FUZZ_TARGETS="ply_fuzzer ..."]
#   (libFuzzer, clang, build-fuzz), make test-asan (ASan+UBSan, build-asan), make test-tsan
#   (ThreadSanitizer, build-tsan): the whole ctest suite but the Chromium e2e test.
BUILD_DIR ?= build
BUILD_TYPE ?= Release
WERROR ?= ON
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps configure build test demo bench clean deploy-check chroot-test fuzz test-asan test-tsan

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) \
	  -DSPLATCAST_WERROR=$(WERROR) $(CMAKE_FLAGS) > $(BUILD_DIR).configure.log 2>&1 \
	  || (cat $(BUILD_DIR).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	@ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS) --timeout 600

demo: build
	@bash scripts/demo.sh $(BUILD_DIR)

bench: build
	@bash scripts/bench.sh $(BUILD_DIR)

deploy-check:
	@bash scripts/deploy-check.sh

chroot-test:
	@bash scripts/chroot-test.sh

# Sanitizer builds: halt on the first report. SANITIZER_CTEST_ARGS picks tests (CI: unit and
# integration only); the Chromium e2e test is left out (minutes of Chromium under a sanitized
# daemon; the daemon paths it drives are covered by the integration tests).
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?=
SANITIZER_CTEST_ARGS ?= -LE e2e
# Empty = build everything; else only these targets (tests of the rest are skipped, not failed).
SANITIZER_TARGETS ?=
SANITIZER_BUILD = $(if $(SANITIZER_TARGETS),--target $(SANITIZER_TARGETS),)
SANITIZER_SKIP = $(if $(SANITIZER_TARGETS),-E _NOT_BUILT,)
SANITIZER_TIMEOUT ?= 1200
# -O1 -g1: line tables are all a sanitizer report needs, and the build takes half the time of
# -O2 -g (Eigen-heavy files: 38 s instead of 95 s under ASan).
SANITIZER_CMAKE = -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPLATCAST_WERROR=$(WERROR) \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
  -DSPLATCAST_BUILD_BENCH=OFF $(CMAKE_FLAGS)
export ASAN_OPTIONS ?= abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=0
export UBSAN_OPTIONS ?= halt_on_error=1:print_stacktrace=1
export LSAN_OPTIONS ?= suppressions=$(CURDIR)/scripts/sanitizers/lsan.supp:print_suppressions=0
export TSAN_OPTIONS ?= halt_on_error=1:second_deadlock_stack=1

fuzz:
	@FUZZ_SECONDS=$(FUZZ_SECONDS) bash scripts/fuzz.sh $(FUZZ_TARGETS)

test-asan: deps
	@cmake -S . -B build-asan $(SANITIZER_CMAKE) -DSPLATCAST_SANITIZE=address,undefined \
	  "-DCMAKE_CXX_FLAGS=-fno-sanitize-recover=undefined" \
	  "-DCMAKE_C_FLAGS=-fno-sanitize-recover=undefined" > build-asan.configure.log 2>&1 \
	  || (cat build-asan.configure.log; exit 1)
	@cmake --build build-asan -j $(JOBS) $(SANITIZER_BUILD)
	@ctest --test-dir build-asan --output-on-failure -j $(JOBS) --timeout $(SANITIZER_TIMEOUT) \
	  $(SANITIZER_CTEST_ARGS) $(SANITIZER_SKIP)

test-tsan: deps
	@cmake -S . -B build-tsan $(SANITIZER_CMAKE) -DSPLATCAST_SANITIZE=thread \
	  > build-tsan.configure.log 2>&1 || (cat build-tsan.configure.log; exit 1)
	@cmake --build build-tsan -j $(JOBS) $(SANITIZER_BUILD)
	@ctest --test-dir build-tsan --output-on-failure -j $(JOBS) --timeout $(SANITIZER_TIMEOUT) \
	  $(SANITIZER_CTEST_ARGS) $(SANITIZER_SKIP)

clean:
	rm -rf $(BUILD_DIR) $(BUILD_DIR).configure.log
