R="--init-alpha 0.01 --critic-layer-norm true"
exec .venv/bin/python -m train.study --out runs/study --minutes 15 --seeds 0 --eval-episodes 20 --workers 2 \
  --base "--backend cpu --num-envs 32 --hidden 256 --layers 2 --batch-size 256 --grad-updates-per-step 8 --min-replay 1024 --steps-per-chunk 4" \
  --variant "fifo-edge=$R --demo-steps 64 --demo-policies edge-aware --demo-ratio 0 --r-fall -0.3" \
  --variant "fifo-edge-fall3=$R --demo-steps 64 --demo-policies edge-aware --demo-ratio 0 --r-fall -3" \
  --variant "buffer25-both=$R --demo-steps 64 --demo-policies baseline,edge-aware --demo-ratio 0.25 --r-fall -0.3" \
  --variant "fifo-both=$R --demo-steps 64 --demo-policies baseline,edge-aware --demo-ratio 0 --r-fall -0.3" \
  --variant "alpha-ln=$R --demo-steps 0 --r-fall -0.3" \
  --variant "brax=--init-alpha 1 --critic-layer-norm false --demo-steps 0 --r-fall -0.3"
