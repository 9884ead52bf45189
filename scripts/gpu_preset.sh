#!/usr/bin/env bash
# On a GPU machine without network access (wheels carried in .whl/, see scripts/device_env.sh): one detached
# job that profiles the default preset's learner against its MJX acting at 4096 envs (train.profile: the
# learner's share of a training step for a few batch / update counts), then trains the default preset for
# MINUTES. Follow it with `bash scripts/device_train.sh follow NAME SECONDS`.
# Usage: bash scripts/gpu_preset.sh NAME MINUTES FOLLOW_S ["more train.sac flags"]
set -u
name=$1 minutes=$2 follow_s=$3 flags=${4:-}
job="mkdir -p runs/$name; python3 -m train.profile --num-envs 1024,4096 --reps 2 \
--recipe 'u256b512=--grad-updates-per-step 256 --batch-size 512' \
--recipe 'u64b2048=--grad-updates-per-step 64 --batch-size 2048' \
--recipe 'u32b4096=--grad-updates-per-step 32 --batch-size 4096' --json runs/$name/profile.json; \
python3 -m train.sac --out runs/$name --max-minutes $minutes --progress false $flags"
exec bash scripts/device_train.sh start "$name" "$follow_s" bash -c "$job"
