"""``shots.md``: the Markdown tables of the K-shot personalisation study."""

from __future__ import annotations

UNITS = {
    "reach": ("drink MPJPE, mm (reach runs)", 1.0, "{:.1f}"),
    "landmarks": ("whole-motion MPJPE, mm (landmark runs)", 1.0, "{:.1f}"),
    "drink duration": ("drink-duration error, % (landmark runs)", 100.0, "{:.1f}"),
}


def _error_table(task: str, block: dict) -> list[str]:
    title, scale, fmt = UNITS[task]
    ks = list(block["by_k"])
    methods = sorted({m for row in block["by_k"].values() for m in row["mean"]})
    lines = [
        f"### {title}",
        "",
        "| method | " + " | ".join(f"K={k}" for k in ks) + " |",
        "|---|" + "---|" * len(ks),
    ]
    for m in methods:
        cells = [
            fmt.format(block["by_k"][k]["mean"][m] * scale)
            if m in block["by_k"][k]["mean"]
            else "-"
            for k in ks
        ]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines.append(
        "| oracle (the arm's all other trials) | "
        + " | ".join(fmt.format(block["oracle_mean"] * scale) for _ in ks)
        + " |"
    )
    return lines + [""] + _comparisons(block) + [""]


def _comparisons(block: dict) -> list[str]:
    out = []
    for k, row in block["by_k"].items():
        if "vs_naive" not in row:
            continue
        n, b, o = row["vs_naive"], row["vs_best_person_blind"], row["vs_oracle"]
        if n["ratio"] is None or b["ratio"] is None or o["ratio"] is None:
            continue
        out.append(
            f"- K={k}: personalised / naive {n['ratio']:.3f} (better for "
            f"{n['participants_model_better']} of {n['participants']} participants, "
            f"Wilcoxon p = {n['wilcoxon_p']:.3g}); / best person-blind "
            f"({row['best_person_blind']}) {b['ratio']:.3f} (p = {b['wilcoxon_p']:.3g}); "
            f"/ oracle {o['ratio']:.3f}"
        )
    return out


def _naturalness_table(nat: dict) -> list[str]:
    lines = [
        "### Naturalness (hand path of the drink)",
        "",
        "| methods compared | method | trials | speed peaks | SPARC | discriminator |",
        "|---|---|---|---|---|---|",
    ]
    for group, entry in nat.items():
        h = entry["human"]
        lines.append(
            f"| {group} | human (median [IQR]) | {entry['trials']} | "
            f"{h['n_speed_peaks_median']:.1f} [{h['n_speed_peaks_iqr'][0]:.1f}, "
            f"{h['n_speed_peaks_iqr'][1]:.1f}] | {h['sparc_median']:.2f} "
            f"[{h['sparc_iqr'][0]:.2f}, {h['sparc_iqr'][1]:.2f}] | - |"
        )
        for m, e in entry.items():
            if m in ("human", "trials") or e.get("discriminator_balanced_accuracy") is None:
                continue
            lines.append(
                f"| | {m} | | {e['n_speed_peaks_median']:.1f} | "
                f"{e['sparc_median']:.2f} | {e['discriminator_balanced_accuracy']:.3f} |"
            )
    return lines + [""]


def _population_lines(settings: list) -> list[str]:
    """What the population (K = 0) predictors chose on each job's validation participants."""
    if not settings:
        return []

    def values(key):
        return ", ".join(
            "/".join(f"{v:g}" for v in s[key]) if isinstance(s[key], list) else f"{s[key]:g}"
            for s in settings
        )

    return [
        "The population (K = 0) predictors `model`, `generator` and `generator pace` are "
        "what `drinklib generate` ships (`RUN/population.json`, drinklib.learn.population), "
        "their settings chosen on each job's validation participants, never its test ones; "
        "`(run texture)` / `ridge pace` are the runs alone. Per job: reach texture "
        f"{values('reach_texture')}; landmark texture {values('landmark_texture')}; "
        f"generator weight against the warped mean {values('landmark_blend')}; pace shrinkage "
        f"toward the median (reach/drink) {values('pace_shrink')}.",
        "",
    ]


def shots_markdown(summary: dict) -> str:
    """The study's tables (errors by K per task, paired comparisons, naturalness, spread)."""
    label = "SYNTHETIC data. " if summary["synthetic"] else "Real data. "
    head = [
        f"## K-shot personalisation ({label.strip()})",
        "",
        f"{label}{summary['participants']} participants, {summary['folds']} participant "
        f"folds x {summary['seeds']} seeds, {summary['draws']} draws of the demos per arm "
        "and K; errors are means over participants of per-participant means; the demos are "
        "K trials of the held-out arm (participant + hand), the rest are generated "
        "(`drinklib crossval --shots`).",
        "",
    ]
    body = _population_lines(summary.get("population", []))
    for task, block in summary["errors"].items():
        body += _error_table(task, block)
    body += _naturalness_table(summary["naturalness"])
    if "style_spread" in summary:
        s = summary["style_spread"]
        body.append(
            f"Sampled styles (K = 0) of the same trial are {s['samples_mm']:.1f} mm apart "
            f"(mean pairwise MPJPE of the drink); the mean drinks of different arms are "
            f"{s['people_mm']:.1f} mm apart (ratio {s['ratio']:.2f})."
        )
    return "\n".join(head + body) + "\n"
