#!/usr/bin/env bash
# One detached job on a GPU machine without network access: train.sac for MINUTES on the GPU, then
# eval.select over its newest K exported policies on the machine's CPU cores (EPISODES per cell, the flight
# grid of the 27 flight cells and single stairs at every centimetre), so that one set of calls returns a trained and
# screened policy. Follow it with `bash scripts/device_train.sh follow NAME SECONDS`; the screen lands in
# runs/NAME/select.json, which device_train.sh returns inside NAME.tgz.
# Usage: bash scripts/gpu_train_select.sh NAME MINUTES FOLLOW_S "train.sac flags"
#        (env: K: policies screened, default 3; EPISODES: per cell, default 20; CKPT_MIN: minutes between
#         exported policies, default 2)
set -u
name=$1 minutes=$2 follow_s=$3 flags=$4
k=${K:-3} episodes=${EPISODES:-20} ckpt=${CKPT_MIN:-2}
job="python3 -m train.sac --out runs/$name --max-minutes $minutes --num-timesteps 1000000000000 --progress false \
--checkpoint-every 1000000000 --checkpoint-minutes $ckpt $flags; \
python3 -m eval.select --policies \$(ls runs/$name/policies/policy_*.npz | tail -n $k) --episodes $episodes \
--single-heights 0.05:0.15:0.01 --single-floor 0.95 --out runs/$name/select.json --progress false \
--workers \$(( \$(nproc) - 1 ))"
exec bash scripts/device_train.sh start "$name" "$follow_s" bash -c "$job"
