"""``docs/results.md`` from the result files of the runs: every table, with the command that made
it.

One command regenerates the page (run from the repository root)::

    python -m drinklib.app.results_doc --out docs/results.md

It reads the JSON files the runs write (their format is the contract, not any Python object):

* ``figures/results_per_participant.json`` -- ``drinklib figures --results-runs ...`` (the
  README's hero figure): held-out MPJPE per participant of the model and every baseline;
* ``crossval.json`` -- ``drinklib crossval`` (tables of
  :func:`drinklib.studies.reports.crossval_markdown`);
* ``headroom.json`` -- ``drinklib headroom`` (tables of
  :func:`drinklib.studies.reports.headroom_markdown`);
* ``study.json`` -- ``drinklib evaluate --landmark-study`` (the landmark generator's study, read
  through :class:`drinklib.studies.results.LandmarkStudyResult`).

A source that is not there gets a section saying which command writes it; nothing is made up.
Paths are as given (relative paths stay relative, so the page does not name a local folder).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats

from drinklib.errors import DataError
from drinklib.fileio import atomic_write_text, read_json

if TYPE_CHECKING:
    from drinklib.studies.results import LandmarkStudyResult

MODEL_KEY = "one-shot STS-GCN (model)"
"""The model's name in ``results_per_participant.json`` (``drinklib.app.figures``)."""


