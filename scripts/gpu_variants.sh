#!/usr/bin/env bash
# Two or more train.sac variants side by side on one GPU of a machine without network access, each its own
# process with a share of the GPU memory, detached (scripts/device_train.sh) so that later calls follow
# them:  bash scripts/device_train.sh follow LAST_NAME 560; bash scripts/device_train.sh follow NAME 0 ...
# Each run writes runs/NAME (checkpoints and the exported policy every CKPT_MIN minutes).
# Usage: bash scripts/gpu_variants.sh MINUTES "NAME=extra flags" ["NAME=extra flags" ...]
#        (env: COMMON: the flags every variant shares; MEM: each process's GPU memory fraction;
#         FOLLOW_UNTIL_S: when this call stops following, in seconds from its start)
set -u
minutes=$1
shift
common=${COMMON:---num-envs 2048 --batch-size 8192 --grad-updates-per-step 32 --min-replay 32768 --steps-per-chunk 4}
export XLA_PYTHON_CLIENT_MEM_FRACTION=${MEM:-$(python3 -c "print(round(0.9 / $#, 2))")}
names=()
for v in "$@"; do
  name=${v%%=*} flags=${v#*=}
  names+=("$name")
  follow=0
  [ "$v" = "${!#}" ] && follow=$(( ${FOLLOW_UNTIL_S:-575} - SECONDS ))
  # shellcheck disable=SC2086
  bash scripts/device_train.sh start "$name" "$follow" python3 -m train.sac --out "runs/$name" --max-minutes "$minutes" \
    --num-timesteps 1000000000000 --progress false --checkpoint-every 1000000000 --checkpoint-minutes "${CKPT_MIN:-3}" \
    $common $flags
done
echo "variants: ${names[*]}"
