"""Real-browser tests: JupyterLab (127.0.0.1 only) + headless Debian Chromium via Playwright.

First a minimal notebook proves the harness (slider -> kernel -> HTML readout), then the real
``notebooks/06_interactive_bottle.py`` is run in the browser, its bottle slider moved with the
keyboard, and the plot and readouts are compared with :class:`drinklib.app.bottle_app.BottleApp`
called directly for the new slider value. Both tests share one JupyterLab server and one
Chromium (the ``lab`` fixture: started once, checked gone at the end).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from browser_util import (
    cell_errors,
    chromium,
    lab_server,
    listening_addresses,
    open_notebook,
    press_slider,
    py_percent_to_ipynb,
    run_all_cells,
    slider_readout,
)
from conftest import REPO

pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.timeout(300)]

MINIMAL = """# %% tags=["parameters"]
START = 2

# %%
import ipywidgets as w
slider = w.IntSlider(value=START, min=0, max=10, description="n")
out = w.HTML(f"<b class='doubled'>{2 * START}</b>")
slider.observe(lambda ch: setattr(out, "value", f"<b class='doubled'>{2 * ch['new']}</b>"), "value")
w.VBox([slider, out])
"""


@pytest.fixture(scope="module", autouse=True)
def _chromium_present(chromium_path):
    """Every test here drives Chromium: skip the module when it is not installed."""


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A smoke landmarks run on a tiny SYNTHETIC protocol (what the notebook's SMOKE setting
    trains)."""
    from drinklib.app.workflows import default_landmark_run

    run, _ = default_landmark_run(tmp_path_factory.mktemp("tiny_run"), smoke=True)
    return run


def _assert_loopback_only(server):
    addresses = listening_addresses(server.port)
    assert addresses == {"127.0.0.1"}, f"server listens on {addresses}"


def _assert_gone(server):
    assert server.proc.poll() is not None, "JupyterLab server still running"
    assert listening_addresses(server.port) == set(), "port still listening after shutdown"


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """One JupyterLab server (its root: ``server.root``) and one headless Chromium for every test
    here, started once; on teardown the server must be gone, port included."""
    root = tmp_path_factory.mktemp("lab") / "root"
    root.mkdir()
    with lab_server(root) as server, chromium() as browser:
        _assert_loopback_only(server)
        yield server, browser
    _assert_gone(server)


def test_harness_drives_a_slider_in_jupyterlab(tmp_path, lab):
    server, browser = lab
    source = tmp_path / "minimal.py"
    source.write_text(MINIMAL)
    py_percent_to_ipynb(source, server.root / "minimal.ipynb", {"START": 3})
    page = open_notebook(browser, server, "minimal.ipynb")
    run_all_cells(page)
    assert page.inner_text(".doubled") == "6"  # the injected parameter took effect
    assert slider_readout(page, "n") == "3"
    press_slider(page, "n", "ArrowRight", 4)
    page.wait_for_function(
        "() => document.querySelector('.doubled').textContent === '14'", timeout=15_000
    )
    assert slider_readout(page, "n") == "7"
    assert not cell_errors(page)
    page.close()


HUMAN_BOTTLE_JS = """() => {
    const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
        g => g._fullLayout && String(g._fullLayout.title.text).startsWith('Human space'));
    if (!gd) return null;
    const pick = name => gd._fullData.find(d => d.name === name);
    const xyz = t => [Array.from(t.x), Array.from(t.y), Array.from(t.z)];
    return {bottle: xyz(pick('bottle')), drink: xyz(pick('drink (hand)'))};
}"""


