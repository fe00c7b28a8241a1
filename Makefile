# Two commands do everything on a fresh Debian machine: `make demo` and `make test`.
VENV      ?= .venv
PYTHON    ?= python3
BUILD     ?= build/cpp
JOBS      ?= $(shell nproc 2>/dev/null || echo 2)
PY        := $(VENV)/bin/python
CLI       := $(VENV)/bin/crane-servo
LOCK      := requirements/lock.txt
SOURCES   := $(shell find python include src cmake firmware_sim -type f -not -name '*.pyc' 2>/dev/null) \
             CMakeLists.txt pyproject.toml

.PHONY: all demo test ctest pytest system install lock bench sweep fuzz clean docs

all: test

system:
	@scripts/install_system_packages.sh

# The package (and with it the C library, built by scikit-build-core) in a virtual environment:
# first the locked versions, hashes checked, then the package itself built against them without
# build isolation (pip cannot hash-check a local folder, hence the second call).
PIP_INSTALL := -m pip install --quiet --disable-pip-version-check
$(VENV)/.installed: $(SOURCES) $(LOCK) | system
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "installing locked Python packages ($$(grep -c '^[a-z0-9]' $(LOCK))) into $(VENV)"
	@$(PY) $(PIP_INSTALL) --require-hashes -r $(LOCK)
	@echo "building crane_servo (C library, CMake) into $(VENV)"
	@$(PY) $(PIP_INSTALL) --no-deps --no-build-isolation .
	@touch $@

# Refresh $(LOCK) to the newest versions pyproject.toml's ranges allow: the dependencies, the
# test extra and the wheel's build requirements, for this Python and platform (3.11, Linux).
# After `system`, so that scikit-build-core finds Debian's CMake and Ninja and asks for neither
# from PyPI. pip-tools runs from a venv of its own, at a fixed version.
LOCK_TOOLS := build/lock-tools
lock: | system
	@test -x $(LOCK_TOOLS)/bin/pip-compile || { $(PYTHON) -m venv $(LOCK_TOOLS) && \
	  $(LOCK_TOOLS)/bin/python $(PIP_INSTALL) 'pip-tools==7.7.0'; }
	CUSTOM_COMPILE_COMMAND="make lock" $(LOCK_TOOLS)/bin/pip-compile --quiet --upgrade \
	  --generate-hashes --allow-unsafe --strip-extras --no-emit-index-url --no-emit-find-links \
	  --extra test --build-deps-for wheel -o $(LOCK) pyproject.toml

install: $(VENV)/.installed

demo: install
	$(CLI) paper --out out/paper

# Every benchmark, each printing its figures: controller step and plant, the firmware images'
# instructions per step and sizes (with the enhanced mode's M4F image), HIL over the pty
# (lockstep + real time), RT-DAC (codec, UDP exchange, real-time run), sweep throughput.
bench: install
	$(CLI) bench
	$(CLI) budget --enhanced
	$(CLI) hil --firmware host --bench
	$(CLI) rtdac --bench
	$(CLI) sweep-bench

# The full default Monte Carlo sweep (16,384 scenarios) -> out/sweep/.
sweep: install
	$(CLI) sweep sweeps/default.toml --out out/sweep

# The documentation site -> out/docs/index.html: Sphinx with -W (a warning, e.g. a broken
# reference or an undocumented public name, fails), Doxygen for the headers (docs/conf.py).
docs: install
	$(PY) -m sphinx -W --keep-going -q -b html -d build/docs/doctrees docs out/docs

ctest: system
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j $(JOBS)
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

pytest: install
	$(PY) -m pytest -q tests/python

# Every libFuzzer target (tests/fuzz) under ASan + UBSan, a fixed number of inputs each,
# then the hypothesis tests of every file format, up to 10,000 malformed documents each
# (hypothesis stops early when a format's generator has nothing new),
# benchmark style: inputs, seconds, inputs/s and (C ABI) the calls made. ctest runs each for
# a short fixed number of inputs. Seeds: tests/fuzz/corpus/<target>; the growing corpora
# stay in build/fuzz. Defaults: 10^7 frames; 3 x 10^5 C ABI inputs (about 50 calls each,
# > 10^7 calls); 10^6 replay files per image.
FUZZ_BUILD       ?= build/fuzz
FUZZ_FRAME_RUNS  ?= 10000000
FUZZ_C_ABI_RUNS  ?= 300000
FUZZ_REPLAY_RUNS ?= 1000000
FUZZ_TARGETS := frame_reader:$(FUZZ_FRAME_RUNS): c_abi:$(FUZZ_C_ABI_RUNS):c_abi \
                replay_fixed:$(FUZZ_REPLAY_RUNS):replay replay_float:$(FUZZ_REPLAY_RUNS):replay
fuzz: install
	cmake -S tests/fuzz -B $(FUZZ_BUILD) -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
	  -DCMAKE_BUILD_TYPE=Release
	cmake --build $(FUZZ_BUILD) -j $(JOBS)
	@for spec in $(FUZZ_TARGETS); do \
	  t=$${spec%%:*}; rest=$${spec#*:}; runs=$${rest%%:*}; seeds=$${rest#*:}; \
	  mkdir -p $(FUZZ_BUILD)/corpus_$$t; \
	  dirs="$(CURDIR)/$(FUZZ_BUILD)/corpus_$$t"; \
	  [ -n "$$seeds" ] && dirs="$$dirs $(CURDIR)/tests/fuzz/corpus/$$seeds"; \
	  (cd $(FUZZ_BUILD) && ./fuzz_$$t -runs=$$runs -seed=1 -print_final_stats=1 $$dirs) \
	    > $(FUZZ_BUILD)/$$t.log 2>&1 || { echo "fuzz_$$t: FINDING"; tail -40 $(FUZZ_BUILD)/$$t.log; exit 1; }; \
	  secs=$$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' $(FUZZ_BUILD)/$$t.log); \
	  [ "$$secs" -gt 0 ] 2>/dev/null || secs=1; \
	  calls=$$(sed -n 's/^c_abi_calls: //p' $(FUZZ_BUILD)/$$t.log | tail -1); \
	  echo "fuzz_$$t: $$runs inputs in $$secs s = $$((runs / secs)) inputs/s$${calls:+, $$calls C ABI calls}, no finding"; \
	done
	@CRANE_SERVO_HYPOTHESIS=long $(PY) -m pytest -q -p no:cacheprovider --hypothesis-show-statistics \
	  tests/python/test_file_formats_fuzz.py > $(FUZZ_BUILD)/hypothesis.log 2>&1 \
	  || { echo "hypothesis: FINDING"; tail -60 $(FUZZ_BUILD)/hypothesis.log; exit 1; }
	@echo "hypothesis, malformed files through the command line (CRANE_SERVO_HYPOTHESIS=long):"
	@grep -E "^tests/.*::|passing,|^[0-9]+ passed" $(FUZZ_BUILD)/hypothesis.log | sed 's/^ *- */  /'

test: ctest pytest

clean:
	rm -rf build out $(VENV)
