"""``drinklib figures`` in its smoke setting: every PNG exists, decodes, and is indexed."""

from __future__ import annotations

import pytest

from drinklib.cli import main
from drinklib.errors import DataError
from drinklib.app.figures import png_size

EXPECTED = ("fig1_human_space", "fig1_robot_space", "fig1_speed", "fig2_architecture",
            "fig3_gnn_vs_joint_space", "results_table")


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_figures_command_smoke(tmp_path, capsys):
    out = tmp_path / "figures"
    assert main(["figures", "--out", str(out), "--smoke", "--work", str(tmp_path / "work")]) == 0
    index = (out / "README.md").read_text()
    for stem in EXPECTED:
        png, html = out / f"{stem}.png", out / f"{stem}.html"
        width, height = png_size(png)
        assert width >= 400 and height >= 200, (stem, width, height)
        assert png.stat().st_size > 5_000
        assert 'src="plotly.min.js"' in html.read_text()   # the shared offline bundle
        row = next(line for line in index.splitlines() if f"`{stem}.png`" in line)
        assert "SYNTHETIC" in row and "drinklib figures" in row
    assert sorted(p.stem for p in out.glob("*.png")) == sorted(EXPECTED)
    assert (out / "plotly.min.js").stat().st_size > 1_000_000
    meshcat_page = (out / "ur5e_drinking_meshcat.html").read_text()
    assert "<html" in meshcat_page.lower() and len(meshcat_page) > 100_000
    assert "`ur5e_drinking_meshcat.html`" in index
    assert "smoke setting" in index
    printed = capsys.readouterr().out
    assert "6 figures" in printed


def test_figures_command_needs_run_and_data_together(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path), "--run", str(tmp_path)]) == 2
    assert "--run and --data together" in capsys.readouterr().out


def test_png_size_rejects_a_non_png(tmp_path):
    bad = tmp_path / "x.png"
    bad.write_bytes(b"GIF89a" + bytes(30))
    with pytest.raises(DataError, match=r"x\.png: not a PNG"):
        png_size(bad)
