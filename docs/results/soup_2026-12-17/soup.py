"""The weight interpolation of two policy files of one lineage (a "model soup"):
    python docs/results/soup_2026-12-17/soup.py A.npz B.npz T OUT.npz
OUT's actor is (1 - T) A + T B, array by array, after each file's observation normaliser is folded into its
first layer exactly (x - mean) / std @ W + b = x @ (W / std) + (b - (mean / std) @ W); OUT's normaliser is
then the identity. Header (gait, policy input, layout) from A; both must share layout and widths. NumPy only."""

import json
import sys

import numpy as np

from eval.policy import Policy


def folded(p: Policy) -> list[np.ndarray]:
    """[w0, b0, w1, b1, ...] with the normaliser in w0, b0."""
    w0 = p.weights[0] / p.obs_std[:, None]
    b0 = p.biases[0] - (p.obs_mean / p.obs_std) @ p.weights[0]
    arrays = [w0, b0]
    for w, b in zip(p.weights[1:], p.biases[1:]):
        arrays += [w, b]
    return arrays


def main(a_path: str, b_path: str, t: str, out: str) -> None:
    a, b = Policy.load(a_path), Policy.load(b_path)
    t = float(t)
    if a.header["obs_layout"] != b.header["obs_layout"] or [w.shape for w in a.weights] != [w.shape for w in b.weights]:
        raise SystemExit("error: the two policies differ in layout or layer widths")
    if input_of(a) != input_of(b):
        raise SystemExit("error: the two policies read their observation in different frames")
    mixed = [(1 - t) * x + t * y for x, y in zip(folded(a), folded(b))]
    header = dict(a.header, name=f"soup {1 - t:g} x {a_path} + {t:g} x {b_path}",
                  soup={"a": a_path, "b": b_path, "t": t})  # train_config, env_steps: A's
    arrays = {f"{'wb'[i % 2]}{i // 2}": m.astype(np.float32) for i, m in enumerate(mixed)}
    n_in = a.weights[0].shape[0]
    arrays.update(obs_mean=np.zeros(n_in, np.float32), obs_std=np.ones(n_in, np.float32),
                  header=np.array(json.dumps(header)))
    np.savez(out, **arrays)
    print(out)


def input_of(p: Policy):
    return p.frame, p.goal_horizon, p.goal_rise, p.footholds


if __name__ == "__main__":
    main(*sys.argv[1:])
