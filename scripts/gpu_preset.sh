#!/usr/bin/env bash
# On a GPU machine without network access (wheels carried in .whl/, see scripts/device_env.sh): one detached
# job that (1) profiles the default preset's learner against its MJX acting at NUM_ENVS envs (train.profile)
# for three batch sizes, (2) picks the batch that allows the most updates per batched step with the learner at
# or under a quarter of a training step (scripts/pick_updates.py best), and (3) trains the default preset with
# them for MINUTES. docs/RESULTS.md ("On a GPU the learner must be fed") has what recipes with fewer updates
# per env step than the CPU's learnt.
# Follow it with `bash scripts/device_train.sh follow NAME SECONDS`.
# Usage: bash scripts/gpu_preset.sh NAME MINUTES FOLLOW_S ["more train.sac flags"]   (env: NUM_ENVS, default 4096)
set -u
name=$1 minutes=$2 follow_s=$3 flags=${4:-}
n=${NUM_ENVS:-4096}
job="mkdir -p runs/$name; python3 -m train.profile --num-envs $n --reps 2 \
--recipe 'b512=--grad-updates-per-step 32 --batch-size 512' \
--recipe 'b2048=--grad-updates-per-step 16 --batch-size 2048' \
--recipe 'b8192=--grad-updates-per-step 8 --batch-size 8192' --json runs/$name/profile.json; \
read batch updates < <(python3 scripts/pick_updates.py runs/$name/profile.json best $n 0.25); \
echo \"picked batch \$batch, updates \$updates\"; \
python3 -m train.sac --out runs/$name --max-minutes $minutes --progress false --num-envs $n \
--batch-size \$batch --grad-updates-per-step \$updates $flags"
exec bash scripts/device_train.sh start "$name" "$follow_s" bash -c "$job"
