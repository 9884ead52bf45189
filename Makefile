# Two commands do all set-up on a fresh machine with only Python >= 3.11 and make:
#   make train   - creates .venv if missing, installs jaxstep, trains SAC (4096 MJX envs on a GPU, 32 CPU-twin envs otherwise)
#   make test    - same set-up, runs the test suite
# On a machine with an NVIDIA GPU (nvidia-smi works) the CUDA build of JAX is installed too.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
comma := ,
HAVE_GPU := $(shell nvidia-smi -L >/dev/null 2>&1 && echo 1)
EXTRAS := test$(if $(HAVE_GPU),$(comma)cuda)
STAMP := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))
# GPU: 4096 MJX envs, updates of batch 8192 (see README); CPU: the recipe of the CPU study on the twin
# both: the course of the shipped policy (flights of 1-4 steps, treads 0.25-0.35 m, 5-15 cm, body frame, pitched trunk)
COURSE_ARGS := --flight-min 1 --flight-max 4 --tread-min 0.25 --tread-max 0.35 --demo-steps 128 --obs-frame body --pitch-gain 0.7 --max-pitch 0.35
GPU_TRAIN_ARGS := $(COURSE_ARGS) --num-envs 4096 --batch-size 8192 --grad-updates-per-step 12 --min-replay 32768 --checkpoint-every 1000000 --num-timesteps 20000000 --max-minutes 30
CPU_TRAIN_ARGS := $(COURSE_ARGS) --backend cpu --num-envs 32 --hidden 256 --layers 2 --batch-size 256 --grad-updates-per-step 8 --min-replay 1024 --steps-per-chunk 4 --num-timesteps 260000
TRAIN_ARGS ?= $(if $(HAVE_GPU),$(GPU_TRAIN_ARGS),$(CPU_TRAIN_ARGS))
PYTEST_ARGS ?=

.PHONY: train test install clean picture

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[$(EXTRAS)]'
	touch $@

train: $(STAMP)
	$(BIN)/python -m train.sac $(TRAIN_ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest $(PYTEST_ARGS)

picture: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m models.picture --out docs/robot_stairs.png

clean:
	rm -rf $(VENV) *.egg-info
