"""Real-browser test harness: a private JupyterLab server driven by headless Chromium.

The server listens on 127.0.0.1 only, on a free port, with a random token, and keeps every
config / runtime / data / settings directory inside a temporary folder, so nothing of the user's
Jupyter setup is read or written. Chromium is Debian's ``/usr/bin/chromium`` driven through
Playwright (``playwright install`` is never run).

Used by ``tests/test_browser.py``; kept free of pytest fixtures so it can also be run by hand::

    with lab_server(tmp) as server, chromium() as browser:
        page = open_notebook(browser, server, "demo.ipynb")
"""

from __future__ import annotations

import contextlib
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from conftest import CHROMIUM  # one lookup; tests skip through the chromium_path fixture

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
LOOPBACK = "127.0.0.1"


@dataclass
class LabServer:
    """A running JupyterLab server started by :func:`lab_server`."""

    proc: subprocess.Popen
    port: int
    token: str
    root: Path
    log: Path

    @property
    def base_url(self) -> str:
        return f"http://{LOOPBACK}:{self.port}"

    def url(self, path: str) -> str:
        """Absolute URL of ``path`` (e.g. ``lab/tree/x.ipynb``) with the token attached."""
        sep = "&" if "?" in path else "?"
        return f"{self.base_url}/{path.lstrip('/')}{sep}token={self.token}"


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def listening_addresses(port: int) -> set[str]:
    """Local addresses with a socket in LISTEN state on ``port``, read from /proc/net/tcp{,6}.

    Returns dotted IPv4 strings, or ``"ipv6:<hex>"`` for IPv6 sockets (``::`` is all zeros).
    """
    found: set[str] = set()
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        with contextlib.suppress(FileNotFoundError):
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                address, port_hex = fields[1].split(":")
                if fields[3] != "0A" or int(port_hex, 16) != port:
                    continue
                if v6:
                    found.add(f"ipv6:{address}")
                else:
                    found.add(socket.inet_ntoa(bytes.fromhex(address)[::-1]))
    return found


def _die_with_parent() -> None:
    """Child-side: get SIGTERM when the test process dies (Linux prctl PR_SET_PDEATHSIG).

    Without it a test killed by a timeout would leave the server (and its kernels) running.
    """
    import ctypes

    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)


def _answers(server: LabServer) -> bool:
    try:
        with urllib.request.urlopen(server.url("api/status"), timeout=2) as response:
            return response.status == 200
    except OSError:
        return False


def start_lab(root: Path, *, timeout_s: float = 90.0) -> LabServer:
    """Start ``jupyter lab`` on ``root`` and wait until its REST API answers.

    Parameters
    ----------
    root : Path
        Notebook root directory; a sibling ``<root>.jupyter`` directory receives the server's
        config, runtime, data, IPython and lab settings/workspace directories.
    timeout_s : float
        Seconds to wait for the server to answer before giving up (the server is then stopped).
    """
    root = Path(root)
    private = root.parent / f"{root.name}.jupyter"
    env = dict(os.environ)
    for var, sub in (
        ("JUPYTER_CONFIG_DIR", "config"),
        ("JUPYTER_RUNTIME_DIR", "runtime"),
        ("JUPYTER_DATA_DIR", "data"),
        ("IPYTHONDIR", "ipython"),
        ("JUPYTERLAB_SETTINGS_DIR", "lab-settings"),
        ("JUPYTERLAB_WORKSPACES_DIR", "lab-workspaces"),
    ):
        (private / sub).mkdir(parents=True, exist_ok=True)
        env[var] = str(private / sub)
    env["JUPYTER_PLATFORM_DIRS"] = "1"
    # No "get notified about news?" toast over the widgets, and no request for the news feed.
    news = private / "lab-settings" / "@jupyterlab" / "apputils-extension"
    news.mkdir(parents=True, exist_ok=True)
    (news / "notification.jupyterlab-settings").write_text('{"fetchNews": "false"}')
    # A nonexistent browser makes sure the server never opens one even if --no-browser is ignored.
    env["BROWSER"] = "true"
    port, token = free_port(), secrets.token_hex(24)
    jupyter = Path(sys.executable).with_name("jupyter")
    log = private / "server.log"
    cmd = [
        str(jupyter),
        "lab",
        "--no-browser",
        f"--ServerApp.ip={LOOPBACK}",
        f"--ServerApp.port={port}",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={root}",
        "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
        "--LabApp.news_url=None",
        "--LabApp.extension_manager=readonly",
        "--ServerApp.terminals_enabled=False",
        # window.jupyterapp lets the test run JupyterLab commands instead of aiming at menus.
        "--LabApp.expose_app_in_browser=True",
    ]
    if os.geteuid() == 0:
        # CI runs as root; the server refuses to start there without this flag.
        cmd.append("--allow-root")
    with open(log, "wb") as out:
        # A new session lets the finaliser signal the server and the kernels it spawned together.
        proc = subprocess.Popen(
            cmd,
            cwd=root,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=_die_with_parent,
        )
    server = LabServer(proc=proc, port=port, token=token, root=root, log=log)
    deadline = time.monotonic() + timeout_s
    while not _answers(server):
        if proc.poll() is not None or time.monotonic() > deadline:
            stop_lab(server)
            raise RuntimeError(
                f"JupyterLab did not answer on port {port} within {timeout_s} s "
                f"(exit code {proc.returncode}); log:\n{log.read_text()[-3000:]}"
            )
        time.sleep(0.2)
    return server


