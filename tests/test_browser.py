"""The slider notebooks in a real browser: JupyterLab on loopback, headless Chromium, Run All, one slider moved.

Every lecture with a slider (01, 02, 03, 04, 05, 09; 06 has none) is opened, run top to bottom, saved, and one
slider is moved with the keyboard: the cell's figure must be redrawn and no traceback may appear. Notebook 05's
sparsity slider is checked in depth (the layer sizes in its caption follow Eq. 3.60). The notebooks run in test
mode (small budgets); ``widgets.interact`` builds the same sliders in every mode (docs/course.md). One JupyterLab
server serves a temporary
copy of ``notebooks/`` with its own settings, workspaces and runtime folders, so nothing is written into the
repository or the user's Jupyter set-up. Chromium is Debian's (``.ci/run`` installs it); playwright only drives
it and never downloads a browser of its own. Without Chromium or playwright the browser test is skipped.

Select it with ``python -m pytest -m browser``; it also runs by default.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import nbformat
import pytest

from trikaya_lite import pruning
from trikaya_lite.course import widgets

REPO = Path(__file__).resolve().parents[1]
SPARSITY_NOTEBOOK = "05_pruning_lottery_tickets.ipynb"


@dataclass(frozen=True)
class SliderCase:
    """A lecture and the slider the browser test moves in it (by its description label)."""

    notebook: str
    slider: str
    key: str = "ArrowRight"


SLIDER_CASES = [
    SliderCase("01_mdps_returns_bellman.ipynb", "gamma", "ArrowLeft"),
    SliderCase("02_ddpg.ipynb", "tau"),
    SliderCase("03_constraint_manifolds_casadi.ipynb", "q1"),
    SliderCase("04_atacom.ipynb", "K_c", "ArrowLeft"),
    SliderCase("09_does_the_manifold_make_tickets.ipynb", "zeta", "ArrowLeft"),
]


@dataclass(frozen=True)
class BrowserTestConfig:
    """Time limits, generous for a machine whose two cores are busy (the notebook takes ~17 s on a quiet one)."""

    server_start_s: float = 180.0  # JupyterLab answers /api/status
    kernel_ready_s: float = 180.0  # the notebook is open and its kernel idle, before Run All
    run_all_s: float = 600.0  # Run All until every code cell has its execution count
    slider_redraw_s: float = 180.0  # the kernel redraws the figure after the slider moved
    save_s: float = 60.0  # the saved notebook shows every cell's outputs
    action_ms: int = 60_000  # any single click, key press or element lookup
    shutdown_s: float = 30.0  # JupyterLab stops after /api/shutdown, then its group is killed
    slider_presses: int = 3  # key presses on a slider handle (notebook 05's zeta: 0.99 -> 0.96)
    viewport: tuple[int, int] = (1400, 1000)


CONFIG = BrowserTestConfig()
# What works for Debian's chromium on this closed network (docs of the machine): without the networking flags
# Chromium keeps trying to reach Google's hosts.
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
# JupyterLab settings that make the page deterministic: every cell attached to the DOM (the default
# 'contentVisibility' and 'full' windowing modes detach or skip off-screen cells) and no news pop-up.
LAB_SETTINGS = {
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false", "checkForUpdates": False},
}
CAPTION = re.compile(r"zeta = ([\d.]+), R = (\d+): ticket \[([\d, ]+)\] of the full \[([\d, ]+)\]")
ERROR_LINE = re.compile(r"Traceback \(most recent call last\)|^\w*(Error|Exception): ", re.MULTILINE)


@dataclass
class Server:
    url: str
    token: str
    process: subprocess.Popen
    root: Path
    log: Path


# ---------------------------------------------------------------------------------- the two switches it relies on
def test_interact_builds_live_widgets_in_test_mode(monkeypatch):
    import ipywidgets as W

    monkeypatch.setenv("TRIKAYA_TEST_MODE", "1")
    monkeypatch.setattr("IPython.display.display", lambda *objects, **kwargs: None)
    monkeypatch.setattr("IPython.display.DisplayHandle.display", lambda self, obj, **kwargs: None)
    result = widgets.interact(lambda x=1: None, x=W.IntSlider(value=4, min=0, max=9))
    assert [child.description for child in result.widget.children if hasattr(child, "value")] == ["x"]
    assert "widget-interact" in result.widget._dom_classes


def test_the_sparsity_figure_is_shown_below_its_layer_sizes_as_text(monkeypatch, capsys):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    zeta = 0.9
    widgets.show(widgets.plot_sparsity(zeta, 3))
    shown_zeta, ticket, full = _parse_caption(capsys.readouterr().out)
    assert shown_zeta == zeta and ticket == list(pruning.short_hidden(full, zeta))
    assert len(shown) == 1 and shown[0].data[:4] == b"\x89PNG"


# ---------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def chromium() -> str:
    """Debian's Chromium, or the test is skipped (with playwright missing too)."""
    candidates = [path for path in ("/usr/bin/chromium", shutil.which("chromium")) if path]
    executable = next((path for path in candidates if os.access(path, os.X_OK)), None)
    if executable is None:
        pytest.skip("no Chromium: neither /usr/bin/chromium nor `chromium` on PATH (.ci/run installs Debian's)")
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install -r environment.txt)")
    return executable


