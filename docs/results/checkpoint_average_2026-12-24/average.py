"""The uniform average of N policy files of one run (stochastic weight averaging of its checkpoints):
    python docs/results/checkpoint_average_2026-12-24/average.py OUT.npz A.npz B.npz ...
Each file's observation normaliser is folded into its first layer exactly, (x - mean) / std @ W + b =
x @ (W / std) + (b - (mean / std) @ W), then the arrays are averaged; OUT's normaliser is the identity and its
header the last file's, with the files named under "average". All files must share layout and widths. NumPy only."""

import json
import sys

import numpy as np

from eval.policy import Policy


def folded(p: Policy) -> list[np.ndarray]:
    """[w0, b0, w1, b1, ...] with the normaliser in w0, b0."""
    arrays = [p.weights[0] / p.obs_std[:, None], p.biases[0] - (p.obs_mean / p.obs_std) @ p.weights[0]]
    for w, b in zip(p.weights[1:], p.biases[1:]):
        arrays += [w, b]
    return arrays


def main(out: str, *paths: str) -> None:
    policies = [Policy.load(p) for p in paths]
    first = policies[0]
    for p in policies[1:]:
        if p.header["obs_layout"] != first.header["obs_layout"] or [w.shape for w in p.weights] != [
            w.shape for w in first.weights
        ]:
            raise SystemExit("error: the policies differ in layout or layer widths")
    stacks = [folded(p) for p in policies]
    mean = [np.mean([s[i] for s in stacks], axis=0) for i in range(len(stacks[0]))]
    header = dict(policies[-1].header, name=f"average of {len(paths)} files", average={"files": list(paths)})
    arrays = {f"{'wb'[i % 2]}{i // 2}": m.astype(np.float32) for i, m in enumerate(mean)}
    n_in = first.weights[0].shape[0]
    arrays.update(
        obs_mean=np.zeros(n_in, np.float32), obs_std=np.ones(n_in, np.float32), header=np.array(json.dumps(header))
    )
    np.savez(out, **arrays)
    print(out)


if __name__ == "__main__":
    main(*sys.argv[1:])
