"""Shared fixtures: where the real data lives, whether Chromium is there, a fixed RNG.

Tests that need the real UE-ADL database take the ``ue_adl_root`` fixture; they are marked
``real_data`` automatically (deselect with ``-m "not real_data"``) and skip, with one line saying
how to get the data, when :func:`drinklib.io.ue_adl.find_ue_adl_root` finds none. Tests that need
Debian's Chromium (kaleido PNG export, the browser and meshcat screenshot tests) take
``chromium_path`` and skip when it is absent (``make test`` installs it when run as root).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from drinklib.io.ue_adl import GET_DATA_HINT, find_ue_adl_root, ue_adl_search_path
from drinklib.prep.pipeline import preprocess_directory
from drinklib.robot.ur5e import UR5e

REPO = Path(__file__).resolve().parents[1]
UE_ADL = find_ue_adl_root()
CHROMIUM = shutil.which("chromium")


def pytest_collection_modifyitems(items):
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "ue_adl_root" in names:
            item.add_marker(pytest.mark.real_data)
        if "chromium_path" in names:
            item.add_marker(pytest.mark.chromium)


@pytest.fixture(scope="session")
def ue_adl_root() -> Path:
    """The UE-ADL database (real human Vicon data), read in place; skips when none is found."""
    if UE_ADL is None:
        looked = ", ".join(str(p) for p in ue_adl_search_path())
        pytest.skip(f"needs the UE-ADL data (looked in {looked}): {GET_DATA_HINT}")
    return UE_ADL


@pytest.fixture(scope="session")
def chromium_path() -> Path:
    """Debian's Chromium executable; skips when it is not installed."""
    if CHROMIUM is None:
        pytest.skip("needs Debian chromium: `make test` installs it as root, otherwise run "
                    "`sudo apt-get install chromium`")
    return Path(CHROMIUM)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def robot():
    """The UR5e model (pytorch-kinematics chain from the airo-models URDF), built once."""
    return UR5e()


def _preprocess_real(tmp_path_factory, root: Path, task: str):
    """The whole real folder through ``preprocess_directory`` once per session: (npz path, report)."""
    out = tmp_path_factory.mktemp(f"ue-adl-{task}") / f"{task}.npz"
    return out, preprocess_directory("ue-adl", root, out, progress=False, task=task)


@pytest.fixture(scope="session")
def ue_adl_drink_run(tmp_path_factory, ue_adl_root):
    """Every real drinking trial preprocessed (with the anatomical check): ``(npz, report)``."""
    return _preprocess_real(tmp_path_factory, ue_adl_root, "drink")


@pytest.fixture(scope="session")
def ue_adl_comb_run(tmp_path_factory, ue_adl_root):
    """Every real combing-hair trial preprocessed: ``(npz, report)``."""
    return _preprocess_real(tmp_path_factory, ue_adl_root, "comb")
