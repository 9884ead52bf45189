#!/usr/bin/env bash
# A long job on a GPU machine without network access that outlives a 10-minute command limit.
#
#   bash scripts/device_train.sh start RUN FOLLOW_S COMMAND...
#       installs the carried wheels (.whl/), starts COMMAND in a process group of its own (setsid, so it survives
#       the call) with its log in runs/RUN.log, and follows it for FOLLOW_S seconds
#   bash scripts/device_train.sh follow RUN FOLLOW_S
#       follows the same job for up to FOLLOW_S seconds more
#
# Examples (run the `follow` command straight after the `start` one returns):
#   bash scripts/device_train.sh start gpu 555 python3 -m train.sac --out runs/gpu --num-envs 4096 --max-minutes 14
#   bash scripts/device_train.sh start peer 555 python3 -m eval.peer --concurrent --minutes 14 --out runs/peer ...
#
# On return, copies into $OUT the job's log, the exported policy (runs/RUN/policy.npz or
# runs/RUN/jaxstep/policy.npz) and RUN.tgz: every small file of runs/RUN (json, png, logs, the exported
# policy, best_policy.npz and each file the in-training evaluator scored, evals/policy_*.npz; no
# checkpoints) and RUN_policies.tgz: the newest checkpoints' policies (runs/RUN/policies/) that fit in
# 15 MB (a returned file's limit is 16 MiB).
set -u
cmd=$1 run=$2 follow_s=$3
shift 3
dir=runs/$run
# shellcheck source=scripts/device_env.sh
source scripts/device_env.sh
mkdir -p "$dir"
if [ "$cmd" = start ]; then
  nvidia-smi -L > "$dir/device.txt"
  setsid "$@" > "runs/$run.log" 2>&1 < /dev/null &
  echo $! > "runs/$run.pid"
fi
t0=$(date +%s)
while kill -0 "$(cat "runs/$run.pid")" 2>/dev/null && [ $(( $(date +%s) - t0 )) -lt "$follow_s" ]; do
  sleep 5
done
tail -n 30 "runs/$run.log"
cp "runs/$run.log" "$OUT/"
for p in "$dir/policy.npz" "$dir/jaxstep/policy.npz"; do
  [ -f "$p" ] && [ ! -f "$OUT/policy.npz" ] && cp "$p" "$OUT/"
done
(cd runs && find "$run" -path '*/checkpoints' -prune -o -path '*/tb' -prune -o -type f \
   -path '*/policies' -prune -o \( -name '*.json' -o -name '*.png' -o -name '*.log' -o -name '*.txt' -o -name policy.npz -o -name best_policy.npz \
   -o -path '*/evals/policy_*.npz' \) \
   -print | tar czf "$OUT/$run.tgz" -T -)
if [ -d "$dir/policies" ]; then
  kept=() total=0
  for f in $(cd runs && ls -t "$run"/policies/policy_*.npz); do  # newest first, while they fit
    total=$(( total + $(stat -c %s "runs/$f") ))
    [ "$total" -gt 15000000 ] && break
    kept+=("$f")
  done
  [ ${#kept[@]} -gt 0 ] && tar czf "$OUT/${run}_policies.tgz" -C runs "${kept[@]}"
fi
if kill -0 "$(cat "runs/$run.pid")" 2>/dev/null; then echo "STILL RUNNING"; else echo "FINISHED"; fi
