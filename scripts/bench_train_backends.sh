#!/usr/bin/env bash
# Training throughput of `train.sac --backend mjx` against `--backend cpu` on this machine, one after the
# other in one run, with the same nets and flags (the CPU path against the physics' speed).
# Three runs: mjx, cpu (the twin, learner overlapped with the workers: --overlap true, the default) and
# cpu_serial (--overlap false). Each trains for MINUTES of wall time from a fresh start; the figure is summary.json's
# env_steps_per_s, the steady rate after the first chunk (which compiles). Writes OUT/backends.json.
# Usage: bash scripts/bench_train_backends.sh [MINUTES] [OUT]     (env: FLAGS overrides the shared flags)
set -eu
minutes=${1:-4}
out=${2:-runs/bench_backends}
flags=${FLAGS:---num-envs 32 --hidden 256 --layers 2 --batch-size 256 --grad-updates-per-step 8 --min-replay 1024 --steps-per-chunk 4}
py=${PYTHON:-python}
rm -rf "$out" && mkdir -p "$out"
for run in mjx:--backend=mjx cpu:--backend=cpu cpu_serial:--backend=cpu:--overlap=false; do
  name=${run%%:*} args=${run#*:}
  JAX_PLATFORMS=cpu $py -m train.sac ${args//:/ } $flags --max-minutes "$minutes" \
    --num-timesteps 1000000000000 --checkpoint-minutes 0 --checkpoint-every 1000000000 --progress false \
    --out "$out/$name" > "$out/$name.log" 2>&1
done
$py - "$out" "$minutes" "$flags" <<'EOF'
import json, sys
from pathlib import Path
out, minutes, flags = Path(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
rows = {b: json.loads((out / b / "summary.json").read_text()) for b in ("mjx", "cpu", "cpu_serial")}
res = {"minutes": minutes, "flags": flags,
       **{b: {k: s[k] for k in ("env_steps", "env_steps_per_s", "gradient_steps", "episodes")} for b, s in rows.items()},
       "speed_up": rows["cpu"]["env_steps_per_s"] / rows["mjx"]["env_steps_per_s"],
       "speed_up_serial": rows["cpu_serial"]["env_steps_per_s"] / rows["mjx"]["env_steps_per_s"]}
(out / "backends.json").write_text(json.dumps(res, indent=1))
print(json.dumps(res, indent=1))
EOF
