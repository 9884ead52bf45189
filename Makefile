# Two commands do all set-up on a fresh machine with only Python >= 3.11 and make:
#   make train   - creates .venv if missing, installs jaxstep, trains the default preset (train/presets.py: MJX envs
#                  on a GPU, the CPU twin otherwise); `make train ARGS="--preset grid --seed 1"` passes flags on
#   make test    - same set-up, runs the linter, the formatter's check and the test suite
# On a machine with an NVIDIA GPU (nvidia-smi works) the CUDA build of JAX is installed too.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
comma := ,
HAVE_GPU := $(shell nvidia-smi -L >/dev/null 2>&1 && echo 1)
EXTRAS := test$(if $(HAVE_GPU),$(comma)cuda)
STAMP := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))
# two pytest-xdist workers (CI has 2 cores), each test file in one worker so that its module fixtures build once
PYTEST_ARGS ?= -n 2 --dist loadfile

.PHONY: train test install clean picture

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[$(EXTRAS)]'
	touch $@

train: $(STAMP)
	$(BIN)/python -m train.sac $(ARGS)

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest $(PYTEST_ARGS)
	$(BIN)/python -m eval.report --check

picture: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m models.picture --out docs/robot_stairs.png

clean:
	rm -rf $(VENV) *.egg-info
