#!/usr/bin/env bash
# An A/B on a GPU machine without network access in one detached job: train.sac with the common flags
# plus flags A for MINUTES, then the same with flags B, then eval.select over the newest exported policy of
# each on the machine's CPU cores (EPISODES per cell: the 27 flight cells and single stairs at every
# centimetre). Follow it with `bash scripts/device_train.sh follow NAME SECONDS`; both runs' small files
# (episodes.json, summary.json, their final policy.npz) and the screen (select.json) return in NAME.tgz.
# Usage: bash scripts/gpu_ab.sh NAME MINUTES FOLLOW_S "common flags" "flags A" "flags B"
#        (env: EPISODES per cell, default 10; CKPT_MIN: minutes between exported policies, default 2)
set -u
name=$1 minutes=$2 follow_s=$3 common=$4 flags_a=$5 flags_b=$6
episodes=${EPISODES:-10} ckpt=${CKPT_MIN:-2}
train="python3 -m train.sac --max-minutes $minutes --num-timesteps 1000000000000 --progress false \
--checkpoint-every 1000000000 --checkpoint-minutes $ckpt $common"
job="$train --out runs/$name/A $flags_a; $train --out runs/$name/B $flags_b; \
python3 -m eval.select --policies \$(ls runs/$name/A/policies/policy_*.npz | tail -n 1) \
\$(ls runs/$name/B/policies/policy_*.npz | tail -n 1) --episodes $episodes \
--single-heights 0.05:0.15:0.01 --single-floor 0.95 --out runs/$name/select.json --progress false \
--workers \$(( \$(nproc) - 1 ))"
exec bash scripts/device_train.sh start "$name" "$follow_s" bash -c "$job"
