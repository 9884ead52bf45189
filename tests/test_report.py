"""eval.report: the result card's blocks rewritten from a tiny card, byte-identical on a rerun, --check, bad input."""

from __future__ import annotations

import csv
import json

import pytest

from eval import report, ship

SWEEP_FIELDS = [
    "policy",
    "height",
    "stairs",
    "tread",
    "friction",
    "payload",
    "pitch_gain",
    "max_pitch",
    "stand_height",
    "stand_drop",
    "edge_nz",
    "episodes",
    "success_rate",
    "falls",
    "mean_steps",
]


def _sweep_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SWEEP_FIELDS)
        for name, h, n, rate, falls in rows:
            steps = "" if rate == 0 else 63.0
            w.writerow([name, h, n, 0.3, 1.0, 0.0, 1.0, 0.5, 0.27, 0.3, 0.0, 10, rate, falls, steps])


@pytest.fixture
def site(tmp_path):
    """A card of five figures (two rows or cells each) and two markdown files, one in a subdirectory."""
    card = tmp_path / "card"
    card.mkdir()
    gait = {"pitch_gain": 1.0, "max_pitch": 0.5, "stand_height": 0.27, "stand_drop": 0.3}
    (card / "table4.json").write_text(
        json.dumps(
            [
                {"policy": p, "height": h, **gait, "episodes": 10, "success_rate": r, "falls": f, "mean_steps": 63.0}
                for p, h, r, f in [
                    ("sac", 0.07, 1.0, 0),
                    ("sac", 0.13, 0.9, 1),
                    ("baseline", 0.07, 1.0, 0),
                    ("baseline", 0.13, 0.1, 9),
                ]
            ]
        )
    )
    cells = [
        {"height": h, "stairs": n, "tread": t, "success_rate": r}
        for n, t, h, r in [(2, 0.25, 0.05, 1.0), (2, 0.3, 0.05, 0.8), (3, 0.25, 0.05, 0.5), (3, 0.3, 0.05, 0.9)]
    ]
    (card / "flights.json").write_text(
        json.dumps(
            {
                "episodes": 10,
                "seed": 0,
                "single_floor": 0.0,
                "single_heights": [],
                "best": "p.npz",
                "policies": [
                    {
                        "policy": "p.npz",
                        "mean_success": 0.8,
                        "by_stairs": {"2": 0.9, "3": 0.7},
                        "worst": {"height": 0.05, "stairs": 3, "tread": 0.25, "success_rate": 0.5},
                        "cells": cells,
                    }
                ],
            }
        )
    )
    _sweep_csv(
        card / "sweep.csv",
        [
            ("sac", 0.05, 1, 1.0, 0),
            ("sac", 0.19, 1, 0.0, 4),
            ("baseline", 0.05, 1, 1.0, 0),
            ("baseline", 0.19, 1, 0.0, 10),
        ],
    )
    _sweep_csv(card / "long.csv", [("sac", 0.10, 6, 0.7, 3), ("sac", 0.10, 8, 0.0, 10)])
    _sweep_csv(card / "long_h.csv", [("sac_h1.5", 0.10, 6, 0.9, 1), ("sac_h1.5", 0.10, 8, 0.8, 2)])
    rows = {r.name: r for r in ship.rule()}
    verdicts = [ship.judge(rows["table4"], [1.0] * 3), ship.judge(rows["flights"], [1.0] * 26 + [0.84])]
    (card / "ship.json").write_text(json.dumps({"policy": "models/p.npz", "episodes": 10, "rows": verdicts}))
    figs = {
        "ship": ["ship.json"],
        "table4": ["table4.json"],
        "flights": ["flights.json"],
        "sweep": ["sweep.csv"],
        "long": ["long.csv", "long_h.csv"],
    }
    (card / "card.json").write_text(
        json.dumps(
            {
                "policy": "models/p.npz",
                "figures": {
                    k: {
                        "title": k,
                        "files": v,
                        "source": [f"src/{f}" for f in v],
                        "command": f"python -m {k}",
                        "run": "CPU",
                    }
                    for k, v in figs.items()
                },
            }
        )
    )
    readme = tmp_path / "README.md"
    readme.write_text(
        "# x\n\n<!-- report:table4 -->\nold\n<!-- /report:table4 -->\n\ntext\n\n"
        "<!-- report:flights -->\n<!-- /report:flights -->\n"
    )
    (tmp_path / "docs").mkdir()
    results = tmp_path / "docs" / "RESULTS.md"
    results.write_text("# r\n\n<!-- report:card -->\n<!-- /report:card -->\nend\n")
    return card, readme, results


