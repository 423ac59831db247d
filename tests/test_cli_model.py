"""``osor model``: tables, JSON, inverse values, plots and bad input."""

import json

import pytest

from osor_cli.main import main


def test_whole_hand_table(capsys):
    assert main(["model", "--pressures=-50:140:95"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("pressurised: all chambers")
    assert [line.split()[0] for line in lines[2:]] == ["-50.0", "45.0", "140.0"]


def test_json_forward_for_one_chamber_shows_its_finger(capsys):
    assert main(["model", "--joint", "index_distal", "--pressures", "0:100:100", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["joints"] == ["index_proximal", "index_distal"]
    rest, loaded = data["rows"]
    assert rest["angle_deg"] == [45.0, 45.0]
    # Distal-only pressurisation bends the proximal joint too (ventilation-chamber coupling).
    assert loaded["angle_deg"][1] - 45 == pytest.approx(47.578, abs=0.01)
    assert loaded["angle_deg"][0] - 45 == pytest.approx(23.79, abs=0.01)


def test_inverse_values_round_trip_and_flag_impossible_angles(capsys):
    assert main(["model", "--joint", "right_palm", "--angles", "0,10,80", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rows[0]["pressure_kpa"][0] > 0  # the right palm rests at -5.5 deg
    assert rows[2]["pressure_kpa"][0] == float("inf")  # beyond the palm's bracket


def test_plot_writes_a_png(tmp_path):
    path = tmp_path / "curves.png"
    assert main(["model", "--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["model", "--joint", "elbow"], "unknown joint 'elbow'"),
        (["model", "--angles", "10"], "--angles needs --joint"),
        (["model", "--pressures", "a:b"], "expected LOW:HIGH:STEP"),
        (["model", "--joint", "index_distal", "--angles", "x"], "expected degrees"),
    ],
)
def test_bad_arguments_are_explained(capsys, args, message):
    assert main(args) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "args",
    [["model", "--plot"], ["gestures", "--gallery"], ["calibrate", "run.mcap", "--output"],
     ["calibrate", "--actuators", "--output"]],
)  # fmt: skip
def test_an_output_in_a_missing_folder_is_refused_before_the_work(tmp_path, capsys, args):
    missing = tmp_path / "no_such_folder" / "out.png"
    assert main([*args, str(missing)]) == 1
    assert f"cannot write {missing}: no folder {missing.parent}" in capsys.readouterr().err
