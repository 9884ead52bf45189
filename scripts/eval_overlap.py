"""How fast a run trained while its in-training evaluator ran, against while it did not, from its log.

An evaluation of the actor at env step N runs from the log's `{"evaluating": N}` line until its
`{"evaluated": N, ...}` line; the log lines written in between ran beside it. In a log without "evaluating" lines
(written before the trainer had them) it starts at the end of the chunk that ended at N, and one still running at
the log's end is counted as not running. Prints, for the chunks beside an
evaluation and for the others, how many log lines there were, the env steps they cover and the median and
quartiles of their logged env steps/s.

    python scripts/eval_overlap.py runs/grid/train.log [more logs]
"""

import json
import sys

import numpy as np


def log_records(lines: list[str]) -> list[dict]:
    """The JSON objects among a log's lines, in order."""
    records = []
    for line in lines:
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if isinstance(rec, dict):
            records.append(rec)
    return records


def split(lines: list[str]) -> dict[str, dict]:
    """{'beside', 'alone'} -> log lines, env steps, and the logged env steps/s's median and quartiles."""
    records = log_records(lines)
    announced = any("evaluating" in rec for rec in records)
    started = set() if announced else {int(rec["evaluated"]) for rec in records if "evaluated" in rec}
    rows, last_step, pending = [], 0, set()
    for rec in records:
        if "evaluating" in rec:
            pending.add(int(rec["evaluating"]))
        elif "evaluated" in rec:
            pending.discard(int(rec["evaluated"]))
        elif "sps" in rec and "env_steps" in rec:
            step = int(rec["env_steps"])
            rows.append((step - last_step, float(rec["sps"]), bool(pending)))
            pending |= {n for n in started if last_step < n <= step}  # inferred: submitted after this line's chunk
            last_step = step
    out = {}
    for name, flag in (("beside", True), ("alone", False)):
        sel = [(n, s) for n, s, b in rows if b == flag]
        sps = np.asarray([s for _, s in sel])
        out[name] = {
            "lines": len(sel),
            "env_steps": int(sum(n for n, _ in sel)),
            "sps_median": float(np.median(sps)) if len(sps) else None,
            "sps_quartiles": [float(q) for q in np.percentile(sps, [25, 75])] if len(sps) else None,
        }
    return out


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print("usage: python scripts/eval_overlap.py runs/NAME/train.log [more logs]", file=sys.stderr)
        sys.exit(2)
    for path in sys.argv[1:]:
        try:
            with open(path) as f:
                lines = f.read().splitlines()
        except (OSError, UnicodeDecodeError) as e:
            print(f"eval_overlap: cannot read {path}: {e}", file=sys.stderr)
            sys.exit(2)
        print(json.dumps({"log": path, **split(lines)}))
