"""Shared fixtures: where the real data lives, whether Chromium is there, a fixed RNG.

Tests that need the real UE-ADL database take the ``ue_adl_root`` fixture; they are marked
``real_data`` automatically (deselect with ``-m "not real_data"``) and skip, with one line saying
how to get the data, when :func:`drinklib.io.ue_adl.find_ue_adl_root` finds none. Tests that need
Debian's Chromium (kaleido PNG export, the browser and meshcat screenshot tests) take
``chromium_path`` and skip when it is absent (``make test`` installs it when run as root).

``make test`` runs the suite on every core (pytest-xdist, ``-n auto --dist loadgroup
--no-loadscope-reorder``: :func:`pytest_collection_modifyitems` makes each test file one work
unit run by one worker, so a module-scoped fixture is built once, each notebook run a unit of its
own, and hands out the heaviest units first). Tests must therefore write only
under ``tmp_path`` / ``tmp_path_factory`` and bind only ports the OS picks (port 0). An expensive
session fixture that every worker would otherwise build again (the whole real folder
preprocessed) goes through :func:`shared_across_workers`: built once per run, by whichever worker
asks first. Tests that take more than ~20 s carry ``@pytest.mark.slow``: ``make test`` runs them
(in parallel with the rest); ``pytest -m "not slow"`` leaves them out for a quick check.
"""

from __future__ import annotations

import os
import pickle
import shutil
from pathlib import Path

# One BLAS / OpenMP thread per test process, in this one and in the processes tests start (CLI
# subprocesses, notebook kernels): xdist already runs one process per core, and a multi-threaded
# BLAS on top of that thrashes (ProMP conditioning, many small solves, ran many times slower).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread settings, which BLAS reads when loaded)
import pytest  # noqa: E402
import torch  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1)  # in case numpy was loaded before this file (a plugin)
torch.set_num_threads(1)

from drinklib.io.ue_adl import GET_DATA_HINT, find_ue_adl_root, ue_adl_search_path  # noqa: E402
from drinklib.prep.pipeline import preprocess_directory  # noqa: E402
from drinklib.robot.ur5e import UR5e  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
UE_ADL = find_ue_adl_root()
CHROMIUM = shutil.which("chromium")


SLOW_FIXTURES = frozenset({"ue_adl_drink_run", "ue_adl_comb_run"})
"""Fixtures that take more than ~20 s to build (the whole real folder preprocessed): a test that
takes one is marked ``slow``."""


HEAVY_UNITS = {
    "notebook-05_retargeting": 31,
    "notebook-07_personalisation": 31,
    "notebook-01_preprocessing": 37,
    "notebook-03_latent_analysis": 27,
    "notebook-02_training": 24,
    "notebook-04_hysteresis_vs_ik": 35,
    "notebook-06_interactive_bottle": 21,
    "test_crossval": 71,
    "test_browser": 61,
    "test_reliability_sets": 46,
    "test_landmarks": 36,
    "test_comparison": 39,
    "test_figures": 37,
    "test_synth": 28,
    "test_interactive": 25,
    "test_comb": 21,
    "test_robot_meshcat": 20,
    "test_mocap_reconstruction": 20,
    "test_anatomy": 18,
    "test_train": 17,
    "test_segmentation": 16,
    "test_cli_any_dataset": 11,
    "test_cli": 11,
    "test_headroom": 9,
    "test_c3d": 8,
    "test_evaluate": 7,
}
"""Rough seconds of the heaviest work units (a test file, or one notebook run) on a quiet
2-core machine (``pytest --durations=0``); only their order matters. Units not named weigh 0."""


