"""The entropy SAC's automatic alpha steers by, for policy files: Brax's estimate -E[log pi(a|s)] of the
tanh-squashed Gaussian (log-prob of the pre-tanh sample minus log(1 - tanh^2)), against Brax's target
-0.5 x action size, on states drawn from each file's own observation statistics (N(mean, (k std)^2)).
    python entropy.py POLICY.npz ...          (numpy only)"""
import sys

import numpy as np

K = 0.5  # states within half a standard deviation of the normaliser's mean
rng = np.random.default_rng(0)


def outputs(p, x):
    h = (x - p["obs_mean"]) / p["obs_std"]
    for i in range(3):
        h = h @ p[f"w{i}"] + p[f"b{i}"]
        h = np.maximum(h, 0) if i < 2 else h
    return h


for path in sys.argv[1:]:
    p = np.load(path)
    n = p["w2"].shape[1] // 2
    x = p["obs_mean"] + K * p["obs_std"] * rng.normal(size=(4000, p["obs_mean"].shape[0]))
    o = outputs(p, x)
    loc, scale = o[:, :n], np.log1p(np.exp(o[:, n:])) + 0.001  # Brax's NormalTanhDistribution
    u = loc + scale * rng.normal(size=loc.shape)
    logp = (-0.5 * ((u - loc) / scale) ** 2 - np.log(scale) - 0.5 * np.log(2 * np.pi)
            - (2 * (np.log(2) - u - np.log1p(np.exp(-2 * u)))))  # Brax's tanh bijector log-det
    per_dim = -logp.mean(0)
    print(f"{path}: entropy estimate {per_dim.sum():+.2f} nats (target {-0.5 * n:+.1f}); by action "
          + " ".join(f"{v:+.2f}" for v in per_dim) + "; pre-tanh scale " + " ".join(f"{v:.2f}" for v in scale.mean(0))
          + "; |mean action| " + " ".join(f"{v:.2f}" for v in np.abs(np.tanh(loc)).mean(0)))
