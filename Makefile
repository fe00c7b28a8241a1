# Two commands do everything on a fresh Debian machine: `make demo` and `make test`.
VENV      ?= .venv
PYTHON    ?= python3
BUILD     ?= build/cpp
JOBS      ?= $(shell nproc 2>/dev/null || echo 2)
PY        := $(VENV)/bin/python
CLI       := $(VENV)/bin/crane-servo
SOURCES   := $(shell find python include src cmake firmware_sim -type f -not -name '*.pyc' 2>/dev/null) \
             CMakeLists.txt pyproject.toml

.PHONY: all demo test ctest pytest system install bench clean

all: test

system:
	@scripts/install_system_packages.sh

# The package (and with it the C library, built by scikit-build-core) in a virtual environment.
$(VENV)/.installed: $(SOURCES) | system
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet '.[test]'
	@touch $@

install: $(VENV)/.installed

demo: install
	$(CLI) paper --out out/paper

bench: install
	$(CLI) bench

ctest: system
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j $(JOBS)
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

pytest: install
	$(PY) -m pytest -q tests/python

test: ctest pytest

clean:
	rm -rf build out $(VENV)
