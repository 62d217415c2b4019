"""Fig. 2 of ``drinklib figures``: the run's STS-GCN as a block diagram with recorded shapes."""

from __future__ import annotations

import plotly.graph_objects as go
import torch

from drinklib.learn.model import count_parameters


def architecture_rows(run) -> list[list[str]]:
    """Tensor shapes through ``run``'s model during one ``generate``, from forward hooks.

    Parameters
    ----------
    run : drinklib.learn.train.TrainedRun

    Returns
    -------
    list of [module, input shape, output shape, calls, parameters] rows in first-call order
    (shapes of the first call; ``calls`` counts the autoregressive reuse), then a row for the
    whole ``generate``: one reach (1, 30, 4, 3) m in, the drink (1, 120, 4, 3) m out.
    """
    model = run.model
    rows: dict[str, list[str]] = {}
    calls: dict[str, int] = {}
    handles = []

    def hook(name):
        def record(module, inputs, output):
            calls[name] = calls.get(name, 0) + 1
            if name not in rows:
                rows[name] = [
                    name,
                    str(tuple(inputs[0].shape)),
                    str(tuple(output.shape)),
                    f"{count_parameters(module):,}",
                ]

        return record

    for name, module in model.named_modules():
        # Encoder / decoder layers and the whole network: the level the paper's diagram shows.
        depth = name.count(".")
        if name and (depth == 0 or (depth == 2 and name.split(".")[1] in ("encoder", "decoder"))):
            handles.append(module.register_forward_hook(hook(name)))
    cfg = model.config
    reach = torch.zeros(1, cfg.input_frames, cfg.n_nodes, 3)
    try:
        generated = model.generate(reach)
    finally:
        for h in handles:
            h.remove()
    table = [[*r[:3], str(calls[name]), r[3]] for name, r in rows.items()]
    table.append(
        [
            "generate (metres in / out)",
            str(tuple(reach.shape)),
            str(tuple(generated.shape)),
            "1",
            f"{count_parameters(model):,} total",
        ]
    )
    return table


def _box(fig, x0, x1, y0, y1, text, *, fill, line="#333333", size=12) -> None:
    fig.add_shape(
        type="rect",
        x0=x0,
        x1=x1,
        y0=y0,
        y1=y1,
        fillcolor=fill,
        line={"color": line, "width": 1.5},
        layer="below",
    )
    fig.add_annotation(
        x=(x0 + x1) / 2,
        y=(y0 + y1) / 2,
        text=text,
        showarrow=False,
        font={"size": size, "color": "#111111"},
    )


def _arrow(fig, x0, y0, x1, y1, text: str = "") -> None:
    fig.add_annotation(
        x=x1,
        y=y1,
        ax=x0,
        ay=y0,
        xref="x",
        yref="y",
        axref="x",
        ayref="y",
        showarrow=True,
        arrowhead=3,
        arrowsize=1.3,
        arrowwidth=2,
        arrowcolor="#333333",
        text=text,
        font={"size": 11},
    )


def _stage_panel(
    fig, x0: float, x1: float, title: str, labels: list[str], *, fill: str, line: str
) -> None:
    """One model stage of Fig. 2: a coloured panel from x0 to x1 titled ``title``, one white box
    per layer label stacked top to bottom inside it (axis units of the 100 x 60 canvas)."""
    fig.add_shape(
        type="rect",
        x0=x0,
        x1=x1,
        y0=14,
        y1=57,
        fillcolor=fill,
        line={"color": line, "width": 2},
        layer="below",
    )
    fig.add_annotation(x=(x0 + x1) / 2, y=55, text=title, showarrow=False, font={"size": 12})
    step = 38 / max(1, len(labels))
    for k, text in enumerate(labels):
        y1 = 52 - k * step
        _box(fig, x0 + 2, x1 - 2, y1 - step + 1.2, y1, text, fill="#ffffff", line=line, size=10)


