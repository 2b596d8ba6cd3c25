import json

from hitl_study.cli import main


def test_tasks_lists_the_three_tasks(capsys):
    assert main(["tasks"]) == 0
    out = capsys.readouterr().out
    for name in ("unstack", "screwdriver", "shape_match"):
        assert name in out


def test_tasks_preview_writes_png_and_json(tmp_path, capsys):
    out = tmp_path / "scene.png"
    assert main(["tasks", "preview", "screwdriver", "--seed", "3", "--region", "ood", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(out.with_suffix(".json").read_text())
    assert data["task"] == "screwdriver" and data["seed"] == 3 and data["region"] == "ood"
    assert set(data["layout"]) == {"screwdriver", "cylinder"}
    assert data["plan"][0]["phase"] == "approach"


def test_tasks_preview_bad_input_is_one_line(tmp_path, capsys):
    assert main(["tasks", "preview", "unstack", "--region", "moon", "--out", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "moon" in err and "\n" not in err
    assert main(["tasks", "preview", "juggling", "--out", str(tmp_path / "a.png")]) == 2
    assert "juggling" in capsys.readouterr().err
    assert main(["tasks", "preview", "unstack", "--out", str(tmp_path / "a.jpg")]) == 2
