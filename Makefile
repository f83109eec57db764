# tankd — the two commands that matter on a fresh Debian 12 machine:
#   make demo   the main job on the simulated plant
#   make test   the whole suite
# Both install what is missing with apt-get first.

BUILD        ?= build
BUILD_FUZZ   ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?= config scenario command can
JOBS         ?= $(shell nproc)
PYTHON       := /usr/bin/python3
# Warnings are errors in every build the make targets configure (a plain
# cmake build leaves TANK_WERROR off).
WERROR       := -DTANK_WERROR=ON
RUNS         := $(BUILD)/runs
FIGURES      := $(BUILD)/figures

# Debian 12 packages the build, the tests and the demo need.
APT_PACKAGES := cmake g++ make pkg-config \
  libeigen3-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libssl-dev libplplot-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libsystemd-dev python3 python3-matplotlib python3-jsonschema \
  python3-canmatrix user-mode-linux busybox-static can-utils iproute2 libsocketcan-dev \
  systemd dpkg-dev file strace mandoc bash-completion \
  libmicrohttpd-dev libjs-dygraphs prometheus chromium chromium-driver python3-selenium

# make fuzz: Debian's clang and its libFuzzer/sanitizer runtimes.
FUZZ_APT_PACKAGES := clang libclang-rt-14-dev

.PHONY: all deps configure build test demo bench figures package clean test-asan test-tsan fuzz fuzz-deps release dashboard-screenshot

# Only the RT benches and the soak need these (not make test).
BENCH_APT_PACKAGES := rt-tests stress-ng
SOAK_MINUTES ?= 10

all: build