def _run(card, readme, results, *extra):
    return report.main(["--card", str(card), "--readme", str(readme), "--results", str(results), *extra])


def test_blocks_are_rewritten_byte_identical_on_a_rerun_and_checked(site, capsys):
    card, readme, results = site
    assert _run(card, readme, results) == 0
    text, res = readme.read_text(), results.read_text()
    assert "old" not in text
    assert text.startswith("# x\n\n<!-- report:table4 -->\n| policy | 7 cm | 13 cm | falls | mean stable")
    assert "| **shipped SAC (`models/p.npz`)** | **100 %** | **90 %** | 1 of 20 | 63.0 / 63.0 |" in text
    assert "| paper (Table 4" in text and "| 98 % | 65 % |" in text
    assert "| 3 | 50 % | 90 % |" in text and "Mean **80.0 %** over the 4 cells" in text
    assert "](card/flights.png)" in text and "\ntext\n" in text  # links relative to the file; prose kept
    for piece in (
        "fixed crawl (`baseline`), on the policy's gait",
        "| 100 | 0 | 4 of 20 |",
        "goal read within 1.5 m",
        "](../card/sweep.png)",
        "### long\n",
        "(copied from `src/long.csv`, `src/long_h.csv`)",
        "| table4 | each >= 99 % | 100 / 100.0 % | 7 cm: 100 % | **passes** |",
        "| flights | each >= 85 %, mean >= 95 % | 84 / 99.4 % | 4 x 15 cm, tread 0.35 m: 84 % | fails |",
        "1 of 2 rows pass.",
        "\nend\n",
    ):
        assert piece in res
    assert all((card / f).stat().st_size > 0 for f in ("flights.png", "sweep.png", "long.png"))
    assert _run(card, readme, results) == 0
    assert (readme.read_text(), results.read_text()) == (text, res)
    assert _run(card, readme, results, "--check") == 0
    capsys.readouterr()

    readme.write_text(text.replace("| **90 %** |", "| **95 %** |"))
    assert _run(card, readme, results, "--check") == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "table4" in err and "flights" not in err
    assert _run(card, readme, results) == 0 and readme.read_text() == text
    assert _run(card, readme, results, "--check") == 0


def test_a_file_without_markers_is_left_alone(site):
    card, readme, results = site
    readme.write_text("# no blocks here\n")
    assert _run(card, readme, results) == 0 and readme.read_text() == "# no blocks here\n"


@pytest.mark.parametrize(
    "case",
    [
        "no card",
        "bad json",
        "no manifest",
        "unclosed",
        "stray close",
        "nested",
        "unknown block",
        "figure not in card",
        "no markdown",
    ],
)
def test_bad_input_is_one_line_and_exit_2(site, case, capsys):
    card, readme, results = site
    if case == "no card":
        card = card.parent / "nowhere"
    elif case == "bad json":
        (card / "table4.json").write_text("[{")
    elif case == "no manifest":
        (card / "card.json").unlink()
    elif case == "figure not in card":
        manifest = json.loads((card / "card.json").read_text())
        del manifest["figures"]["flights"]
        (card / "card.json").write_text(json.dumps(manifest))
    elif case == "no markdown":
        readme = readme.parent / "MISSING.md"
    else:
        readme.write_text(
            {
                "unclosed": "<!-- report:table4 -->\n",
                "stray close": "<!-- /report:table4 -->\n",
                "nested": "<!-- report:table4 -->\n<!-- report:sweep -->\n<!-- /report:sweep -->\n"
                "<!-- /report:table4 -->\n",
                "unknown block": "<!-- report:nothing -->\n<!-- /report:nothing -->\n",
            }[case]
        )
    before = readme.read_text() if readme.exists() else None
    assert _run(card, readme, results) == 2
    assert _run(card, readme, results, "--check") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("error: ") for line in err)
    assert (readme.read_text() if readme.exists() else None) == before