def _mean_ci(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and 95 % t-interval across groups (participants) of ``values`` (P,)."""
    m = float(np.mean(values))
    if len(values) < 2:
        return m, m, m
    half = float(
        stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / np.sqrt(len(values))
    )
    return m, m - half, m + half


def _wilcoxon(a: np.ndarray, b: np.ndarray) -> float:
    """Paired two-sided Wilcoxon p of ``a`` vs ``b`` (1 when they agree everywhere)."""
    return float(stats.wilcoxon(a, b).pvalue) if np.any(a != b) else 1.0


def per_participant_section(result: dict) -> str:
    """Markdown of a ``results_per_participant.json``: per method the mean over participants with
    its 95 % t-interval (as the hero figure draws it), the participants on which the model is
    better and the paired Wilcoxon p against the model, then the per-participant values."""
    table = result["mpjpe_mm"]
    if MODEL_KEY not in table:
        raise KeyError(f"mpjpe_mm/{MODEL_KEY}")
    people = sorted(table[MODEL_KEY])
    model = np.array([table[MODEL_KEY][p] for p in people], float)
    rows = []
    for method, values in table.items():
        v = np.array([values[p] for p in people], float)
        m, lo, hi = _mean_ci(v)
        worst = people[int(np.argmax(v))]
        versus = (
            ("-", "-")
            if method == MODEL_KEY
            else (f"{int((v > model).sum())}/{len(people)}", f"{_wilcoxon(v, model):.2g}")
        )
        rows.append(
            (m, f"| {method} | {m:.1f} | {lo:.1f}–{hi:.1f} | {versus[0]} | {versus[1]} | {worst} |")
        )
    lines = [
        f"Runs: {', '.join(f'`{r}`' for r in result.get('runs', []))}; data "
        f"`{result.get('data', '?')}`. Unit: {result.get('unit', 'mm')}. "
        f"{len(people)} participants.",
        "",
        "| method | mean MPJPE mm | 95 % CI (t, across participants) | participants model "
        "better | Wilcoxon p vs model (unadjusted) | worst participant |",
        "|---|---|---|---|---|---|",
    ]
    lines += [r for _, r in sorted(rows)]
    lines += [
        "",
        "Per participant (mm):",
        "",
        "| participant | " + " | ".join(table) + " |",
        "|---" * (len(table) + 1) + "|",
    ]
    lines += [f"| {p} | " + " | ".join(f"{table[m][p]:.1f}" for m in table) + " |" for p in people]
    return "\n".join(lines) + "\n"


def crossval_section(path: Path) -> str:
    """The tables ``drinklib crossval`` writes to ``crossval.md``, from its ``crossval.json``."""
    from drinklib.studies.reports import crossval_markdown
    from drinklib.studies.results import read_crossval

    return crossval_markdown(read_crossval(path))


def headroom_section(path: Path) -> str:
    """The tables ``drinklib headroom`` writes to ``headroom.md``, from its ``headroom.json``."""
    from drinklib.conventions import ACCURACY_BAR
    from drinklib.studies.reports import headroom_markdown
    from drinklib.studies.results import read_headroom

    return headroom_markdown(read_headroom(path), ACCURACY_BAR)


def study_section(result: LandmarkStudyResult) -> str:
    """Markdown of a landmark-study ``study.json`` (``summarise_study``): MPJPE over the 150
    frames and per phase, naturalness of the drink against the human IQR, the discriminator,
    duration errors, the texture weights chosen per split and the duration ceiling."""
    natural = result.naturalness
    human = natural.get("human", {})
    label = "SYNTHETIC data; " if result.synthetic else ""
    lines = [
        f"{label}{result.n_trials} trials, {len(result.splits)} splits × "
        f"{len(result.seeds)} seed(s); MPJPE = mean over participants of their mean, "
        "then over seeds. Naturalness on the first seed's raw drink hand paths.",
        "",
        "| method | MPJPE 150 frames mm | SD over seeds | reach mm | drink mm | speed peaks "
        "| SPARC | hysteresis cm^2 | discriminator bal. acc. |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def nat(method, metric, scale=1.0, fmt=".2f"):
        row = natural.get(method, {}).get(metric)
        return "-" if row is None else f"{row['median'] * scale:{fmt}}"

    if human:
        iqr = {m: human[m]["human_iqr"] for m in human if isinstance(human[m], dict)}
        lines.append(
            "| human (median [IQR]) | - | - | - | - | "
            + " | ".join(
                f"{nat('human', m, s, f)} [{iqr[m][0] * s:{f}}, {iqr[m][1] * s:{f}}]"
                for m, s, f in (
                    ("n_speed_peaks", 1, ".1f"),
                    ("sparc", 1, ".2f"),
                    ("hysteresis_closed_m2", 1e4, ".1f"),
                )
            )
            + " | - |"
        )
    for method, r in sorted(result.mpjpe.items(), key=lambda kv: kv[1]["mpjpe_mm"]):
        disc = natural.get(method, {}).get("discriminator_accuracy")
        lines.append(
            f"| {method} | {r['mpjpe_mm']:.1f} | {r['mpjpe_sd_over_seeds_mm']:.1f} | "
            f"{r['reach_mm']:.1f} | {r['drink_mm']:.1f} | "
            f"{nat(method, 'n_speed_peaks', 1, '.1f')} | {nat(method, 'sparc')} | "
            f"{nat(method, 'hysteresis_closed_m2', 1e4, '.1f')} | "
            f"{'-' if disc is None else f'{disc:.3f}'} |"
        )
    lines += [
        "",
        "| durations | reach median relative error | drink median relative error |",
        "|---|---|---|",
    ]
    lines += [
        f"| {m} | {100 * d['reach_median_rel_error']:.1f} % | "
        f"{100 * d['drink_median_rel_error']:.1f} % |"
        for m, d in result.durations.items()
    ]
    chosen = result.selected
    if chosen:
        lines += [
            "",
            "Chosen per split (on its validation / non-test participants): "
            + "; ".join(
                f"{s['split']} seed {s['seed']}: {s['variant']}, texture {s['texture']:g}"
                for s in chosen
            )
            + ".",
        ]
    ceiling = result.duration_ceiling
    if ceiling:
        lines += [
            "",
            "Duration ceiling: "
            + "; ".join(
                f"{phase}: {100 * c['between_share']:.0f} % of the log-duration variance between "
                f"people, own other trials' median off by "
                f"{_percent(c['own_median_rel_error'])}, other people's by "
                f"{_percent(c['others_median_rel_error'])}"
                for phase, c in ceiling.items()
            )
            + ".",
        ]
    return "\n".join(lines) + "\n"


def _percent(value) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def read_object(path: Path, what: str) -> dict:
    """A result JSON object (:func:`drinklib.fileio.read_json`); DataError when it is not one."""
    result = read_json(path, what=what)
    if not isinstance(result, dict):
        raise DataError(path, "is not a JSON object", expected=what)
    return result


def per_participant_file(path: Path) -> str:
    """:func:`per_participant_section` of the file ``path``."""
    return per_participant_section(
        read_object(
            path, "the results_per_participant.json that drinklib figures --results-runs writes"
        )
    )


def study_file(path: Path) -> str:
    """:func:`study_section` of the file ``path``, read through
    :class:`drinklib.studies.results.LandmarkStudyResult`."""
    from drinklib.studies.results import read_landmark_study

    return study_section(read_landmark_study(path))


def shots_file(path: Path) -> str:
    """The tables of the K-shot personalisation study (``shots.json``)."""
    from drinklib.studies.shots_report import shots_markdown

    body = shots_markdown(read_object(path, "the shots.json that drinklib crossval --shots writes"))
    return body.split("\n", 2)[2]  # the page gives the section its own title


@dataclass(frozen=True)
class Source:
    """One section of the page: the JSON it reads (``render`` takes its path and returns the
    section's markdown) and the command that writes that JSON."""

    flag: str
    default: str
    title: str
    command: str
    render: Callable[[Path], str]
    note: str = ""


SOURCES = (
    Source(
        "per-participant",
        "figures/results_per_participant.json",
        "Held-out MPJPE per participant (the README's figure; seed-0 runs)",
        "make figures RUN=outputs/final/crossval/runs/m0/fold1_s0 DATA=outputs/final/ue_adl.npz"
        " RESULTS_RUNS='outputs/final/crossval/runs/m0/fold*_s0' "
        "CROSSVAL=outputs/final/crossval/crossval.json",
        per_participant_file,
        "after the `drinklib crossval` command of the next section. These are its seed-0 runs "
        "alone; the cross-validation table averages every seed, so its numbers differ from "
        "these by a few tenths of a mm.",
    ),
    Source(
        "crossval",
        "outputs/final/crossval/crossval.json",
        "Cross-validation: the drink from the reach on unseen people",
        "drinklib crossval --data outputs/final/ue_adl.npz --out outputs/final/crossval "
        "--folds 4 --seeds 2 --jobs 2 --select-texture",
        crossval_section,
    ),
    Source(
        "headroom",
        "outputs/final/headroom_d4/headroom.json",
        "What the data allow: oracles and a participant learning curve",
        "drinklib headroom --data outputs/final/ue_adl.npz --out outputs/final/headroom_d4 "
        "--draws 4 --model-epochs 40 --landmark-epochs 400 --jobs 2",
        headroom_section,
    ),
    Source(
        "study",
        "outputs/final/landmarks/study.json",
        "The whole motion from landmarks (landmark generator study)",
        "drinklib evaluate --landmark-study outputs/final/landmarks --data "
        "outputs/final/ue_adl.npz --folds 4 --seeds 2 --proxy-epochs 40 --select-texture",
        study_file,
    ),
    Source(
        "shots",
        "outputs/final/shots/shots.json",
        "K-shot personalisation: a person's style and pace from one to three of their drinks",
        "drinklib crossval --data outputs/final/ue_adl.npz --out outputs/final/shots "
        "--folds 4 --seeds 2 --shots 0 1 2 3 --draws 3 --jobs 2",
        shots_file,
        "Method and use: `docs/personalisation.md`.",
    ),
)

HEADER = """# Results (generated)

Generated by `python -m drinklib.app.results_doc --out docs/results.md` from the result files of
the runs; do not edit by hand. Each section names the file it was read from and the command that
writes that file. A section whose file was not there when the page was generated says so: run its
command (they need the real UE-ADL data, `docs/data.md`, and take minutes to tens of minutes on
2 cores), then this page's command again. What the numbers mean, and the studies behind them:
`docs/studies.md`.
"""


def render(paths: dict[str, Path | None]) -> str:
    """The whole page. ``paths`` maps a :data:`SOURCES` flag to its JSON file (None or a missing
    file: the section says which command writes it). A file that is there but lacks a field the
    tables need raises :class:`DataError` naming the file and the field."""
    parts = [HEADER]
    for src in SOURCES:
        path = paths.get(src.flag)
        parts.append(f"## {src.title}\n")
        if path is None or not Path(path).is_file():
            parts.append(
                f"Not generated here: `{path or src.default}` was not found. It is "
                f"written by\n\n    {src.command}\n"
            )
            continue
        try:
            body = src.render(Path(path))
        except (KeyError, TypeError, IndexError) as exc:
            raise DataError(
                path,
                f"lacks the field {exc} (or it has the wrong type)",
                expected="the JSON its command writes (above)",
            ) from None
        note = f"{src.note}\n\n" if src.note else ""
        parts.append(f"From `{path}`, written by\n\n    {src.command}\n\n{note}{body}")
    return "\n".join(parts)


def main(argv=None) -> int:
    """Command line: ``python -m drinklib.app.results_doc [--out FILE] [--SOURCE PATH ...]``."""
    p = argparse.ArgumentParser(
        prog="python -m drinklib.app.results_doc",
        description="Write docs/results.md from the runs' result JSON files.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("docs/results.md"), help="page to write")
    for src in SOURCES:
        p.add_argument(
            f"--{src.flag}", type=Path, default=Path(src.default), help=f"{src.title}: JSON file"
        )
    args = p.parse_args(argv)
    try:
        text = render({s.flag: getattr(args, s.flag.replace("-", "_")) for s in SOURCES})
        atomic_write_text(args.out, text)
    except DataError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {args.out}: cannot write it ({exc.strerror or exc})", file=sys.stderr)
        return 4
    found = [s.flag for s in SOURCES if getattr(args, s.flag.replace("-", "_")).is_file()]
    print(f"wrote {args.out} ({', '.join(found) or 'no sources found'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