def stop_lab(server: LabServer, *, timeout_s: float = 15.0) -> None:
    """Stop the server (SIGTERM, then SIGKILL after ``timeout_s``) and everything it spawned."""
    pgid = server.proc.pid
    if server.proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGTERM)
        try:
            server.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pgid, signal.SIGKILL)
            server.proc.wait(timeout_s)
    # Kernels share the server's process group; make sure none outlives it.
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


@contextlib.contextmanager
def lab_server(root: Path, *, timeout_s: float = 90.0):
    """Context manager around :func:`start_lab` / :func:`stop_lab`."""
    server = start_lab(root, timeout_s=timeout_s)
    try:
        yield server
    finally:
        stop_lab(server)


@contextlib.contextmanager
def chromium():
    """Headless Debian Chromium through Playwright; yields a ``Browser``."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def py_percent_to_ipynb(source: Path, target: Path, parameters: dict | None = None) -> Path:
    """Convert a jupytext ``py:percent`` file to ``.ipynb``, injecting ``parameters``.

    The parameters are injected as papermill injects them (a cell tagged
    ``injected-parameters`` right after the first cell tagged ``parameters``), and the notebook is
    bound to the ``python3`` kernel so JupyterLab does not ask for one.
    """
    import jupytext
    import nbformat

    notebook = jupytext.read(source)
    notebook.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3 (ipykernel)",
        "language": "python",
    }
    if parameters:
        tagged = [
            i
            for i, cell in enumerate(notebook.cells)
            if "parameters" in cell.metadata.get("tags", [])
        ]
        if not tagged:
            raise ValueError(f"{source}: no cell tagged 'parameters' to inject {parameters} after")
        code = "\n".join(f"{name} = {value!r}" for name, value in parameters.items())
        cell = nbformat.v4.new_code_cell(code, metadata={"tags": ["injected-parameters"]})
        notebook.cells.insert(tagged[0] + 1, cell)
    jupytext.write(notebook, target, fmt="ipynb")
    return target


KERNEL_IDLE = ".jp-Notebook-ExecutionIndicator[data-status='idle']"
# The indicator also reads idle for a moment before the kernel is connected; this asks the
# notebook's session itself.
KERNEL_READY_JS = """() => {
    const w = window.jupyterapp && window.jupyterapp.shell.currentWidget;
    const kernel = w && w.sessionContext && w.sessionContext.isReady && w.sessionContext.session
        && w.sessionContext.session.kernel;
    return !!kernel && kernel.status === 'idle' && kernel.connectionStatus === 'connected';
}"""


def open_notebook(browser, server: LabServer, name: str, *, timeout_ms: float = 60_000):
    """Open ``name`` (relative to the server root) in JupyterLab; wait for an idle kernel.

    Each notebook gets a workspace of its own (named after it), so a server that already
    showed another notebook does not open that one again beside it.

    Returns the Playwright ``Page``.
    """
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.set_default_timeout(timeout_ms)
    workspace = "".join(c if c.isalnum() else "-" for c in Path(name).stem)
    page.goto(server.url(f"lab/workspaces/{workspace}/tree/{name}"))
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell")
    page.wait_for_function(KERNEL_READY_JS)
    page.wait_for_selector(KERNEL_IDLE)
    return page


def run_all_cells(page, *, timeout_ms: float = 120_000) -> None:
    """Run every cell (JupyterLab's ``notebook:run-all-cells``) and wait until all are done."""
    page.wait_for_function(KERNEL_READY_JS)
    # Not awaited: the command's promise settles only when the last cell is done, and
    # page.evaluate has no timeout of its own; the prompt check below has one.
    page.evaluate("() => { window.jupyterapp.commands.execute('notebook:run-all-cells'); }")
    # Prompts read "[*]:" while queued or running and "[n]:" once done; wait until all are done.
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.wait_for_function(
            """() => {
                const prompts = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')];
                return prompts.length > 0 && prompts.every(p => /\\[\\d+\\]/.test(p.textContent));
            }""",
            timeout=timeout_ms,
        )
    except PlaywrightTimeout:
        prompts = page.locator(".jp-CodeCell .jp-InputPrompt").all_inner_texts()
        raise AssertionError(
            f"cells did not finish within {timeout_ms / 1000:.0f} s: prompts "
            f"{prompts}; errors {cell_errors(page)}"
        ) from None
    page.wait_for_selector(KERNEL_IDLE, timeout=timeout_ms)


def cell_errors(page) -> list[str]:
    """Texts of error outputs shown in the notebook (tracebacks)."""
    return page.locator(
        ".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr'],"
        " .jp-RenderedText[data-mime-type='application/vnd.jupyter.error']"
    ).all_inner_texts()


def press_slider(page, description: str, key: str, times: int) -> None:
    """Focus the handle of the slider labelled ``description`` and press ``key`` ``times`` times."""
    slider = page.locator(
        ".widget-slider", has=page.locator(f".widget-label:text-is('{description}')")
    )
    handle = slider.locator(".noUi-handle")
    handle.focus()
    for _ in range(times):
        handle.press(key)


def slider_readout(page, description: str) -> str:
    """Text of the readout beside the slider labelled ``description``."""
    slider = page.locator(
        ".widget-slider", has=page.locator(f".widget-label:text-is('{description}')")
    )
    return slider.locator(".widget-readout").inner_text().strip()
