"""eval.ship: the shipping rule's rows, their verdicts, and the command's exit status."""

from __future__ import annotations

import json

import pytest

from eval import ship


def test_the_rule_holds_every_row_and_its_targets():
    rows = {r.name: r for r in ship.rule()}
    assert list(rows) == ["table4", "singles", "flights", "long", "friction", "payload"]
    assert [c.height for c in rows["table4"].cells] == [0.07, 0.10, 0.13] and rows["table4"].floor == 0.99
    singles = rows["singles"]
    assert [round(100 * c.height) for c in singles.cells] == list(range(3, 18)) and singles.floor == 0.97
    assert all(c.stairs.n_stairs == 1 for c in rows["table4"].cells + singles.cells)
    flights = rows["flights"]
    assert len(flights.cells) == 27 and (flights.floor, flights.mean_floor) == (0.85, 0.95)
    assert {(c.stairs.n_stairs, c.stairs.tread, c.height) for c in flights.cells} == {
        (n, t, h) for n in (2, 3, 4) for t in (0.25, 0.3, 0.35) for h in (0.05, 0.10, 0.15)
    }
    assert {(c.stairs.n_stairs, c.height) for c in rows["long"].cells} == {
        (n, h) for n in (6, 10) for h in (0.05, 0.10, 0.15)
    }
    assert [(c.stairs.n_stairs, c.friction, c.payload) for c in rows["friction"].cells] == [
        (n, 0.6, 0.0) for n in (1, 2, 3, 4)
    ]
    assert [(c.stairs.n_stairs, c.friction, c.payload) for c in rows["payload"].cells] == [
        (n, None, 3.0) for n in (1, 2, 3, 4)
    ]
    # Table 4's heights are single stairs too: the two rows share their cells
    assert len({ship.cell_key(c) for r in (rows["table4"], singles) for c in r.cells}) == 15


def test_a_row_passes_on_its_lowest_cell_and_its_mean_and_compares_with_an_earlier_verdict():
    flights = next(r for r in ship.rule() if r.name == "flights")
    assert ship.judge(flights, [0.96] * 27)["passes"]
    assert not ship.judge(flights, [0.90] * 27)["passes"]  # every cell >= 85 %, the mean under 95 %
    assert not ship.judge(flights, [1.0] * 26 + [0.84])["passes"]  # one cell under 85 %
    earlier = ship.judge(flights, [0.97] * 27)
    assert ship.judge(flights, [0.97] * 27, earlier)["as_good"]
    assert not ship.judge(flights, [1.0] * 26 + [0.96], earlier)["as_good"]  # a better mean, a worse cell


def test_a_cell_is_named_by_its_course_and_physics_and_the_weakest_is_the_lowest():
    rows = {r.name: r for r in ship.rule()}
    named = {
        name: [ship.cell_text(c) for c in ship.judge(rows[name], [1.0] * len(rows[name].cells))["cells"]]
        for name in rows
    }
    assert named["singles"][:2] == ["3 cm", "4 cm"] and named["flights"][-1] == "4 x 15 cm, tread 0.35 m"
    assert named["friction"][2] == "3 x 10 cm, tread 0.3 m, friction 0.6"
    assert (
        named["payload"][0] == "10 cm, 3 kg payload" and named["payload"][1] == "2 x 10 cm, tread 0.3 m, 3 kg payload"
    )
    v = ship.judge(rows["long"], [1.0, 0.5, 0.9, 0.5, 1.0, 1.0])
    assert ship.cell_text(ship.weakest(v)) == "6 x 10 cm, tread 0.3 m" and ship.target_text(v) == "each >= 90 %"


def test_the_command_passes_the_shipped_policy_and_fails_a_worse_one_against_it(tmp_path, capsys):
    shipped = tmp_path / "shipped.json"
    args = ["--rows", "table4", "--episodes", "1", "--workers", "1", "--progress", "false"]
    assert ship.main([*args, "--json", str(shipped)]) == 0
    data = json.loads(shipped.read_text())
    assert data["passes"] and [v["row"] for v in data["rows"]] == ["table4"] and len(data["rows"][0]["cells"]) == 3
    capsys.readouterr()
    assert ship.main([*args, "--policy", "baseline", "--against", str(shipped)]) == 1
    assert "WORSE than --against" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--rows", "table4,stairs"], "--rows"),
        (["--episodes", "0"], "--episodes"),
        (["--against", "README.md"], "--against"),
        (["--policy", "nope.npz"], "nope.npz"),
    ],
)
def test_bad_flags_give_one_line_and_exit_2(argv, flag, capsys):
    assert ship.main([*argv, "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err


def test_ship_table_sets_files_side_by_side_and_marks_the_rows_that_pass(tmp_path, capsys):
    from tests.test_train import load_script

    ship_table = load_script("ship_table")
    flights = next(r for r in ship.rule() if r.name == "flights")
    table4 = next(r for r in ship.rule() if r.name == "table4")
    a = {"episodes": 100, "rows": [ship.judge(table4, [1.0] * 3), ship.judge(flights, [0.96] * 27)]}
    b = {"episodes": 20, "rows": [ship.judge(table4, [0.9, 1.0, 1.0])]}
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert ship_table.main([f"A={tmp_path / 'a.json'}", f"B={tmp_path / 'b.json'}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| row | target | A (100 eps): low / mean | B (20 eps): low / mean |"
    assert lines[2] == "| table4 | each >= 99 % | **100 / 100.0 %** | 90 / 96.7 % |"
    assert lines[3] == "| flights | each >= 85 %, mean >= 95 % | **96 / 96.0 %** | - |"
    assert ship_table.main(["A"]) == 2 and ship_table.main([f"A={tmp_path / 'none.json'}"]) == 2
    assert ship_table.main([f"A={tmp_path / 'a.json'}", f"A={tmp_path / 'b.json'}"]) == 2  # a column would be lost