def architecture_figure(rows: list[list[str]], config, *, title: str):
    """Block diagram of the run's STS-GCN with the shapes :func:`architecture_rows` recorded:
    reach in, encoder layers, latent, decoder layers, frames out and, for the autoregressive
    model, the rollout loop that feeds each 30 generated frames back ``config.rollout_steps``
    times (Lee & Spiers Fig. 2); the one-shot model's decoder gives all 120 frames in one pass.

    Parameters
    ----------
    rows : output of :func:`architecture_rows` (module, input shape, output shape, calls,
        parameters).
    config : drinklib.learn.model.ModelConfig
        The run's model config (``name``, ``rollout_steps``, ``template``,
        ``dct_coefficients``).
    title : str

    Returns
    -------
    plotly Figure on a 100 x 60 canvas (axes hidden): shapes are boxes, annotations the text.
    """
    encoder = [r for r in rows if ".encoder." in r[0]]
    decoder = [r for r in rows if ".decoder." in r[0]]
    whole = rows[-1]
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=[0, 100],
            y=[0, 60],
            mode="markers",
            marker={"opacity": 0},
            hoverinfo="skip",
            showlegend=False,
        )
    )
    _draw_layers(fig, encoder, decoder, whole)
    if config.name == "ar-stsgcn":
        _draw_rollout(fig, whole, config.rollout_steps)
    else:
        _draw_one_pass(fig, whole, config)
    fig.add_annotation(
        x=50,
        y=3,
        showarrow=False,
        font={"size": 11, "color": "#555555"},
        text=f"{whole[4].removesuffix(' total')} parameters in total; B batch, C channels, "
        "T frames, V = 4 joints (shoulder, elbow, wrist, hand); shapes recorded with forward "
        "hooks",
    )
    fig.update_xaxes(visible=False, range=[0, 100])
    fig.update_yaxes(visible=False, range=[0, 60])
    fig.update_layout(
        title=title, plot_bgcolor="white", margin={"l": 10, "r": 10, "t": 50, "b": 10}, height=620
    )
    return fig


def _draw_layers(fig, encoder: list, decoder: list, whole: list) -> None:
    """Reach in, the encoder's GCN layers, the latent and the decoder's TCN layers, left to
    right with arrows between them (and one to the output box)."""
    _box(
        fig,
        1,
        14,
        30,
        42,
        f"<b>reach</b><br>30 frames<br>{whole[1]}<br>(B, T, V, xyz) m",
        fill="#f0f0f0",
    )
    _arrow(fig, 14, 36, 18, 36)
    _stage_panel(
        fig,
        18,
        44,
        "<b>STS-GCN encoder</b> (space-time graph conv.)",
        [
            f"GCN layer {k + 1}: {shape_in} -> {shape_out}<br>{params} parameters"
            for k, (_, shape_in, shape_out, _, params) in enumerate(encoder)
        ],
        fill="#deebf7",
        line="#3182bd",
    )
    _arrow(fig, 44, 36, 48, 36)
    _box(
        fig,
        48,
        58,
        30,
        42,
        f"<b>latent</b><br>{encoder[-1][2] if encoder else ''}<br>(B, C, T, V)",
        fill="#f0f0f0",
    )
    _arrow(fig, 58, 36, 62, 36)
    _stage_panel(
        fig,
        62,
        84,
        "<b>TCN decoder</b> (time as channels)",
        [
            f"TCN layer {k + 1}: {shape_out}<br>{params} parameters"
            for k, (_, _, shape_out, _, params) in enumerate(decoder)
        ],
        fill="#fee6ce",
        line="#e6550d",
    )
    _arrow(fig, 84, 36, 87, 36)


def _draw_rollout(fig, whole: list, rollout_steps: int) -> None:
    """The autoregressive output (next 30 frames) and the loop that feeds it back as input."""
    _box(fig, 87, 99, 30, 42, "<b>next 30 frames</b><br>(B, 30, V, xyz) m", fill="#f0f0f0")
    # The rollout loop: output back to the input, drawn below the blocks.
    fig.add_shape(
        type="path",
        path="M 93,30 L 93,7 L 7.5,7 L 7.5,29.5",
        line={"color": "#333333", "width": 2, "dash": "dot"},
    )
    _arrow(fig, 7.5, 20, 7.5, 29.5)
    fig.add_annotation(
        x=50,
        y=9.5,
        showarrow=False,
        font={"size": 12},
        text=f"<b>autoregressive rollout x {rollout_steps}</b>: the 30 "
        f"generated frames are the next input; {rollout_steps} x 30 = "
        f"{30 * rollout_steps}-frame drink {whole[2]} m",
    )


def _draw_one_pass(fig, whole: list, config) -> None:
    """The one-shot output (the whole drink) and what shapes it (template, DCT)."""
    _box(
        fig,
        87,
        99,
        30,
        42,
        f"<b>the drink</b><br>{whole[2]}<br>(B, T, V, xyz) m",
        fill="#f0f0f0",
    )
    extras = [f"template: {config.template}"] if config.template != "none" else []
    extras += [f"{config.dct_coefficients} DCT coefficients"] if config.dct_coefficients else []
    fig.add_annotation(
        x=50,
        y=9.5,
        showarrow=False,
        font={"size": 12},
        text="<b>one pass</b> (no rollout): the decoder gives all "
        f"{whole[2].split(',')[1].strip()} frames at once"
        + (f"; {', '.join(extras)} (ModelConfig)" if extras else ""),
    )


__all__ = ["architecture_rows", "architecture_figure"]
