"""MetaMotion CSV reader/writer, session metadata and epoch alignment of three sensors."""

import json

import numpy as np
import pytest
from drinklib.errors import DataError
from drinklib.io.metamotion import (
    metamotion_filename,
    parse_metamotion_filename,
    read_metamotion_csv,
    write_metamotion_euler_csv,
    write_metamotion_quaternion_csv,
)
from drinklib.io.metamotion_session import (
    Calibration,
    SessionMetadata,
    find_imu_sessions,
    read_imu_session,
    read_session_metadata,
    segment_for_sensor,
    write_session_metadata,
)
from drinklib.orientation import angle_between_deg, quat_to_euler_deg
from scipy.spatial.transform import Rotation

EPOCH0 = 1547548805.123  # 2019-01-15T10:40:05.123 UTC


def _motion(n, rate=100.0, phase=0.0):
    t = np.arange(n) / rate
    q = Rotation.from_euler(
        "ZYX",
        np.column_stack(
            [170 + 40 * np.sin(0.7 * t + phase), 30 * np.sin(1.1 * t), 100 * np.sin(0.5 * t)]
        ),
        degrees=True,
    ).as_quat()
    return t, q


def _euler_file(
    tmp_path, name="upperarm", n=300, start=EPOCH0, variant="android", offset=0, rate=100.0
):
    t, q = _motion(n, rate)
    path = tmp_path / metamotion_filename(name, start, "C8-4B-AA-97-50-05", utc_offset_min=offset)
    write_metamotion_euler_csv(
        path, start + t, quat_to_euler_deg(q), variant=variant, utc_offset_min=offset
    )
    return path, start + t, q


def _meta(**kw):
    base = dict(
        participant="P01",
        hand="R",
        trial=3,
        segment_lengths_m={"upperarm": 0.3, "forearm": 0.26, "hand": 0.08},
    )
    base.update(kw)
    return SessionMetadata(**base)


def test_filename_round_trip():
    name = metamotion_filename("forearm", EPOCH0, "C8-4B-AA-97-50-05", utc_offset_min=-780)
    assert name == (
        "forearm_MetaWear_2019-01-14T21.40.05.123_C8-4B-AA-97-50-05_Euler Angles_100.000Hz_1.7.3"
        ".csv"
    )
    parts = parse_metamotion_filename(name)
    assert (
        parts["name"] == "forearm"
        and parts["stream"] == "Euler Angles"
        and parts["rate_hz"] == 100.0
    )
    assert parse_metamotion_filename("notes.csv") is None


def test_writer_writes_the_app_format(tmp_path):
    path, _, _ = _euler_file(tmp_path, n=3, offset=-780)
    lines = path.read_text().splitlines()
    assert (
        lines[0]
        == "epoch (ms),time (-13:00),elapsed (s),pitch (deg),roll (deg),yaw (deg),heading (deg)"
    )
    cells = lines[1].split(",")
    assert (
        cells[0] == "1547548805123"
        and cells[1] == "2019-01-14T21.40.05.123"
        and cells[2] == "0.000"
    )
    assert cells[5] == cells[6]  # yaw = heading, as the apps write
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize(
    "variant,offset",
    [("android", -780), ("ios", 60), ("spaced", 0), ("spreadsheet", -780), ("spreadsheet", 60)],
)
def test_every_header_variant_reads_back(tmp_path, variant, offset):
    path, epoch, q = _euler_file(tmp_path, variant=variant, offset=offset)
    header = path.read_text().splitlines()[0]
    zone = {-780: "-13:00", 60: "+01:00", 0: "+00:00"}[offset]
    assert f"({zone})" in header
    if variant == "ios":
        assert header.startswith(f"epoc (ms),timestamp ({zone}),elapsed (s)")
    if variant == "spaced":
        assert ", heading (deg)" in header
    if variant == "spreadsheet":
        assert path.read_text().splitlines()[1].startswith("1.54755E+12,")
    s = read_metamotion_csv(path)
    assert s.kind == "euler" and s.sensor == "upperarm"
    np.testing.assert_allclose(s.epoch_s, epoch, atol=1.5e-3)
    assert angle_between_deg(s.orientation, q).max() < 0.01  # 3 decimals in the file
    if variant == "spreadsheet":
        assert any("lost precision" in w and f"time ({zone})" in w for w in s.warnings)
    else:
        assert s.warnings == ()


