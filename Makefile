# tankd — the two commands that matter on a fresh Debian 12 machine:
#   make demo   the main job on the simulated plant
#   make test   the whole suite
# Both install what is missing with apt-get first.

BUILD        ?= build
BUILD_BENCH  ?= build-release
BUILD_FUZZ   ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?= config scenario command can
JOBS         ?= $(shell nproc)
PYTHON       := /usr/bin/python3
RUNS         := $(BUILD)/runs
FIGURES      := $(BUILD)/figures

# Debian 12 packages the build, the tests and the demo need.
APT_PACKAGES := cmake g++ make pkg-config \
  libeigen3-dev nlohmann-json3-dev libcli11-dev libspdlog-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libsystemd-dev python3 python3-matplotlib python3-jsonschema \
  python3-canmatrix user-mode-linux busybox-static can-utils iproute2 libsocketcan-dev

# make fuzz: Debian's clang and its libFuzzer/sanitizer runtimes.
FUZZ_APT_PACKAGES := clang libclang-rt-14-dev

.PHONY: all deps configure build test demo bench figures clean fuzz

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

# Benchmarks run on an optimised build of their own (not part of make test).
bench: deps
	cmake -S . -B $(BUILD_BENCH) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD_BENCH) -j $(JOBS) --target tank_bench
	$(BUILD_BENCH)/tests/bench/tank_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

# libFuzzer targets (clang, ASan + UBSan) in their own build, each run for
# FUZZ_SECONDS on tests/fuzz/corpus/<target>/; new entries go to
# $(BUILD_FUZZ)/fuzz-corpus/. Fails on any crash or broken invariant.
fuzz:
	$(MAKE) deps APT_PACKAGES="$(APT_PACKAGES) $(FUZZ_APT_PACKAGES)"
	cmake -S . -B $(BUILD_FUZZ) -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DTANK_BUILD_FUZZ=ON -DTANK_BUILD_TESTS=OFF -DTANK_BUILD_BENCH=OFF
	cmake --build $(BUILD_FUZZ) -j $(JOBS) $(addprefix --target fuzz_,$(FUZZ_TARGETS))
	tests/fuzz/run_fuzzers.sh $(BUILD_FUZZ) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

clean:
	rm -rf $(BUILD) $(BUILD_BENCH) $(BUILD_FUZZ)