def _work_unit(item) -> str:
    """The unit one xdist worker runs whole (``--dist loadgroup``): the test file, so module
    fixtures are built once, except that each notebook run is a unit of its own."""
    if item.get_closest_marker("notebook") is not None and hasattr(item, "callspec"):
        return f"notebook-{item.callspec.id}"
    return Path(str(item.path)).stem


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the xdist_group marks
def pytest_collection_modifyitems(items):
    """Mark tests by the fixtures they take; group them into work units for ``--dist
    loadgroup`` and put the heaviest units first (longest processing time first: with
    ``--no-loadscope-reorder`` xdist hands units out in this order, so the two workers end
    together instead of one running a long file alone at the end)."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "ue_adl_root" in names:
            item.add_marker(pytest.mark.real_data)
        if "chromium_path" in names:
            item.add_marker(pytest.mark.chromium)
        if SLOW_FIXTURES.intersection(names):
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(_work_unit(item)))
    first = {}
    for i, item in enumerate(items):
        first.setdefault(_group(item), i)
    items.sort(key=lambda item: (-HEAVY_UNITS.get(_group(item), 0), first[_group(item)]))


def _group(item) -> str:
    mark = item.get_closest_marker("xdist_group")
    return mark.args[0] if mark.args else mark.kwargs.get("name", "default")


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
        pytest.skip(
            "needs Debian chromium: `make test` installs it as root, otherwise run "
            "`sudo apt-get install chromium`"
        )
    return Path(CHROMIUM)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def robot():
    """The UR5e model (pytorch-kinematics chain from the airo-models URDF), built once."""
    return UR5e()


def shared_across_workers(tmp_path_factory, name: str, build):
    """``build(folder)`` once per test run, shared by every pytest-xdist worker.

    The first worker to ask builds it into ``<run's base temp>/shared-<name>/`` under a file lock
    and pickles the result there; the others wait for the lock and unpickle it. Without xdist it
    is simply built once. ``build`` writes only into the folder it is given; its result must
    pickle (paths into that folder, reports, arrays).
    """
    from filelock import FileLock  # installed with torch

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # xdist: every worker's base temp sits in the run's folder
    folder, done = root / f"shared-{name}", root / f"shared-{name}.pickle"
    with FileLock(str(root / f"shared-{name}.lock")):
        if done.is_file():
            return pickle.loads(done.read_bytes())
        folder.mkdir(exist_ok=True)
        result = build(folder)
        done.write_bytes(pickle.dumps(result))
        return result


def _preprocess_real(tmp_path_factory, root: Path, task: str):
    """The whole real folder through ``preprocess_directory`` once per run: (npz path, report)."""

    def build(folder: Path):
        out = folder / f"{task}.npz"
        return out, preprocess_directory("ue-adl", root, out, progress=False, task=task)

    return shared_across_workers(tmp_path_factory, f"ue-adl-{task}", build)


@pytest.fixture(scope="session")
def ue_adl_drink_run(tmp_path_factory, ue_adl_root):
    """Every real drinking trial preprocessed (with the anatomical check): ``(npz, report)``."""
    return _preprocess_real(tmp_path_factory, ue_adl_root, "drink")


@pytest.fixture(scope="session")
def ue_adl_comb_run(tmp_path_factory, ue_adl_root):
    """Every real combing-hair trial preprocessed: ``(npz, report)``."""
    return _preprocess_real(tmp_path_factory, ue_adl_root, "comb")


@pytest.fixture(scope="session")
def toy_datasets(tmp_path_factory):
    """Two SYNTHETIC toy datasets of the contract: ``(own, other)`` NPZ paths.

    ``own`` (3 participants x 5 trials, seed 5) is what the shared runs are trained on; ``other``
    (2 x 4, seed 6) is a dataset they never saw."""
    from drinklib.prep.dataset import save_dataset, toy_dataset

    root = tmp_path_factory.mktemp("toy-datasets")
    return (
        save_dataset(root / "own.npz", **toy_dataset(np.random.default_rng(5), 3, 5).arrays()),
        save_dataset(root / "other.npz", **toy_dataset(np.random.default_rng(6), 2, 4).arrays()),
    )


@pytest.fixture(scope="session")
def tiny_reach_run(toy_datasets, tmp_path_factory):
    """One tiny reach-conditioned run (the default one-shot model, 2 epochs, TOY003 held out) on
    ``toy_datasets[0]``, shared by every test that only needs *a* trained reach run."""
    from drinklib.app.workflows import tiny_train_config
    from drinklib.learn.train import train

    out = tmp_path_factory.mktemp("tiny-reach") / "run"
    return train(
        tiny_train_config(holdout_participants=("TOY003",)), toy_datasets[0], out, progress=False
    )


@pytest.fixture(scope="session")
def tiny_landmarks_run(toy_datasets, tmp_path_factory):
    """One tiny landmarks run (30 epochs, TOY003 held out) on ``toy_datasets[0]``, shared by
    every test that only needs *a* trained landmarks run."""
    from drinklib.learn.landmark_train import LandmarkConfig, train_landmarks

    out = tmp_path_factory.mktemp("tiny-landmarks") / "run"
    return train_landmarks(
        LandmarkConfig(epochs=30, holdout_participants=("TOY003",)), toy_datasets[0], out
    )