def test_mangled_epoch_without_scientific_notation_uses_elapsed(tmp_path):
    path, epoch, _ = _euler_file(tmp_path)
    lines = path.read_text().splitlines()
    out = [lines[0]] + [",".join(["1547550000000"] + ln.split(",")[1:]) for ln in lines[1:]]
    path.write_text("\n".join(out) + "\n")
    s = read_metamotion_csv(path)
    assert any("lost precision" in w for w in s.warnings)
    np.testing.assert_allclose(s.epoch_s, epoch, atol=1.5e-3)


def test_quaternion_stream(tmp_path):
    t, q = _motion(200)
    path = tmp_path / metamotion_filename("hand", EPOCH0, "C8-4B-AA-97-50-06", stream="Quaternion")
    write_metamotion_quaternion_csv(path, EPOCH0 + t, q, variant="ios")
    assert "w (number),x (number),y (number),z (number)" in path.read_text().splitlines()[0]
    s = read_metamotion_csv(path)
    assert s.kind == "quaternion" and s.euler_deg is None
    assert angle_between_deg(s.orientation, q).max() < 0.2


def _rewrite(path, fn):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")


def test_truncated_file_names_row(tmp_path):
    path, _, _ = _euler_file(tmp_path, n=50)
    text = path.read_text()
    path.write_text(text[: text.rfind(",")])  # the writer died mid-row
    with pytest.raises(DataError) as e:
        read_metamotion_csv(path)
    assert str(path) in str(e.value) and "row 51" in str(e.value) and "truncated" in str(e.value)


def test_short_row_in_the_middle(tmp_path):
    path, _, _ = _euler_file(tmp_path, n=50)
    _rewrite(path, lambda ls: ls[:10] + [",".join(ls[10].split(",")[:4])] + ls[11:])
    with pytest.raises(DataError, match=r"row 11: 4 fields.*expected 7 fields"):
        read_metamotion_csv(path)


@pytest.mark.parametrize(
    "old,new,column",
    [
        ("heading (deg)", "heading", "heading (deg)"),
        ("epoch (ms)", "time (ms)", "epoch (ms)"),
        ("elapsed (s)", "elapsed", "elapsed (s)"),
    ],
)
def test_missing_or_renamed_column(tmp_path, old, new, column):
    path, _, _ = _euler_file(tmp_path, n=20)
    _rewrite(path, lambda ls: [ls[0].replace(old, new)] + ls[1:])
    with pytest.raises(DataError) as e:
        read_metamotion_csv(path)
    assert (
        f"column {column!r}" in str(e.value)
        and "row 1" in str(e.value)
        and str(path) in str(e.value)
    )


def _blank_angles(lines, rows):
    out = list(lines)
    for r in rows:
        cells = out[r].split(",")
        out[r] = ",".join(cells[:3] + [""] * 4)
    return out


def test_short_nan_gap_filled_by_slerp(tmp_path):
    path, _, q = _euler_file(tmp_path)
    _rewrite(path, lambda ls: _blank_angles(ls, range(101, 111)))  # 10 samples = 0.1 s
    s = read_metamotion_csv(path)
    assert np.isfinite(s.orientation).all() and len(s.epoch_s) == 300
    assert angle_between_deg(s.orientation, q).max() < 0.5
    assert any("filled 10" in w for w in s.warnings)


def test_long_nan_gap_rejected_with_time_range(tmp_path):
    path, _, _ = _euler_file(tmp_path)
    _rewrite(path, lambda ls: _blank_angles(ls, range(101, 126)))  # 0.25 s
    with pytest.raises(DataError) as e:
        read_metamotion_csv(path)
    msg = str(e.value)
    assert "row 102" in msg and "1.000 s to 1.240 s" in msg and "0.1 s" in msg


def test_duplicated_timestamp_names_row(tmp_path):
    path, _, _ = _euler_file(tmp_path, n=50)
    _rewrite(path, lambda ls: ls[:21] + [ls[20]] + ls[21:])
    with pytest.raises(
        DataError, match=r"row 22, column 'epoch \(ms\)': .*repeats.*strictly increasing"
    ):
        read_metamotion_csv(path)


def test_non_monotonic_timestamp_names_row(tmp_path):
    path, _, _ = _euler_file(tmp_path, n=50)
    _rewrite(path, lambda ls: ls[:30] + [ls[31], ls[30]] + ls[32:])
    with pytest.raises(DataError, match=r"row 32, column 'epoch \(ms\)': .*goes back"):
        read_metamotion_csv(path)


