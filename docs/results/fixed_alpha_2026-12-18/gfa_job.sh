#!/usr/bin/env bash
# Device job: the shipped policy fine-tuned on MJX (1024 envs, the GPU recipe's learner) with the BC anchor and alpha fixed at 0.005
# The CPU run grS showed a fixed alpha stable where the automatic one climbed; then a 10-episode screen of its 2 newest exported policies on the machine's cores.
C="--flight-min 1 --flight-max 4 --tread-min 0.25 --tread-max 0.35 --obs-frame body --pitch-gain 1.0 --max-pitch 0.5 --goal-horizon 3 --goal-rise 0.0 --stand-drop 0.3 --stair-bonus rate --hidden 256 --layers 2 --focus-share 0.35 --focus-height-min 0.10 --focus-flight-min 3 --focus-tread-min 0.25"
F="--init-policy models/sac_policy.npz --edge-nz 0.9 --actor-hold 8000 --bc-weight 30 --fixed-alpha 0.005 --learning-rate 1e-4"
G="--backend mjx --num-envs 1024 --batch-size 512 --grad-updates-per-step 256 --min-replay 16384 --steps-per-chunk 4 --demo-steps 64"
K=2 EPISODES=10 CKPT_MIN=2 exec bash scripts/gpu_train_select.sh gfa "${MIN:-8}" "${FOLLOW:-545}" "$C $F $G"
