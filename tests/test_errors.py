"""The project's errors survive pickling (a joblib worker's error reaches the parent whole)."""

from __future__ import annotations

import pickle

from drinklib.errors import DataError, SafetyError


def test_data_error_keeps_its_message_and_fields_across_processes():
    err = DataError(
        "trials/ADL001DR1.csv", "no number", row=12, column="RWRA_X", expected="a float"
    )
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is DataError and str(back) == str(err)
    assert (back.path, back.row, back.column, back.expected) == (err.path, 12, "RWRA_X", "a float")


def test_safety_error_keeps_its_message_and_fields_across_processes():
    err = SafetyError.bound(7, 0.056, "joint speed", 3.4, 3.14, "rad/s", "exceeds")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is SafetyError and str(back) == str(err)
    assert (back.frame, back.t, back.quantity, back.value, back.limit, back.unit) == (
        7,
        0.056,
        "joint speed",
        3.4,
        3.14,
        "rad/s",
    )


def test_a_json_key_is_named_as_a_key_and_survives_pickling():
    err = DataError("run/config.json", "condition 'gpt'", key="condition", expected="reach")
    assert str(err) == "run/config.json: key 'condition': condition 'gpt'; expected reach"
    assert str(pickle.loads(pickle.dumps(err))) == str(err)
