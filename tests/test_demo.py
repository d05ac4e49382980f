"""`hdmesh demo` (what `make demo` runs) works end to end on the built-in samples."""

import json

from hdmesh.cli import main


def test_demo_runs_every_step(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "every decoded level equals the encoder's mesh" in text
    for name in ("coins2d", "torus3d"):
        summary = json.loads((out / name / "summary.json").read_text())
        assert len(summary["levels"]) >= 2
        assert (out / f"{name}.hdm").stat().st_size > 0
        assert (out / f"{name}_decoded" / "level_00.vtu").is_file()
    assert (out / "coins2d" / "levels.png").is_file()
    assert (out / "track" / "summary.json").is_file()
    # the demo never reads ../shared: its inputs are the generated samples
    assert (out / "samples" / "coins.png").is_file()
