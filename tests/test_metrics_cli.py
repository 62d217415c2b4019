"""``drinklib metrics``: any t,x,y,z CSV -> strict JSON of the human-likeness metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest
from drinklib.cli import main


def _strict(text: str) -> dict:
    def refuse(constant):
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def test_minimum_jerk_reach_csv(tmp_path, capsys):
    t = np.linspace(0.0, 1.0, 101)
    tau = t / t[-1]
    x = 0.3 * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    csv = tmp_path / "reach.csv"
    rows = "\n".join(f"{a:.6f},{b:.9f},0,0" for a, b in zip(t, x))
    csv.write_text("t,x,y,z\n" + rows + "\n")
    out = tmp_path / "m.json"
    assert main(["metrics", "--traj", str(csv), "--json", str(out)]) == 0
    metrics = _strict(out.read_text())["metrics"]
    assert metrics["peak_speed_m_s"] == pytest.approx(1.875 * 0.3, rel=1e-3)
    assert metrics["n_speed_peaks"] == 1
    assert metrics["sparc"] == pytest.approx(-1.40, abs=0.02)
    # metrics of an out-and-back path are undefined for this one-way reach: null, not NaN
    assert any(v is None for v in metrics.values())
    assert _strict(capsys.readouterr().out) == _strict(out.read_text())


def test_bad_csv_names_the_row(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("t,x,y,z\n0,0,0,0\n0.01,0,zero,0\n0.02,0,0,0\n0.03,0,0,0\n0.04,0,0,0\n")
    assert main(["metrics", "--traj", str(csv)]) == 2
    err = capsys.readouterr().err
    assert str(csv) in err and "row 3" in err


def test_metrics_json_onto_a_directory_or_under_a_file_is_one_line(tmp_path, capsys):
    t = np.arange(100) / 100.0
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z\n" + "".join(f"{a:.2f},{0.1 * a},0,0.3\n" for a in t))
    (tmp_path / "a_file").write_text("keep")
    for out, message in (
        (tmp_path, "is a directory; expected a file path to write"),
        (tmp_path / "a_file" / "m.json", "is a file; expected a folder to write"),
    ):
        capsys.readouterr()
        assert main(["metrics", "--traj", str(path), "--json", str(out)]) == 4
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err and ".tmp" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "path.csv"]


def _min_jerk_csv(path, t):
    tau = (t - t[0]) / (t[-1] - t[0])
    x = 0.3 * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    path.write_text("t,x,y,z\n" + "".join(f"{a:.6f},{b:.9f},0,0.2\n" for a, b in zip(t, x)))
    return path


def test_uneven_time_steps_are_resampled_and_give_the_uniform_paths_metrics(tmp_path, capsys):
    # The same minimum-jerk reach sampled uniformly and with steps from 5 to 15 ms (as a retimed
    # robot export has): the metrics agree, and the JSON says it resampled.
    uniform = np.linspace(0.0, 1.0, 101)
    steps = np.random.default_rng(0).uniform(0.005, 0.015, 400)
    uneven = np.concatenate([[0.0], np.cumsum(steps)])
    uneven = uneven[uneven <= 1.0]
    uneven[-1] = 1.0
    results = []
    for name, t in (("uniform", uniform), ("uneven", uneven)):
        assert main(["metrics", "--traj", str(_min_jerk_csv(tmp_path / f"{name}.csv", t))]) == 0
        results.append(_strict(capsys.readouterr().out))
    assert results[0]["resampled"] is None and "cubic spline" in results[1]["resampled"]
    a, b = results[0]["metrics"], results[1]["metrics"]
    assert b["peak_speed_m_s"] == pytest.approx(a["peak_speed_m_s"], rel=2e-3)
    assert b["n_speed_peaks"] == a["n_speed_peaks"] == 1
    assert b["sparc"] == pytest.approx(a["sparc"], abs=0.02)
    assert b["ldlj"] == pytest.approx(a["ldlj"], abs=0.1)


@pytest.mark.parametrize(
    "times, row",
    [
        ("0,0.01,0.01,0.03,0.04", 4),  # a duplicate time
        ("0,0.01,0.03,0.02,0.04", 5),  # time going back
    ],
)
def test_duplicate_or_backward_times_are_still_one_line(tmp_path, capsys, times, row):
    csv = tmp_path / "t.csv"
    csv.write_text(
        "t,x,y,z\n" + "".join(f"{t},{0.1 * i},0,0\n" for i, t in enumerate(times.split(",")))
    )
    assert main(["metrics", "--traj", str(csv)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"row {row}, column 't'" in err and "does not increase" in err
