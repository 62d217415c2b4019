"""UE-ADL readers on the real Vicon files and on broken copies of them (written into tmp_path)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from drinklib.errors import DataError
from drinklib.io.ue_adl import (
    MocapTrial,
    find_trials,
    parse_trial_name,
    read_adl_info,
    read_vicon_csv,
    required_markers,
)

N_HEADER = 5  # Trajectories, rate, names, axes, units


@pytest.fixture(scope="module")
def dr1_lines(ue_adl_root) -> list[str]:
    """ADL001DR1.csv as lines (BOM kept on line 1), first 200 frames: small enough to copy and
    break."""
    text = (ue_adl_root / "ADL001" / "ADL001DR1.csv").read_text(encoding="utf-8")
    return text.splitlines()[: N_HEADER + 200]


def write(tmp_path: Path, lines: list[str], name: str = "ADL001DR1.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def field_index(lines: list[str], marker: str, axis: str) -> int:
    """0-based field of ``marker``'s ``axis`` column."""
    names = lines[2].split(",")
    j = next(i for i, n in enumerate(names) if n.endswith(":" + marker))
    return j + "XYZ".index(axis)


def set_field(lines: list[str], row: int, field: int, value: str) -> None:
    """Set a field of 1-based file row ``row``."""
    parts = lines[row - 1].split(",")
    parts[field] = value
    lines[row - 1] = ",".join(parts)


# ---------------------------------------------------------------- real files


def test_read_real_trial_values(ue_adl_root):
    trial = read_vicon_csv(ue_adl_root / "ADL001" / "ADL001DR1.csv")
    assert isinstance(trial, MocapTrial)
    assert (trial.participant, trial.hand, trial.trial) == ("ADL001", "R", 1)
    assert trial.rate_hz == 100.0
    assert trial.n_frames == 770
    np.testing.assert_array_equal(trial.frame[:3], [1, 2, 3])
    assert trial.frame[-1] == 770
    assert len(trial.markers) == 49
    assert not any(":" in name for name in trial.markers)
    # First data row of the file: 127.093002,-276.935394,354.727570 mm.
    np.testing.assert_allclose(
        trial.markers["RSHO1"][0], [0.127093002, -0.276935394, 0.354727570], atol=1e-9
    )
    # Last row starts 770,0,128.571960,-281.766724,355.453705.
    np.testing.assert_allclose(
        trial.markers["RSHO1"][-1], [0.128571960, -0.281766724, 0.355453705], atol=1e-9
    )
    # The anatomical markers are empty in the dynamic trials; they stay NaN.
    assert np.isnan(trial.markers["RLEP"]).all()
    assert trial.filled == {}


def test_read_real_left_trial_and_late_first_frame(ue_adl_root):
    trial = read_vicon_csv(ue_adl_root / "ADL011" / "ADL011DL4.csv")
    assert (trial.participant, trial.hand, trial.trial) == ("ADL011", "L", 4)
    assert trial.frame[0] == 17
    assert np.all(np.diff(trial.frame) == 1)
    for name in required_markers("L"):
        assert not np.isnan(trial.markers[name]).any(), name


def test_sweep_reads_every_drinking_trial(ue_adl_root):
    paths = find_trials(ue_adl_root)
    # 12 participants x 10 trials + one extra left trial (ADL008DL6) in this copy.
    assert len(paths) == 121
    assert paths == sorted(paths)
    assert not any("angles" in p.name for p in paths)
    participants = set()
    for path in paths:
        trial = read_vicon_csv(path)
        participants.add(trial.participant)
        assert trial.rate_hz == 100.0
        assert trial.n_frames > 500
        z_sho = np.nanmedian(trial.markers[f"{trial.hand}SHO1"][:, 2])
        z_han = np.nanmedian(trial.markers[f"{trial.hand}HAN1"][:50, 2])
        # Vicon Z is up: shoulder above the resting hand, by 0.2-0.5 m.
        assert 0.2 < z_sho - z_han < 0.5, path
    assert len(participants) == 12


def test_find_trials_any_participant_count(tmp_path, dr1_lines):
    for rel in [
        "ADL001/ADL001DR1.csv",
        "ADL001/ADL001DR1angles.csv",
        "ADL099/ADL099DL7.csv",
        "ADL099/ADL099DL12.csv",
        "ADL099/ADL099FR1.csv",
        "ADL099/notes.csv",
        "ADL500/ADL500DR3.csv",
    ]:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        write(tmp_path / Path(rel).parent, dr1_lines, Path(rel).name)
    found = [p.relative_to(tmp_path).as_posix() for p in find_trials(tmp_path)]
    assert found == [
        "ADL001/ADL001DR1.csv",
        "ADL099/ADL099DL12.csv",
        "ADL099/ADL099DL7.csv",
        "ADL500/ADL500DR3.csv",
    ]
    assert parse_trial_name("ADL099DL12.csv") == ("ADL099", "L", 12, "drink")
    assert parse_trial_name("ADL099CR3.c3d") == ("ADL099", "R", 3, "comb")
    assert (
        parse_trial_name("ADL099_static.csv") is None
        and parse_trial_name("ADL099DL1angles.csv") is None
    )
    assert read_vicon_csv(tmp_path / "ADL099" / "ADL099DL7.csv").task == "drink"
    with pytest.raises(DataError, match="not a directory"):
        find_trials(tmp_path / "nope")


