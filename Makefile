# tankd — the two commands that matter on a fresh Debian 12 machine:
#   make demo   the main job on the simulated plant
#   make test   the whole suite
# Both install what is missing with apt-get first.

BUILD        ?= build
BUILD_BENCH  ?= build-release
JOBS         ?= $(shell nproc)
PYTHON       := /usr/bin/python3
RUNS         := $(BUILD)/runs
FIGURES      := $(BUILD)/figures

# Debian 12 packages the build, the tests and the demo need.
APT_PACKAGES := cmake g++ make pkg-config \
  libeigen3-dev nlohmann-json3-dev libcli11-dev libspdlog-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libsystemd-dev python3 python3-matplotlib python3-jsonschema \
  python3-canmatrix user-mode-linux busybox-static can-utils iproute2 libsocketcan-dev \
  systemd dpkg-dev file strace

.PHONY: all deps configure build test demo bench figures package clean

# Only the RT benches and the soak need these (not make test).
BENCH_APT_PACKAGES := rt-tests stress-ng
SOAK_MINUTES ?= 10

all: build

deps:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "deps: installing$$missing"; \
	  SUDO=""; [ "$$(id -u)" -eq 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo

configure: deps $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The demo: tankd live on the simulated plant for a minute (watched, recorded,
# figures from the recording), after the offline nominal-vs-FTC table.
demo: build
	hil/scripts/run_scenarios.sh $(BUILD)/hil/tank-sim $(RUNS)
	$(PYTHON) hil/scripts/metrics_table.py $(RUNS)
	$(PYTHON) hil/scripts/figures.py --runs $(RUNS) --out $(FIGURES)
	hil/scripts/demo_live.sh $(BUILD) $(FIGURES)
	@echo "figures: $(FIGURES)/"

figures: build
	hil/scripts/run_scenarios.sh $(BUILD)/hil/tank-sim $(RUNS)
	$(PYTHON) hil/scripts/figures.py --runs $(RUNS) --out $(FIGURES)
	@echo "figures: $(FIGURES)/"

# The Debian package (CPack): $(BUILD)/tankd_VERSION_ARCH.deb; see README "Installing on the rig".
package: build
	cd $(BUILD) && cpack -G DEB
	@ls -l $(BUILD)/tankd_*.deb

# Benchmarks run on an optimised build of their own (not part of make test).
bench: deps
	cmake -S . -B $(BUILD_BENCH) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD_BENCH) -j $(JOBS) --target tank_bench
	$(BUILD_BENCH)/tests/bench/tank_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

# The RT benches and the soak (README "Performance and robustness"): real
# time, as root, on the Release build; not part of make test.
.PHONY: bench-deps bench-build bench-rt bench-telemetry soak
bench-deps: deps
	@missing=""; for p in $(BENCH_APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "bench-deps: installing$$missing"; \
	  SUDO=""; [ "$$(id -u)" -eq 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

bench-build: bench-deps
	cmake -S . -B $(BUILD_BENCH) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD_BENCH) -j $(JOBS) --target tankd tankctl tank-sim telemetry_load

# tankd's wake-up latency against cyclictest: idle, 32 telemetry clients, stress-ng; A B A B, 30 s each.
bench-rt: bench-build
	$(PYTHON) tests/bench/bench_rt.py --build $(BUILD_BENCH) --out $(BUILD_BENCH)/bench-rt.json

# Telemetry at 1 kHz to 32 and 256 clients (fast, slow, never reading).
bench-telemetry: bench-build
	$(PYTHON) tests/bench/bench_telemetry.py --build $(BUILD_BENCH) --out $(BUILD_BENCH)/bench-telemetry.json

# tankd on the simulated plant for SOAK_MINUTES (default 10) with faults on and off.
soak: bench-build
	$(PYTHON) tests/bench/soak.py --build $(BUILD_BENCH) --minutes $(SOAK_MINUTES) --out $(BUILD_BENCH)/soak.json

clean:
	rm -rf $(BUILD) $(BUILD_BENCH)
