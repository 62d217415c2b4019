"""Writing figures (PNG at 2x, SVG, offline HTML), showing them, and updating a widget in place."""

from __future__ import annotations

from pathlib import Path

import plotly
import plotly.graph_objects as go
from plotly.offline import get_plotlyjs

from drinklib.fileio import atomic_write, atomic_write_text


def update_in_place(widget: go.Figure, new: go.Figure) -> None:
    """Copy the data of ``new`` into ``widget`` (a FigureWidget of the same trace structure).

    Only trace data, the title and the axis ranges change, in one batched message, so the
    browser keeps the camera the user chose.

    Raises
    ------
    ValueError
        If the trace structure differs (number or types of traces).
    """
    if [t.type for t in widget.data] != [t.type for t in new.data]:
        raise ValueError(
            "figure structure changed: "
            f"{[t.type for t in widget.data]} -> {[t.type for t in new.data]}"
        )
    with widget.batch_update():
        for old, fresh in zip(widget.data, new.data):
            for key in ("x", "y", "z", "name"):
                if key in fresh and fresh[key] is not None:
                    old[key] = fresh[key]
            if fresh.type == "table":
                old.cells.values = fresh.cells.values
        widget.layout.title = new.layout.title
        for axis in ("xaxis", "yaxis", "zaxis"):
            if new.layout.scene[axis].range is not None:
                widget.layout.scene[axis].range = new.layout.scene[axis].range


PLOTLY_JS = "plotly.min.js"
"""The plotly.js bundle written once beside the HTML figures, which load it by relative path
(offline, and one 4.8 MB copy instead of one per figure)."""


def write_figure(
    fig,
    figures_dir,
    stem: str,
    *,
    width: int = 900,
    height: int = 700,
    png: bool = True,
    scale: float = 2.0,
) -> tuple[Path | None, Path]:
    """Write a plotly figure as ``<stem>.png`` + ``<stem>.svg`` (kaleido) and ``<stem>.html``.

    All files are written atomically. The PNG is rendered at ``scale`` times the layout size
    (``2`` = print / high-DPI quality); the SVG is the vector version (3D WebGL scenes are
    embedded in it as an image, which is how plotly exports them). The HTML loads
    ``plotly.min.js`` from its own directory (:data:`PLOTLY_JS`, written there if missing or
    from another plotly version), so the figures open offline.

    Parameters
    ----------
    fig : plotly Figure
    figures_dir : directory (created)
    stem : file name without suffix
    width, height : layout size in CSS pixels (the PNG has ``scale`` times as many)
    png : also write the PNG and SVG (needs Chromium for kaleido)
    scale : PNG pixel density

    Returns
    -------
    (png path or None, html path); the SVG lies beside the PNG.
    """
    figures_dir = Path(figures_dir)
    png_path = None
    if png:
        png_path = figures_dir / f"{stem}.png"
        for path, options in (
            (png_path, {"format": "png", "scale": scale}),
            (figures_dir / f"{stem}.svg", {"format": "svg"}),
        ):
            data = fig.to_image(width=width, height=height, **options)
            with atomic_write(path, "wb") as f:
                f.write(data)
    bundle = figures_dir / PLOTLY_JS
    version_stamp = figures_dir / f"{PLOTLY_JS}.version"
    if (
        not bundle.is_file()
        or not version_stamp.is_file()
        or version_stamp.read_text().strip() != plotly.__version__
    ):
        atomic_write_text(bundle, get_plotlyjs())
        atomic_write_text(version_stamp, plotly.__version__ + "\n")
    html = figures_dir / f"{stem}.html"
    atomic_write_text(html, fig.to_html(include_plotlyjs=PLOTLY_JS, full_html=True))
    return png_path, html


def show_figure(fig, stem: str, export_dir=None) -> None:
    """Show ``fig`` in the notebook and, when ``export_dir`` is given, also write it there with
    :func:`write_figure` (PNG at 2x, SVG, HTML) at its layout height."""
    if export_dir is not None:
        write_figure(fig, export_dir, stem, width=1000, height=int(fig.layout.height or 600))
    fig.show()