def test_other_file_name_needs_explicit_identity(tmp_path, dr1_lines):
    path = write(tmp_path, dr1_lines, "session_07.csv")
    with pytest.raises(DataError, match=r"session_07\.csv.*participant, hand and trial"):
        read_vicon_csv(path)
    trial = read_vicon_csv(path, participant="P7", hand="r", trial=3)
    assert (trial.participant, trial.hand, trial.trial, trial.n_frames) == ("P7", "R", 3, 200)


def test_metre_unit_accepted(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    lines[4] = lines[4].replace("mm", "m")
    for r in range(N_HEADER, len(lines)):
        parts = lines[r].split(",")
        lines[r] = ",".join(parts[:2] + [f"{float(v) / 1000:.9f}" if v else "" for v in parts[2:]])
    in_m = read_vicon_csv(write(tmp_path, lines, "ADL001DR2.csv"))
    in_mm = read_vicon_csv(write(tmp_path, dr1_lines))
    np.testing.assert_allclose(in_m.markers["RHAN3"], in_mm.markers["RHAN3"], atol=1e-9)


# ---------------------------------------------------------------- broken copies


def test_truncated_last_row(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    lines[-1] = lines[-1][: len(lines[-1]) // 2]
    path = write(tmp_path, lines)
    with pytest.raises(
        DataError, match=rf"ADL001DR1\.csv: row {len(lines)}: .*fields.*expected 149 fields"
    ):
        read_vicon_csv(path)


def test_header_only(tmp_path, dr1_lines):
    path = write(tmp_path, dr1_lines[:N_HEADER])
    with pytest.raises(DataError, match=r"ADL001DR1\.csv: row 5: no data rows"):
        read_vicon_csv(path)
    with pytest.raises(DataError, match=r"ends inside the header"):
        read_vicon_csv(write(tmp_path, dr1_lines[:3], "ADL001DR3.csv"))


def test_missing_marker(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    lines[2] = lines[2].replace("ADL001:RHAN2,", "ADL001:XHAN2,")
    with pytest.raises(
        DataError, match=r"ADL001DR1\.csv: marker 'RHAN2'.*required marker not in the file"
    ):
        read_vicon_csv(write(tmp_path, lines))


def test_wrong_unit(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    lines[4] = lines[4].replace("mm", "cm")
    with pytest.raises(
        DataError, match=r"marker 'RSHO1', row 5, column 'X': unit 'cm'; expected mm or m"
    ):
        read_vicon_csv(write(tmp_path, lines))


def test_non_numeric_value(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    set_field(lines, 20, field_index(lines, "RUAR1", "Y"), "12.3abc")
    with pytest.raises(
        DataError, match=r"row 20, column 'RUAR1 Y \(field \d+\)': non-numeric value '12.3abc'"
    ):
        read_vicon_csv(write(tmp_path, lines))


@pytest.mark.parametrize(
    "row, new_frame, kind",
    [(30, "20", "decreasing"), (40, None, "duplicated"), (50, "60", "skipped")],
)
def test_bad_frame_numbers(tmp_path, dr1_lines, row, new_frame, kind):
    lines = list(dr1_lines)
    if new_frame is None:  # repeat the previous row's frame number
        new_frame = lines[row - 2].split(",")[0]
    set_field(lines, row, 0, new_frame)
    with pytest.raises(
        DataError, match=rf"row {row}, column 'Frame': frame number {new_frame} .*\({kind}\)"
    ):
        read_vicon_csv(write(tmp_path, lines))


def blank(lines: list[str], marker: str, rows: range) -> None:
    for axis in "XYZ":
        j = field_index(lines, marker, axis)
        for r in rows:
            set_field(lines, r, j, "")


def test_long_gap_rejected_with_frame_range(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    # Data start on file row 6 with frame 1: row = frame + 5, so rows 55..104 are frames 50..99.
    blank(lines, "RLAR3", range(55, 105))
    with pytest.raises(
        DataError,
        match=r"marker 'RLAR3', frame 50: gap of 50 frames \(50-99\); "
        r"expected gaps of at most 20",
    ):
        read_vicon_csv(write(tmp_path, lines))
    # The same gap in a marker the reconstruction does not need is kept as NaN.
    lines = list(dr1_lines)
    blank(lines, "RFTP", range(55, 105))
    trial = read_vicon_csv(write(tmp_path, lines, "ADL001DR4.csv"))
    assert np.isnan(trial.markers["RFTP"][49:99]).all()


def test_short_gaps_filled(tmp_path, dr1_lines):
    original = read_vicon_csv(write(tmp_path, dr1_lines, "ADL001DR5.csv"))
    lines = list(dr1_lines)
    blank(lines, "RLAR3", range(105, 113))  # frames 100..107, interior
    blank(lines, "RHAN1", range(6, 9))  # frames 1..3, at the start
    trial = read_vicon_csv(write(tmp_path, lines))
    assert trial.filled == {"RLAR3": [(100, 107)], "RHAN1": [(1, 3)]}
    err = np.abs(trial.markers["RLAR3"][99:107] - original.markers["RLAR3"][99:107]).max()
    assert err < 1e-3  # PCHIP across 8 frames of slow arm motion: under 1 mm
    np.testing.assert_array_equal(
        trial.markers["RHAN1"][:3], np.repeat(original.markers["RHAN1"][3:4], 3, 0)
    )


def test_blank_line_inside_data(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    lines.insert(100, "")
    with pytest.raises(DataError, match=r"row 101: blank line inside the frame rows"):
        read_vicon_csv(write(tmp_path, lines))
    # A following section (as Nexus writes after Trajectories) is not frame data.
    trial = read_vicon_csv(
        write(tmp_path, list(dr1_lines) + ["", "Model Outputs", "100"], "ADL001DR6.csv")
    )
    assert trial.n_frames == 200


def test_missing_section_and_rate(tmp_path, dr1_lines):
    lines = list(dr1_lines)
    lines[0] = "\ufeffDevices"
    with pytest.raises(DataError, match="no 'Trajectories' section"):
        read_vicon_csv(write(tmp_path, lines))
    lines = list(dr1_lines)
    lines[1] = "fast"
    with pytest.raises(DataError, match=r"row 2: rate 'fast'; expected a positive sampling rate"):
        read_vicon_csv(write(tmp_path, lines))


# ---------------------------------------------------------------- ADLinfo.xlsx


def test_read_adl_info(ue_adl_root):
    info = read_adl_info(ue_adl_root / "ADLinfo.xlsx")
    assert len(info) == 158
    p = info["ADL001"]
    assert (p.age, p.gender, p.height_m, p.weight_kg) == (23, "F", 1.702, 96.0)
    assert p.segment_lengths_m == {"LUA": 0.325, "LLA": 0.235, "RUA": 0.325, "RLA": 0.255}
    assert p.arm_lengths_m("L") == (0.325, 0.235)
    assert p.hand_to_start == "R"
    assert p.task_order == ("Comb", "Across", "Forward", "Drink")
    assert info["ADL012"].arm_lengths_m("R") == (0.29, 0.24)
    assert info["ADL016"].notes == "Had COVID booster shot"
    # Listed but not yet recorded: only the planned protocol.
    later = info["ADL017"]
    assert later.age is None and later.segment_lengths_m["RUA"] is None
    assert later.hand_to_start == "R" and later.task_order == ("Comb", "Forward", "Drink", "Across")
    recorded = [pid for pid, p in info.items() if p.segment_lengths_m["RUA"] is not None]
    assert recorded == [f"ADL{i:03d}" for i in range(1, 17)]


def _workbook(tmp_path, header, rows):
    import openpyxl

    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(header)
    for row in rows:
        ws.append(row)
    path = tmp_path / "ADLinfo.xlsx"
    wb.save(path)
    return path


HEADER = [
    "Participant",
    "Age",
    "Gender",
    "Height ",
    "Weight",
    "Injury",
    "Diagnosis",
    "HandednessScore",
    "LUA",
    "LLA",
    "RUA",
    "RLA",
    "HandtoStart",
    "Task1",
    "Task2",
    "Task3",
    "Task4",
    "Notes",
]
ROW = [
    "ADL900",
    30,
    "M",
    1.8,
    80,
    "No",
    "No",
    20,
    300,
    250,
    305,
    255,
    "L",
    "Drink",
    "Comb",
    "Across",
    "Forward",
    None,
]


def test_adl_info_bad_input(tmp_path):
    info = read_adl_info(_workbook(tmp_path, HEADER, [ROW]))
    assert info["ADL900"].arm_lengths_m("R") == (0.305, 0.255)
    with pytest.raises(DataError, match=r"ADLinfo\.xlsx: row 1, column 'RLA': column missing"):
        read_adl_info(_workbook(tmp_path, [h if h != "RLA" else "RLX" for h in HEADER], [ROW]))
    bad = list(ROW)
    bad[10] = "long"
    with pytest.raises(DataError, match=r"row 3, column 'RUA': non-numeric value 'long'"):
        read_adl_info(_workbook(tmp_path, HEADER, [ROW, bad]))
    bad = list(ROW)
    bad[3] = 180  # centimetres by mistake
    with pytest.raises(DataError, match=r"row 2, column 'Height': value 180 out of range"):
        read_adl_info(_workbook(tmp_path, HEADER, [bad]))
    not_xlsx = tmp_path / "broken.xlsx"
    not_xlsx.write_text("not a workbook")
    with pytest.raises(DataError, match=re.escape(str(not_xlsx))):
        read_adl_info(not_xlsx)