@pytest.fixture(scope="module")
def jupyterlab(chromium, tmp_path_factory) -> Server:
    """JupyterLab on a free loopback port with a random token, serving a temporary copy of notebooks/."""
    tmp_path = tmp_path_factory.mktemp("jupyterlab")
    root = tmp_path / "notebooks"
    shutil.copytree(REPO / "notebooks", root)
    home = tmp_path / "jupyter"
    for name, settings in LAB_SETTINGS.items():
        path = home / "lab-settings" / name
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps(settings))
    port, token = _free_port(), secrets.token_hex(16)
    # The kernels talk to the server over Unix sockets in a short folder of their own, not TCP: a TCP kernel's
    # ports are picked free and bound later, and a notebook kernel of another pytest worker can take one in
    # between (CI, 2026-12-24: "ZMQError: Address already in use", the kernel never became ready). A socket's
    # path must stay under ~107 characters, hence a folder directly in the temporary directory.
    runtime = Path(tempfile.mkdtemp(prefix="tk-jr-"))
    env = {
        **os.environ,
        "TRIKAYA_TEST_MODE": "1",
        "MPLBACKEND": "module://matplotlib_inline.backend_inline",  # the root conftest sets Agg
        "JUPYTER_CONFIG_DIR": str(home / "config"),
        "JUPYTER_RUNTIME_DIR": str(runtime),
        "IPYTHONDIR": str(home / "ipython"),
    }
    command = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        "--ServerApp.ip=127.0.0.1",
        f"--ServerApp.port={port}",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={root}",
        f"--LabApp.user_settings_dir={home / 'lab-settings'}",
        f"--LabApp.workspaces_dir={home / 'workspaces'}",
        "--LabApp.extension_manager=readonly",
        "--KernelManager.transport=ipc",
    ]
    if os.geteuid() == 0:  # CI and these machines run as root; JupyterLab refuses without it
        command.append("--allow-root")
    log = tmp_path / "jupyterlab.log"
    with log.open("w") as log_file:
        # a session of its own: the server and its kernels form one process group, killed together at the end
        process = subprocess.Popen(
            command,
            cwd=root,
            env=env,
            stdout=log_file,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
    server = Server(f"http://127.0.0.1:{port}", token, process, root, log)
    try:
        _wait_until_answering(server)
        yield server
    finally:
        _stop(server)
        shutil.rmtree(runtime, ignore_errors=True)


@pytest.fixture(autouse=True)
def _one_kernel_at_a_time(request):
    """After each browser test, shut the server's kernels down: the next notebook gets the cores to itself."""
    yield
    if "jupyterlab" in request.fixturenames:
        server = request.getfixturevalue("jupyterlab")
        with contextlib.suppress(OSError, ValueError):
            for session in json.loads(_api(server, "/api/sessions")):
                _api(server, f"/api/sessions/{session['id']}", method="DELETE")


@pytest.fixture
def page(chromium, tmp_path):
    """A page of headless Chromium with a fresh profile."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path / "chromium-profile"),
            executable_path=chromium,
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": CONFIG.viewport[0], "height": CONFIG.viewport[1]},
        )
        try:
            page = context.pages[0] if context.pages else context.new_page()
            page.set_default_timeout(CONFIG.action_ms)
            yield page
        finally:
            context.close()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _api(server: Server, path: str, method: str = "GET") -> bytes:
    request = urllib.request.Request(
        f"{server.url}{path}", method=method, headers={"Authorization": f"token {server.token}"}
    )
    with urllib.request.urlopen(request, timeout=10) as response:
        return response.read()


def _wait_until_answering(server: Server) -> None:
    deadline = time.monotonic() + CONFIG.server_start_s
    while time.monotonic() < deadline:
        if server.process.poll() is not None:
            pytest.fail(f"JupyterLab exited with {server.process.returncode}:\n{_tail(server.log)}")
        with contextlib.suppress(OSError):
            _api(server, "/api/status")
            return
        time.sleep(0.5)
    pytest.fail(f"JupyterLab did not answer within {CONFIG.server_start_s:.0f} s:\n{_tail(server.log)}")


def _stop(server: Server) -> None:
    """Ask JupyterLab to shut down (it stops its kernels), then kill whatever is left of its process group."""
    if server.process.poll() is None:
        with contextlib.suppress(OSError):
            _api(server, "/api/shutdown", method="POST")
        with contextlib.suppress(subprocess.TimeoutExpired):
            server.process.wait(CONFIG.shutdown_s)
    group = server.process.pid
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(group, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and _group_alive(group):
            time.sleep(0.1)
    if server.process.poll() is None:
        server.process.wait(5)


def _group_alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
        return True
    except ProcessLookupError:
        return False


def _tail(path: Path, lines: int = 40) -> str:
    return "\n".join(path.read_text(errors="replace").splitlines()[-lines:]) if path.exists() else "(no log)"


@contextlib.contextmanager
def _screenshot_on_failure(page, server: Server, tmp_path: Path):
    from playwright.sync_api import Error as PlaywrightError

    try:
        yield
    except BaseException:
        shot = tmp_path / "failure.png"
        try:
            page.screenshot(path=str(shot), full_page=True)
            print(f"screenshot of the page at the failure: {shot}")
        except PlaywrightError as error:  # the page may be gone; the log still helps
            print(f"no screenshot ({error})")
        print(f"JupyterLab log {server.log}, last lines:\n{_tail(server.log)}")
        raise


# ---------------------------------------------------------------------------------- the page
def _wait_for(page, predicate, seconds: float, what: str):
    """Poll ``predicate()`` until it returns something truthy; fail naming ``what`` after ``seconds``."""
    deadline = time.monotonic() + seconds
    while True:
        result = predicate()
        if result:
            return result
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {seconds:.0f} s waiting for {what}")
        page.wait_for_timeout(250)


def _kernel_status(page) -> str | None:
    return page.locator(".jp-NotebookPanel .jp-Notebook-ExecutionIndicator").first.get_attribute("data-status")


def _output_texts(page) -> list[str]:
    return page.locator(".jp-NotebookPanel .jp-OutputArea-output").all_inner_texts()


def _errors_shown(page) -> list[str]:
    return [text[:2000] for text in _output_texts(page) if ERROR_LINE.search(text)]


def _kernel_connected_and_idle(server: Server, notebook: str) -> bool:
    """The server's view: the notebook has a session whose kernel is idle, with the page connected to it.

    Before the page is connected the execution indicator also reads 'idle', and Run All then opens the
    'Select Kernel' dialog instead of running anything.
    """
    sessions = json.loads(_api(server, "/api/sessions"))
    return any(
        s["path"].endswith(notebook)
        and s["kernel"]["execution_state"] == "idle"
        and s["kernel"].get("connections", 1) > 0
        for s in sessions
    )


def _run_state(page, code_cells: int) -> str | None:
    """'done' once every code cell has an execution count and the kernel is idle; 'error' on a traceback,
    'dialog' when JupyterLab asks something (nothing runs until it is answered)."""
    if _errors_shown(page):
        return "error"
    if page.locator(".jp-Dialog").count():
        return "dialog"
    prompts = [
        text.strip() for text in page.locator(".jp-NotebookPanel .jp-CodeCell .jp-InputPrompt").all_inner_texts()
    ]
    numbered = len(prompts) == code_cells and all(re.fullmatch(r"\[\d+\]:", p) for p in prompts)
    return "done" if numbered and _kernel_status(page) == "idle" else None


def _open_notebook(page, server: Server, notebook: str) -> None:
    # a workspace of its own, reset: the page shows this notebook alone, whatever the server opened before
    page.goto(f"{server.url}/lab/workspaces/{Path(notebook).stem}/tree/{notebook}?reset&token={server.token}")
    page.locator(".jp-NotebookPanel .jp-Notebook").wait_for(state="visible")
    _wait_for(
        page,
        lambda: (
            page.locator(".jp-Dialog").count() == 0
            and _kernel_status(page) == "idle"
            and _kernel_connected_and_idle(server, notebook)
        ),
        CONFIG.kernel_ready_s,
        "the notebook's kernel to start, idle and connected to the page, with no dialog open",
    )


def _menu(page, menu: str, command: str) -> None:
    """Click a main-menu item, found by its command id (the same in every theme)."""
    page.locator(".lm-MenuBar-item", has_text=re.compile(rf"^{menu}$")).click()
    page.locator(f".lm-Menu-item[data-command='{command}']").click()


def _slider_interact(page, label: str):
    """The code cell whose interact box has a slider labelled ``label``, and that slider's row."""
    row = page.locator(".widget-slider").filter(has=page.locator(".widget-label", has_text=re.compile(rf"^{label}$")))
    box = page.locator(".widget-interact").filter(has=row)
    return page.locator(".jp-CodeCell").filter(has=box), row


def _shown(cell) -> tuple[str, str]:
    """The caption (a text/plain output) and the figure (the img's data URL) below the interact's controls.

    ``widgets.interact`` shows both as plain outputs of the cell and replaces them through their display ids
    when a slider moves (no Output widget: issue 20, section 1)."""
    outputs = cell.locator(".jp-OutputArea-output")  # each carries its mime type as data-mime-type
    caption = " ".join(cell.locator(".jp-OutputArea-output[data-mime-type='text/plain']").all_inner_texts()).strip()
    images = outputs.locator("img")
    return caption, images.first.get_attribute("src") if images.count() == 1 else ""


def _parse_caption(caption: str) -> tuple[float, list[int], tuple[int, ...]]:
    match = CAPTION.search(caption)
    assert match, f"the sparsity output shows no layer sizes: {caption!r}"
    return (
        float(match.group(1)),
        [int(v) for v in match.group(3).split(",")],
        tuple(int(v) for v in match.group(4).split(",")),
    )


def _saved_code_cells(server: Server, notebook: str) -> list[nbformat.NotebookNode] | None:
    """The code cells of the notebook as JupyterLab saved it, once every one has an execution count.

    None while the file is being written (JupyterLab truncates it, then writes), so the wait retries.
    """
    try:
        saved = nbformat.read(server.root / notebook, as_version=4)
    except (nbformat.reader.NotJSONError, ValueError):
        return None
    cells = [cell for cell in saved.cells if cell.cell_type == "code"]
    return cells if all(cell.execution_count for cell in cells) else None


# ---------------------------------------------------------------------------------- the tests
def _run_all_and_save(page, server: Server, notebook: str) -> None:
    """Open ``notebook``, Run All, wait for every cell, save; no cell may show or store an error."""
    code_cells = sum(
        cell.cell_type == "code" for cell in nbformat.read(REPO / "notebooks" / notebook, as_version=4).cells
    )
    started = time.monotonic()
    _open_notebook(page, server, notebook)
    _menu(page, "Run", "runmenu:run-all")  # Run > Run All Cells
    state = _wait_for(page, lambda: _run_state(page, code_cells), CONFIG.run_all_s, f"Run All of {notebook} to finish")
    assert state != "dialog", f"JupyterLab opened a dialog: {page.locator('.jp-Dialog').first.inner_text()!r}"
    assert state == "done", f"a cell of {notebook} shows a traceback:\n" + "\n---\n".join(_errors_shown(page))
    print(f"{notebook}: Run All took {time.monotonic() - started:.0f} s from opening the page")
    # the server's view of the run: save, and every code cell of the saved copy ran without an error output
    _menu(page, "File", "docmanager:save")
    saved = _wait_for(
        page,
        lambda: _saved_code_cells(server, notebook),
        CONFIG.save_s,
        f"the saved {notebook} to hold every cell's execution count",
    )
    errors = [o for cell in saved for o in cell.outputs if o.output_type == "error"]
    assert not errors, f"error outputs in the saved {notebook}: {[(o.ename, o.evalue) for o in errors]}"


def _move(row, key: str):
    """Press ``key`` on the slider handle of ``row``; return the readout before and once it has changed."""
    readout = row.locator(".widget-readout")
    before = readout.inner_text().strip()
    handle = row.get_by_role("slider")
    handle.focus()
    for _ in range(CONFIG.slider_presses):
        handle.press(key)
    after = _wait_for(
        row.page,
        lambda: (readout.inner_text().strip() != before) and readout.inner_text().strip(),
        CONFIG.action_ms / 1000,
        f"the readout of the slider to move from {before}",
    )
    return before, after


@pytest.mark.browser
@pytest.mark.parametrize("case", SLIDER_CASES, ids=lambda case: case.notebook[:2])
def test_a_lecture_runs_in_jupyterlab_and_its_slider_redraws_the_figure(jupyterlab, page, tmp_path, case):
    with _screenshot_on_failure(page, jupyterlab, tmp_path):
        _run_all_and_save(page, jupyterlab, case.notebook)
        cell, row = _slider_interact(page, case.slider)
        assert cell.count() == 1, (
            f"expected one cell with a {case.slider!r} slider in {case.notebook}, found {cell.count()}"
        )
        _, image_before = _wait_for(
            page,
            lambda: _shown(cell) if _shown(cell)[1] else None,
            CONFIG.slider_redraw_s,
            f"the figure below the {case.slider!r} slider",
        )
        before, after = _move(row, case.key)
        _, image_after = _wait_for(
            page,
            lambda: _shown(cell)[1] not in ("", image_before) and _shown(cell),
            CONFIG.slider_redraw_s,
            f"the figure to be redrawn at {case.slider} = {after}",
        )
        assert image_after.startswith("data:image/png;base64,")
        assert not _errors_shown(page), "a traceback after moving the slider:\n" + "\n---\n".join(_errors_shown(page))
        print(f"{case.notebook}: {case.slider} {before} -> {after}, figure redrawn")


@pytest.mark.browser
def test_notebook_05_runs_in_jupyterlab_and_its_sparsity_slider_redraws(jupyterlab, page, tmp_path):
    started = time.monotonic()
    with _screenshot_on_failure(page, jupyterlab, tmp_path):
        _run_all_and_save(page, jupyterlab, SPARSITY_NOTEBOOK)
        box, zeta_row = _slider_interact(page, "zeta")
        assert box.count() == 1, f"expected one cell with a 'zeta' slider, found {box.count()}"
        readout = zeta_row.locator(".widget-readout")
        zeta_before = float(readout.inner_text())
        caption_before, image_before = _wait_for(
            page,
            lambda: _shown(box) if all(_shown(box)) else None,
            CONFIG.slider_redraw_s,
            "the sparsity caption and figure",
        )
        shown_zeta, ticket_before, full = _parse_caption(caption_before)
        assert shown_zeta == pytest.approx(zeta_before, abs=5e-3)

        _, zeta_after = _move(zeta_row, "ArrowLeft")
        zeta_after = float(zeta_after)
        assert zeta_after < zeta_before

        def redrawn_at_the_new_zeta():
            caption, image = _shown(box)
            match = CAPTION.search(caption)
            return (caption, image) if match and abs(float(match.group(1)) - zeta_after) < 5e-3 and image else None

        caption_after, image_after = _wait_for(
            page,
            redrawn_at_the_new_zeta,
            CONFIG.slider_redraw_s,
            f"the sparsity output to be redrawn at zeta = {zeta_after}",
        )
        _, ticket_after, full_after = _parse_caption(caption_after)
        assert full_after == full
        assert ticket_after == list(pruning.short_hidden(full, zeta_after)), caption_after
        assert ticket_after != ticket_before, (caption_before, caption_after)
        assert image_after.startswith("data:image/png;base64,") and image_after != image_before
        assert not _errors_shown(page), "a traceback after moving the slider:\n" + "\n---\n".join(_errors_shown(page))
        box.screenshot(path=str(tmp_path / "sparsity_slider.png"))  # for a person to look at
        print(
            f"zeta {zeta_before} -> {zeta_after}: ticket {ticket_before} -> {ticket_after}; "
            f"{time.monotonic() - started:.0f} s in the browser; the slider: {tmp_path / 'sparsity_slider.png'}"
        )
