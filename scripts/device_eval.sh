#!/usr/bin/env bash
# CPU evaluations on the cores of a GPU machine without network access (16 on one H100 / H200 machine):
# any evaluation module, with its outputs under $OUT so that they come back. Carry `.whl` and the policy
# files it reads (e.g. runs/RUN/policies), e.g.
#   bash scripts/device_eval.sh eval.select --policies runs/sdF/policies/*.npz --episodes 10 \
#       --single-heights 0.05:0.15:0.01 --single-floor 0.95 --out "$OUT/select10.json" --progress false
#   bash scripts/device_eval.sh eval.table4 --policy runs/sdF/policy.npz --compare '' --json "$OUT/table4.json"
# The episodes are those of the same command here (same seeds and code); another CPU may round differently,
# so a chaotic episode can end otherwise: say which machine ran a figure.
set -u
# shellcheck source=scripts/device_env.sh
source scripts/device_env.sh
nproc > "$OUT/cores.txt"
exec timeout "${EVAL_LIMIT_S:-570}" python3 -m "$@"