def test_radians_rejected(tmp_path):
    t, q = _motion(200)
    e = quat_to_euler_deg(q)
    e_rad = np.radians(e)  # heading 0..2*pi, pitch +-pi, roll +-pi/2
    path = tmp_path / metamotion_filename("upperarm", EPOCH0, "C8-4B-AA-97-50-05")
    write_metamotion_euler_csv(path, EPOCH0 + t, e_rad)
    with pytest.raises(DataError, match="radians"):
        read_metamotion_csv(path)


def test_out_of_range_roll(tmp_path):
    path, _, _ = _euler_file(tmp_path, n=30)
    _rewrite(
        path,
        lambda ls: (
            ls[:5] + [",".join(ls[5].split(",")[:4] + ["120.0"] + ls[5].split(",")[5:])] + ls[6:]
        ),
    )
    with pytest.raises(DataError, match=r"row 6, column 'roll \(deg\)'"):
        read_metamotion_csv(path)


def test_empty_file(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("")
    with pytest.raises(DataError, match="empty file"):
        read_metamotion_csv(path)


def test_segment_name_rule():
    assert segment_for_sensor("UpperArm") == "upperarm"
    assert (
        segment_for_sensor("lowerarm") == "forearm" and segment_for_sensor("Forearm_R") == "forearm"
    )
    assert segment_for_sensor("wrist") == "hand" and segment_for_sensor("back-of-hand") == "hand"
    assert segment_for_sensor("chest") is None
    assert segment_for_sensor("s1", {"s1": "forearm"}) == "forearm"


def test_session_metadata_round_trip(tmp_path):
    meta = _meta(
        facing_heading_deg=33.0,
        synthetic=True,
        bottle_index=4,
        calibration=Calibration(
            start_s=0.2,
            duration_s=0.4,
            segment_directions_body={
                "upperarm": (0, 0, -1),
                "forearm": (1, 0, 0),
                "hand": (1, 0, 0),
            },
        ),
        extra={"sensor_model": {"noise_deg": 0.5}},
    )
    write_session_metadata(tmp_path, meta)
    raw = json.loads((tmp_path / "session.json").read_text())
    assert raw["sensor_model"] == {"noise_deg": 0.5} and raw["synthetic"] is True
    back = read_session_metadata(tmp_path)
    assert back.facing_heading_deg == 33.0 and back.bottle_index == 4 and back.synthetic
    assert back.calibration.segment_directions_body["forearm"] == (1.0, 0.0, 0.0)
    assert back.extra == {"sensor_model": {"noise_deg": 0.5}}
    default = _meta()
    assert default.calibration.segment_directions_body["hand"] == (0.0, 0.0, -1.0)


def test_bad_session_json(tmp_path):
    (tmp_path / "session.json").write_text('{"participant": "P01",\n "hand": }')
    with pytest.raises(DataError, match=r"session.json: row 2, column '\d+': not JSON"):
        read_session_metadata(tmp_path)
    (tmp_path / "session.json").write_text(
        json.dumps(
            {
                "participant": "P",
                "hand": "R",
                "trial": 1,
                "segment_lengths_m": {"upperarm": 300, "forearm": 0.2, "hand": 0.1},
            }
        )
    )
    with pytest.raises(DataError, match=r"segment_lengths_m.upperarm.*metres"):
        read_session_metadata(tmp_path)


def _session(
    tmp_path, starts=(0.0, 0.37, 0.81), lengths=(1000, 1000, 1000), skew=(1.0, 1.0002, 0.9997)
):
    """Three sensors of one continuous motion, starting at different epochs, clocks skewed."""
    rate = 100.0
    paths = []
    for k, (name, s0, n, sk) in enumerate(
        zip(("upperarm", "forearm", "hand"), starts, lengths, skew)
    ):
        t_true = s0 + np.arange(n) / rate * sk
        q = Rotation.from_euler(
            "ZYX",
            np.column_stack(
                [90 + 30 * k + 20 * np.sin(t_true), 10 * np.sin(2 * t_true), 5 * t_true]
            ),
            degrees=True,
        ).as_quat()
        p = tmp_path / metamotion_filename(name, EPOCH0 + s0, f"C8-4B-AA-97-50-0{k}")
        write_metamotion_euler_csv(p, EPOCH0 + t_true, quat_to_euler_deg(q))
        paths.append(p)
    write_session_metadata(tmp_path, _meta())
    return paths


def test_session_aligned_on_epoch_not_rows(tmp_path):
    _session(tmp_path)
    rec = read_imu_session(tmp_path)
    assert rec.start_epoch_s == pytest.approx(EPOCH0 + 0.81, abs=1e-3)
    assert np.allclose(np.diff(rec.time_s), 0.01)
    for k, seg in enumerate(("upperarm", "forearm", "hand")):
        t = rec.time_s + 0.81
        truth = Rotation.from_euler(
            "ZYX",
            np.column_stack([90 + 30 * k + 20 * np.sin(t), 10 * np.sin(2 * t), 5 * t]),
            degrees=True,
        ).as_quat()
        assert angle_between_deg(rec.orientation[seg], truth).max() < 0.05
    assert rec.metadata.participant == "P01"


def test_missing_sensor(tmp_path):
    paths = _session(tmp_path)
    paths[1].unlink()
    with pytest.raises(DataError, match=r"sensor 'forearm': no Euler Angles or Quaternion export"):
        read_imu_session(tmp_path)


def test_sensors_of_very_different_lengths(tmp_path):
    _session(tmp_path, lengths=(1000, 500, 1000))
    with pytest.raises(DataError) as e:
        read_imu_session(tmp_path)
    assert (
        "sensor 'forearm'" in str(e.value)
        and "80%" in str(e.value)
        and "forearm_MetaWear" in str(e.value)
    )


def test_empty_directory(tmp_path):
    with pytest.raises(DataError, match="no CSV files"):
        read_imu_session(tmp_path)
    with pytest.raises(DataError, match="not a directory"):
        read_imu_session(tmp_path / "nope")


def test_missing_session_json(tmp_path):
    _session(tmp_path)
    (tmp_path / "session.json").unlink()
    with pytest.raises(DataError, match="no session.json"):
        read_imu_session(tmp_path)


def test_bad_file_in_session_names_file(tmp_path):
    paths = _session(tmp_path)
    _rewrite(paths[2], lambda ls: ls[:-1] + [ls[-1][:10]])
    with pytest.raises(DataError) as e:
        read_imu_session(tmp_path)
    assert paths[2].name in str(e.value) and "row 1001" in str(e.value)


def test_session_with_a_quaternion_export(tmp_path):
    paths = _session(tmp_path)
    euler = read_metamotion_csv(paths[2])
    q_path = tmp_path / paths[2].name.replace("Euler Angles", "Quaternion")
    write_metamotion_quaternion_csv(q_path, euler.epoch_s, euler.orientation)
    assert (
        read_imu_session(tmp_path).streams["hand"].kind == "euler"
    )  # Euler preferred when both exist
    paths[2].unlink()
    rec = read_imu_session(tmp_path)
    assert rec.streams["hand"].kind == "quaternion"
    assert (
        angle_between_deg(rec.orientation["hand"][:10], rec.streams["hand"].orientation[:10]).max()
        < 0.1
    )


def test_unknown_sensor_name(tmp_path):
    paths = _session(tmp_path)
    paths[1].rename(tmp_path / paths[1].name.replace("forearm_", "chest_"))
    with pytest.raises(DataError, match=r"sensor 'chest': cannot tell which segment"):
        read_imu_session(tmp_path)


def test_leading_gap_trimmed(tmp_path):
    path, epoch, _ = _euler_file(tmp_path)
    _rewrite(path, lambda ls: _blank_angles(ls, range(1, 4)))
    s = read_metamotion_csv(path)
    assert len(s.epoch_s) == 297 and s.epoch_s[0] == pytest.approx(epoch[3], abs=1e-3)
    assert any("trimmed 3" in w for w in s.warnings)


def test_find_imu_sessions(tmp_path):
    _session(tmp_path / "P01" / "t1")
    _session(tmp_path / "P01" / "t2")
    (tmp_path / "P02" / "t1").mkdir(parents=True)
    (tmp_path / "P02" / "t1" / "session.json").write_text("{}")
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "x.csv").write_text("a,b\n")
    assert find_imu_sessions(tmp_path) == [
        tmp_path / "P01" / "t1",
        tmp_path / "P01" / "t2",
        tmp_path / "P02" / "t1",
    ]
    with pytest.raises(DataError, match="not a directory"):
        find_imu_sessions(tmp_path / "missing")