def _wait_or_report(page, tmp_path, js: str, *, arg, timeout: float) -> None:
    """page.wait_for_function, failing with the readouts and the page's text shown."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.wait_for_function(js, arg=arg, timeout=timeout)
    except PlaywrightTimeout:
        page.screenshot(path=str(tmp_path / "timeout.png"))
        outputs = page.locator(".jp-OutputArea-output").all_inner_texts()
        raise AssertionError(
            f"timed out; readouts {_readouts(page)}; outputs {outputs}; "
            f"screenshot {tmp_path / 'timeout.png'}"
        ) from None


def _readouts(page) -> dict[str, str]:
    cells = page.locator(".drinklib-readouts td[data-key]")
    return {
        cells.nth(i).get_attribute("data-key"): cells.nth(i).inner_text().strip()
        for i in range(cells.count())
    }


def test_interactive_notebook_follows_the_bottle_slider(tmp_path, tiny_run, lab):
    import torch
    from drinklib.app.bottle_app import BottleApp

    torch.set_num_threads(1)  # as the notebook does: identical float reductions
    server, browser = lab
    params = {
        "SMOKE": True,
        "OUTPUT_DIR": str(tmp_path / "out"),
        "RUN_DIR": str(tiny_run),
        "BOTTLE_XY": (0.0, 0.0),
        "PARTICIPANT": "population",
    }
    py_percent_to_ipynb(
        REPO / "notebooks" / "06_interactive_bottle.py",
        server.root / "06_interactive_bottle.ipynb",
        params,
    )
    start = time.perf_counter()
    page = open_notebook(browser, server, "06_interactive_bottle.ipynb")
    run_all_cells(page, timeout_ms=180_000)
    assert not cell_errors(page)
    # Loaded after the notebook ran: its style menu fitted the run's prior, which also writes
    # the population settings (population.json) the notebook's app generates with.
    app = BottleApp(tiny_run)
    assert app.generator_label.startswith("landmarks (")
    page.wait_for_selector(".drinklib-readouts")
    before = _readouts(page)
    assert before == app.update((0.0, 0.0)).readouts()
    # Keyboard steps of 0.01 m on the 'bottle x (desk, m)' slider: the bottle moves 3 cm
    # forward; the checked entry box beside the slider shows the new value.
    press_slider(page, "bottle x (desk, m)", "ArrowRight", 3)
    entry = page.locator("input[title*='-0.120 to +0.120 m, desk frame']")
    # The kernel answers each step in turn: wait for the third, then require exactly it.
    page.wait_for_function(
        "(el) => el.value === '+0.030'", arg=entry.element_handle(), timeout=30_000
    )
    assert entry.input_value() == "+0.030"
    expected = app.update((0.03, 0.0)).readouts()
    # Human side first, the robot side ROBOT_DEBOUNCE_S later: wait for both, then compare.
    _wait_or_report(
        page,
        tmp_path,
        """(desk) => { const q = k => document.querySelector(
               `.drinklib-readouts td[data-key="${k}"]`);
            return q('bottle (desk frame)') && q('bottle (desk frame)').textContent === desk
                && q('safety verdict') !== null; }""",
        arg=expected["bottle (desk frame)"],
        timeout=60_000,
    )
    after = _readouts(page)
    assert after == expected
    assert (
        after["mouth approach (body frame)"] != before["mouth approach (body frame)"]
        or after["hand at grasp (body frame)"] != before["hand at grasp (body frame)"]
    )
    # the human-space plot as drawn (wait: under load plotly may draw after the readouts)
    plot = page.wait_for_function(HUMAN_BOTTLE_JS, timeout=30_000).json_value()
    state = app.update((0.03, 0.0), robot=False)
    np.testing.assert_allclose(np.ravel(plot["bottle"]), state.human.grasp_hand_xyz, atol=1e-9)
    np.testing.assert_allclose(np.transpose(plot["drink"]), state.human.drink[:, 3], atol=1e-9)
    # Typed values: out of range and not a number are refused on one line, the value kept.
    for typed in ("0.5", "abc"):
        entry.fill(typed)
        entry.press("Enter")
        refusal = page.locator(".drinklib-input-refused")
        refusal.wait_for(timeout=30_000)
        assert "refused: bottle x" in refusal.inner_text()
        page.wait_for_function(
            "(el) => el.value === '+0.030'", arg=entry.element_handle(), timeout=30_000
        )
    page.screenshot(path=str(tmp_path / "interactive.png"), full_page=True)
    page.close()
    elapsed = time.perf_counter() - start
    print(f"browser test of 06_interactive_bottle: {elapsed:.1f} s")
