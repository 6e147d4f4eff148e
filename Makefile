# The README's two commands: `make demo` and `make test`. Both run `make setup` first, which is
# idempotent: it only reinstalls when requirements.txt, setup.py, setup.cfg or package.xml changed.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.setup-stamp
# gown_head: the scenario the shipped model inserts reliably in simulation (see results/control/results.md);
# `make demo SCENARIO=scarf_head` runs another one.
SCENARIO ?= gown_head

.PHONY: setup demo test test-fast colcon-test bench clean-venv

setup: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml scripts/setup.sh scripts/debian_packages.sh \
		garment_insertion_ros/dynamics/csrc/sparse_attention.cpp
	bash scripts/setup.sh $(VENV)
	touch $(STAMP)

demo: setup
	$(VENV)/bin/garment-insertion demo --scenario $(SCENARIO)

# The tests also compare our MLS filter with PCL's pcl_mls_smoothing (Debian pcl-tools, about 20 s to
# install); the demo does not need it.
test: setup
	bash scripts/debian_packages.sh pcl-tools
	$(PY) -m pytest test

# The unit tests only: no processes, DDS or whole simulated episodes (the `integration` marker, pytest.ini),
# on two worker processes (a test module stays on one worker, with its module fixtures).
test-fast: setup
	$(PY) -m pytest test -m "not slow and not integration" -n 2 --dist loadfile

# colcon build (plain and --symlink-install) and colcon test of the installed package, in .colcon/ (a
# workspace built from the working tree's files): scripts/colcon_test.sh. Installs colcon into the venv.
colcon-test: setup
	bash scripts/colcon_test.sh $(VENV)

bench: setup
	$(VENV)/bin/garment-insertion bench all --json bench-results.json

clean-venv:
	rm -rf $(VENV)