# $(call apt_install,PACKAGES): the recipe of every target that installs packages: those of PACKAGES that
# are missing, with apt-get (through sudo when not root); it says which, under the target's name.
define apt_install
	@missing=""; for p in $(1); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "$@: installing$$missing"; \
	  SUDO=""; [ "$$(id -u)" -eq 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi
endef

deps:
	$(call apt_install,$(APT_PACKAGES))

# One Release build with warnings as errors for the suite, the demo and the benches: what a user's plain
# `cmake -DCMAKE_BUILD_TYPE=Release` build compiles, every target (tests, benches, tools). The targets that
# must run on it (release, the benches) configure it again, so a build/ configured otherwise before becomes it.
CONFIGURE_RELEASE := cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(WERROR)
$(BUILD)/CMakeCache.txt:
	$(CONFIGURE_RELEASE)

configure: deps $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The demo: tankd live on the simulated plant for a minute (watched, recorded,
# figures from the recording), after the offline table of the three laws.
demo: build
	hil/scripts/run_scenarios.sh $(BUILD)/hil/tank-sim $(RUNS)
	$(PYTHON) hil/scripts/metrics_table.py $(RUNS)
	$(PYTHON) hil/scripts/figures.py --runs $(RUNS) --out $(FIGURES)
	hil/scripts/demo_live.sh $(BUILD) $(FIGURES)
	hil/scripts/demo_experiment.sh $(BUILD) $(FIGURES)
	@echo "figures: $(FIGURES)/"

figures: build
	hil/scripts/run_scenarios.sh $(BUILD)/hil/tank-sim $(RUNS)
	$(PYTHON) hil/scripts/figures.py --runs $(RUNS) --out $(FIGURES)
	@echo "figures: $(FIGURES)/"

# docs/monitoring.md's screenshot of the dashboard, re-taken: the browser test
# (headless Chromium against tank-monitor beside tankd on the sim plant) writes
# it straight into docs/img/.
dashboard-screenshot: build
	$(PYTHON) tests/monitor/test_dashboard.py $(BUILD) docs/img/monitor-dashboard.png

# The Debian package (CPack): $(BUILD)/tankd_VERSION_ARCH.deb; see docs/operating.md "Installing".
package: build
	cd $(BUILD) && cpack -G DEB
	@ls -l $(BUILD)/tankd_*.deb

# build/ (re)configured as Release with warnings as errors, every target built: what `make build` does on a
# fresh clone, for a build/ configured otherwise before.
release: deps
	$(CONFIGURE_RELEASE)
	cmake --build $(BUILD) -j $(JOBS)

# Benchmarks (not part of make test), on the same Release build.
bench: deps
	$(CONFIGURE_RELEASE)
	cmake --build $(BUILD) -j $(JOBS) --target tank_bench
	$(BUILD)/tests/bench/tank_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

# libFuzzer targets (clang, ASan + UBSan) in their own build, each run for
# FUZZ_SECONDS on tests/fuzz/corpus/<target>/; new entries go to
# $(BUILD_FUZZ)/fuzz-corpus/. Fails on any crash or broken invariant.
fuzz-deps: deps
	$(call apt_install,$(FUZZ_APT_PACKAGES))

fuzz: fuzz-deps
	cmake -S . -B $(BUILD_FUZZ) -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DTANK_BUILD_FUZZ=ON -DTANK_BUILD_TESTS=OFF -DTANK_BUILD_BENCH=OFF $(WERROR)
	cmake --build $(BUILD_FUZZ) -j $(JOBS) $(addprefix --target fuzz_,$(FUZZ_TARGETS))
	tests/fuzz/run_fuzzers.sh $(BUILD_FUZZ) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# The RT benches and the soak (docs/performance.md): real
# time, as root, on the Release build; not part of make test.
.PHONY: bench-deps bench-build bench-rt bench-telemetry bench-monitor soak bench-isolation bench-babbling chaos
bench-deps: deps
	$(call apt_install,$(BENCH_APT_PACKAGES))

bench-build: bench-deps
	$(CONFIGURE_RELEASE)
	cmake --build $(BUILD) -j $(JOBS) --target tankd tankctl tank-sim telemetry_load tank-monitor

# tankd's wake-up latency against cyclictest: idle, 32 telemetry clients, stress-ng; A B A B, 30 s each.
bench-rt: bench-build
	$(PYTHON) tests/bench/bench_rt.py --build $(BUILD) --out $(BUILD)/bench-rt.json

# Telemetry at 1 kHz to 32 and 256 clients (fast, slow, never reading).
bench-telemetry: bench-build
	$(PYTHON) tests/bench/bench_telemetry.py --build $(BUILD) --out $(BUILD)/bench-telemetry.json

# tankd's loop latency at 1 ms alone and beside tank-monitor with 64 event clients and a scrape a second, A B A B.
bench-monitor: bench-build
	$(PYTHON) tests/bench/bench_monitor.py --build $(BUILD) --out $(BUILD)/bench-monitor.json

# The diagnosis's isolation benchmark (docs/performance.md#fault-isolation-make-bench-isolation): 240 randomized tank-sim runs with
# and without the pump's report, the sensor drift cases, and 10 h fault-free per false-alarm case.
bench-isolation: deps
	$(CONFIGURE_RELEASE)
	cmake --build $(BUILD) -j $(JOBS) --target tank-sim
	$(PYTHON) tests/bench/bench_isolation.py --tank-sim $(BUILD)/hil/tank-sim --json $(BUILD)/bench-isolation.json
	$(PYTHON) tests/bench/bench_isolation.py --tank-sim $(BUILD)/hil/tank-sim --no-report --json $(BUILD)/bench-isolation-no-report.json
	$(PYTHON) tests/bench/bench_isolation.py --tank-sim $(BUILD)/hil/tank-sim --drift --runs 60 --json $(BUILD)/bench-isolation-drift.json
	$(PYTHON) tests/bench/bench_isolation.py --tank-sim $(BUILD)/hil/tank-sim --false-alarms 10 --json $(BUILD)/bench-false-alarms.json

# The babbling node's HIL run (docs/testing.md#babbling-node) with its absolute bound judged too: while two
# flooders babble, tankd's compute max below 50 % of the period and no overrun (make test judges only against the
# same run's quiet cycles). In User-Mode Linux unless the host has a vcan0.
bench-babbling: bench-deps
	$(CONFIGURE_RELEASE)
	cmake --build $(BUILD) -j $(JOBS) --target tankd tank-plant tankctl
	TANK_BABBLING_ABSOLUTE=1 hil/uml/run-in-uml.sh --timeout 240 -- hil/tests/babbling_node.sh \
	  $(BUILD)/daemon/tankd $(BUILD)/hil/tank-plant $(BUILD)/daemon/tankctl \
	  $(BUILD)/bench-babbling

# The chaos suite (docs/testing.md#chaos): ROUNDS seeded random rounds of tankd killed, stopped, terminated and
# starved, CLOCK_REALTIME stepped, tank-plant restarted and vcan0 down and up, with the invariants judged per
# round. SEED repeats a run's sequence (default: drawn from the clock; printed either way). make test runs a
# short fixed-seed one (ctest hil.chaos). In User-Mode Linux unless the host has a vcan0.
ROUNDS ?= 40
SEED ?=
chaos: deps
	$(CONFIGURE_RELEASE)
	cmake --build $(BUILD) -j $(JOBS) --target tankd tank-plant tankctl
	hil/uml/run-in-uml.sh --timeout $$(( $(ROUNDS) * 20 + 120 )) --mem $$(( 512 + $(ROUNDS) * 3 ))M -- hil/tests/chaos.sh \
	  $(BUILD)/daemon/tankd $(BUILD)/hil/tank-plant $(BUILD)/daemon/tankctl $(BUILD)/chaos $(ROUNDS) $(SEED)

# tankd on the simulated plant for SOAK_MINUTES (default 10) with faults on and off.
soak: bench-build
	$(PYTHON) tests/bench/soak.py --build $(BUILD) --minutes $(SOAK_MINUTES) --out $(BUILD)/soak.json

# --- Sanitizers (docs/testing.md "Sanitizers") ---------------------------------
# The whole suite on builds of their own with ASan+UBSan or TSan on all our
# targets.  Every report is fatal (halt_on_error, -fno-sanitize-recover), so a
# finding fails the test that triggered it.  The runtimes (libasan8, libubsan1,
# libtsan2) come with g++ (libgcc-12-dev depends on them): nothing more to install.
# Their builds optimise at -O1 with line tables only (-g1): a third of -O2 -g's compile time under the
# instrumentation, and still a symbolized stack in every report.
SAN_BUILD  := -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
BUILD_ASAN ?= build-asan
BUILD_TSAN ?= build-tsan
SAN_SUPP   := $(CURDIR)/tests/sanitizers
ASAN_ENV   := ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1 \
              UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
TSAN_ENV   := TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$(SAN_SUPP)/tsan.supp \
              UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
# The HIL tests need vcan0.  Where the host has one, run-in-uml.sh runs them
# directly and they run here with the sanitized binaries.  Otherwise they run
# in User-Mode Linux, whose processes get a 511 GiB address space (3-level page
# tables, top 0x7fc0000000): ASan's shadow must sit at 0x7fff8000-0x10007fff7fff
# and TSan's heap at 0x7b0000000000, so no sanitized binary can start there.
# They are then excluded, loudly (make test runs them on the normal build).
SAN_HIL_NOTE := HIL tests (ctest label hil) NOT RUN under sanitizers: no vcan0 on this host, and in User-Mode \
  Linux sanitized binaries cannot start (guest address space ends at 0x7fc0000000; ASan needs its shadow at \
  0x7fff8000-0x10007fff7fff, TSan its heap at 0x7b0000000000). make test runs them on the normal build.
# $(1) build dir, $(2) environment, $(3) ctest -E regex of tests not run (or empty), $(4) why.
define san_ctest
	@if hil/uml/can-available.sh --existing vcan0; then hil=""; else hil="-LE hil"; echo "$@: $(SAN_HIL_NOTE)"; fi; \
	[ -z "$(3)" ] || echo "$@: NOT RUN: $(3): $(4)"; \
	cd $(1) && env $(2) ctest --output-on-failure -j $(JOBS) $$hil $(if $(3),-E '$(3)'); rc=$$?; \
	[ -z "$$hil" ] || echo "$@: $(SAN_HIL_NOTE)"; [ -z "$(3)" ] || echo "$@: NOT RUN: $(3): $(4)"; exit $$rc
endef

test-asan: deps
	cmake -S . -B $(BUILD_ASAN) $(SAN_BUILD) -DTANK_SANITIZE=address,undefined -DTANK_BUILD_BENCH=OFF $(WERROR)
	cmake --build $(BUILD_ASAN) -j $(JOBS)
	$(call san_ctest,$(BUILD_ASAN),$(ASAN_ENV),,)

test-tsan: deps
	cmake -S . -B $(BUILD_TSAN) $(SAN_BUILD) -DTANK_SANITIZE=thread -DTANK_BUILD_BENCH=OFF $(WERROR)
	cmake --build $(BUILD_TSAN) -j $(JOBS)
	$(call san_ctest,$(BUILD_TSAN),$(TSAN_ENV),,)

clean:
	rm -rf $(BUILD) $(BUILD_ASAN) $(BUILD_TSAN) $(BUILD_FUZZ)
