# Two commands do all set-up on a fresh machine with only Python >= 3.11 and make:
#   make train   - creates .venv if missing, installs jaxstep, trains SAC (1024 MJX envs on a GPU, 32 CPU-twin envs otherwise)
#   make test    - same set-up, runs the test suite
# On a machine with an NVIDIA GPU (nvidia-smi works) the CUDA build of JAX is installed too.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
comma := ,
HAVE_GPU := $(shell nvidia-smi -L >/dev/null 2>&1 && echo 1)
EXTRAS := test$(if $(HAVE_GPU),$(comma)cuda)
STAMP := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))
# both: the course and nets of the shipped policy (flights of 1-4 steps, treads 0.25-0.35 m, 5-15 cm, body frame, pitched trunk, 2 x 256)
# GPU: the GPU run of docs/RESULTS.md, "The GPU recipe that keeps the learner fed" (1024 MJX envs, 256 updates of batch
#      512 per batched step, 12 minutes; unclipped goal, eq. 6 at the climb's rate, a trunk lowered on the flight)
# CPU: the recipe of the shipped policy on the CPU twin (docs/RESULTS.md, "A trunk that pitches with the stairs")
COURSE_ARGS := --flight-min 1 --flight-max 4 --tread-min 0.25 --tread-max 0.35 --obs-frame body --pitch-gain 0.7 --max-pitch 0.35 --hidden 256 --layers 2
GPU_TRAIN_ARGS := $(COURSE_ARGS) --goal-horizon 3 --stair-bonus rate --stand-drop 0.3 --num-envs 1024 --batch-size 512 --grad-updates-per-step 256 --min-replay 16384 --steps-per-chunk 4 --demo-steps 64 --checkpoint-minutes 2 --checkpoint-every 1000000 --num-timesteps 20000000 --max-minutes 12
CPU_TRAIN_ARGS := $(COURSE_ARGS) --backend cpu --num-envs 32 --batch-size 256 --grad-updates-per-step 8 --min-replay 1024 --steps-per-chunk 4 --demo-steps 128 --num-timesteps 260000
TRAIN_ARGS ?= $(if $(HAVE_GPU),$(GPU_TRAIN_ARGS),$(CPU_TRAIN_ARGS))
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
	$(BIN)/python -m train.sac $(TRAIN_ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest $(PYTEST_ARGS)

picture: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m models.picture --out docs/robot_stairs.png

clean:
	rm -rf $(VENV) *.egg-info
