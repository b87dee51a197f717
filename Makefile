# The two quick-start commands (see README.md), and the wheel:
#   make demo   install sphflow into .venv, run the 2D dam break and animate it (runs/dam-break)
#   make wheel  build the manylinux abi3 wheel into dist/ and test it in a fresh environment
#   make test   install the test dependencies and run the whole suite: formatting and lints
#               (cargo fmt, clippy with warnings as errors), cargo test, pytest, and the
#               bench scripts' smoke modes (make bench-smoke)
# Everything goes into a local virtual environment; nothing is installed system-wide.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
DEMO_OUT ?= runs/dam-break

.PHONY: demo test install install-test bench bench-smoke wheel

$(PY):
	$(PYTHON) -m venv $(VENV)

install: $(PY)
	$(PY) -m pip install --quiet .

install-test: $(PY)
	$(PY) -m pip install --quiet ".[test]"

demo: install
	$(VENV)/bin/sphflow run dam-break --out $(DEMO_OUT)
	$(VENV)/bin/sphflow render $(DEMO_OUT) --gif --dpi 60 --out $(DEMO_OUT)/dam_break.gif

# Formatting and lints first (they take seconds and fail fastest), then the tests.
# The second clippy call checks the PyO3 bindings, which the first one leaves out
# (they are behind the `python` feature); PYO3_PYTHON points PyO3 at the venv's
# interpreter, the one maturin builds for. pytest exits with 5 when it collects
# no tests: that is a failure here.
test: install-test
	cargo fmt --check
	cargo clippy --all-targets --release -- -D warnings
	PYO3_PYTHON=$(abspath $(PY)) cargo clippy --release --features python -- -D warnings
	cargo test --release
	cargo bench --no-run
	$(PY) -m pytest; status=$$?; \
	if [ $$status -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; \
	exit $$status
	$(BENCH_SMOKE)

# Each bench script's --smoke: its whole path at a tiny size, into a temporary
# directory (never benches/results/), then a check of what it wrote. Seconds each;
# peers.py and speed_accuracy.py run PySPH only where it is installed already.
# criterion_summary.py runs the bench binaries (`cargo bench --no-run` builds them).
BENCH_SCRIPTS := criterion_summary flux_interpolation peers probe_overhead scaling speed_accuracy sweep_overhead
BENCH_SMOKE = for script in $(BENCH_SCRIPTS); do $(PY) benches/$$script.py --smoke || exit 1; done

bench-smoke: install-test
	$(BENCH_SMOKE)

bench: install
	cargo bench

# A manylinux2014 abi3 wheel (one for every CPython >= 3.10) in dist/, built with
# zig as the cross linker (the ziglang package; no Docker), then installed into a
# fresh virtual environment that runs a short dam break, and its tags and
# extension checked (tests/test_wheel.py). Not part of `make test`: a second
# release build plus a fresh environment with VTK take minutes. maturin finds
# zig through the venv's python, hence the PATH.
WHEEL_FLAGS ?= --release --zig --compatibility manylinux2014
wheel: install-test
	$(PY) -m pip install --quiet "maturin>=1.7,<2" ziglang
	rm -f dist/sphflow-*.whl
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build $(WHEEL_FLAGS) --out dist
	$(PY) tests/wheel_install.py dist/sphflow-*.whl
	$(PY) -m pytest -q -p no:cacheprovider tests/test_wheel.py
	@ls -l dist/sphflow-*.whl
