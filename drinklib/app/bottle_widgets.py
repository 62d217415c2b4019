"""plotly ``FigureWidget`` classes that share one copy of plotly's widget bundle in a page.

A plotly ``FigureWidget`` is an anywidget: its JavaScript (plotly.js and the widget code, several
MB) is a synced trait, ``_esm``, so a notebook that stores widget state (papermill and nbclient
do by default; JupyterLab with "save widget state") holds one copy per figure -- the bottle
view's three figures tripled the executed notebook 06 -- and the browser evaluates it once per
figure. :func:`figure_widget_classes` gives two subclasses: the first carries the bundle and, in
one added line, hands the bundle's default export (the widget factory, called once per figure
by anywidget) to the page (``globalThis``); the second carries a few lines that wait for it and
re-export it. A view makes its first figure of the first class and the others of the second.

When the bundle's last ``export { ... as default }`` cannot be found (another plotly build),
both classes are plain ``FigureWidget`` s: each figure carries its own copy, as before.
"""

from __future__ import annotations

import functools
import json
import re

import plotly.graph_objects as go

SHARED_KEY = "__drinklibPlotlyFigureWidget"
"""The ``globalThis`` property the bundle-carrying figure publishes its default export under."""
_BORROW_ESM = f"""const key = {json.dumps(SHARED_KEY)};
const shared = await new Promise((resolve) => {{
  const look = () => (globalThis[key] ? resolve(globalThis[key]) : setTimeout(look, 20));
  look();
}});
export default shared;
"""
_EXPORT = re.compile(r"export\s*\{([^{}]*)\}")
_DEFAULT = re.compile(r"^\s*([A-Za-z_$][\w$]*)\s+as\s+default\s*$")


def publishing_esm(bundle: str) -> str | None:
    """``bundle`` with a line that publishes its default export, or None when its last export
    statement names no ``X as default`` binding."""
    exports = list(_EXPORT.finditer(bundle))
    if not exports:
        return None
    names = [_DEFAULT.match(part) for part in exports[-1].group(1).split(",")]
    found = [m.group(1) for m in names if m]
    if len(found) != 1:
        return None
    return f"{bundle}\n;globalThis[{json.dumps(SHARED_KEY)}] = {found[0]};\n"


@functools.cache
def figure_widget_classes() -> tuple[type, type]:
    """(bundle-carrying class, borrowing class); both plain ``go.FigureWidget`` as fallback."""
    esm = publishing_esm(str(go.FigureWidget._esm))
    if esm is None:
        return go.FigureWidget, go.FigureWidget
    carrier = type("BundleFigureWidget", (go.FigureWidget,), {"_esm": esm, "__module__": __name__})
    borrower = type(
        "SharedBundleFigureWidget",
        (go.FigureWidget,),
        {"_esm": _BORROW_ESM, "__module__": __name__},
    )
    return carrier, borrower
