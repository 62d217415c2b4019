# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     notebook_metadata_filter: kernelspec,jupytext,-jupytext.text_representation.jupytext_version
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 01 Preprocessing: from raw recordings to time-normalised arm motions
#
# Lee & Spiers record the right arm with three MetaMotionS+ IMUs (upper arm, forearm, back of
# the hand), clean the logged Euler angles of their discontinuities and noise, reconstruct the
# arm, split each drink into reaching, drinking and returning and down-sample it to 150 samples.
# Their recordings are not public, so this notebook shows every step on two sources:
#
# * a **SYNTHETIC** trial of the paper's protocol (`drinklib.synth.protocol`: known ground truth,
#   written as MetaMotion CSVs by a realistic sensor model) for the IMU signals;
# * a **real** human drinking trial of the UE-ADL database (Vicon markers) for the arm, both
#   through the mocap path and through virtual IMUs strapped onto the same real motion.
#
# All logic lives in `drinklib`; this notebook only calls and plots (`drinklib.viz.arm_plots`,
# `drinklib.viz.plots`). Frames: body frame, metres (x forward, y left, z up, origin at the
# shoulder); angles in degrees only where the MetaMotion files log them so.
# With `SMOKE = True` every step runs on a handful of trials. Sections 2-4 need the UE-ADL
# database (found in the order `drinklib.io.ue_adl.ue_adl_search_path` lists: `$DRINKLIB_DATA`,
# `data/ue-adl` from `make data`, `../shared/data/ue-adl`); without it they print how to get
# it and the SYNTHETIC sections 1 and 5 still run.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebook01"
UE_ADL = None  # UE-ADL folder; None: the first of drinklib.io.ue_adl.ue_adl_search_path()
REAL_TRIAL = "ADL001DR1"
SEED = 0
EXPORT_FIGURES = False  # also write the figures (PNG at 2x, SVG, HTML) into OUTPUT_DIR/figures

# %%
import inspect
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
from drinklib.analysis.reference_ranges import human_reference_ranges
from drinklib.app.workflows import broken_session_copy
from drinklib.conventions import NODE_NAMES, SEGMENTS
from drinklib.errors import DataError
from drinklib.io.metamotion_session import read_imu_session
from drinklib.io.ue_adl import (
    GET_DATA_HINT,
    find_trials,
    find_ue_adl_root,
    read_adl_info,
    read_vicon_csv,
)
from drinklib.orientation import lowpass_orientation, quat_to_euler_deg, unwrap_euler_deg
from drinklib.prep.dataset import load_dataset
from drinklib.prep.pipeline import preprocess_directory
from drinklib.prep.segmentation import detect_events, hand_speed, phase_durations_s
from drinklib.reconstruct.imu import imu_to_joints
from drinklib.reconstruct.imu_model import motion_sample_index
from drinklib.reconstruct.mocap import mocap_to_joints
from drinklib.reconstruct.virtual_imu import make_virtual_session, virtual_imu_errors
from drinklib.synth import protocol as synth
from drinklib.viz.arm_plots import (
    arm_animation_figure,
    euler_figure,
    euler_jumps,
    hand_paths_figure,
    moving_part,
    phase_split_figure,
    reference_ranges_figure,
    report_figure,
    speed_profiles_figure,
)
from drinklib.viz.plots import projections_figure, show_figure, speed_figure
from IPython.display import Markdown, display

t_notebook = time.perf_counter()
out = Path(OUTPUT_DIR)
out.mkdir(parents=True, exist_ok=True)
figures = out / "figures" if EXPORT_FIGURES else None
ue_adl = Path(UE_ADL) if UE_ADL else find_ue_adl_root()
REAL = ue_adl is not None and (ue_adl / "ADLinfo.xlsx").is_file()
if REAL:
    adl_info = read_adl_info(ue_adl / "ADLinfo.xlsx")
    real_paths = find_trials(ue_adl)
    print(
        f"UE-ADL: {len(real_paths)} drinking trials of {len({p.parent.name for p in real_paths})} "
        f"participants under {ue_adl}"
    )
else:
    print(
        f"No UE-ADL database found ({ue_adl or 'none of the default places'}): sections 2-4 are "
        f"skipped; {GET_DATA_HINT}."
    )


# %% [markdown]
# ## 1 IMU Euler angles: wraps, flips and noise (SYNTHETIC trial)
#
# MetaMotion boards log `pitch` (±180°), `roll` (±90°) and `heading` (0..360°). Heading wraps
# from 360 to 0 whenever the arm turns through north, and near roll = ±90° the device output
# jumps to the other Euler triple of the same rotation (pitch and heading leap by 180°). We make
# a few SYNTHETIC trials of the paper's protocol and pick the one whose raw angles jump the most.
# Cleaning, as the IMU path does it: each row is turned into a rotation
# (`read_metamotion_csv`), the three sensors are aligned on epoch (`read_imu_session`), the
# rotations are low-passed (`lowpass_orientation`, the cut-off of `imu_to_joints`), and for
# display the angles are made continuous (`unwrap_euler_deg`: nearest multiple of 360° and the
# nearer of the two triples).

# %%
synth_dir = out / "synthetic_protocol"
protocol = synth.generate_protocol(synth_dir, seed=SEED, n_participants=1, n_bottles=3, n_demos=1)
recordings = {d: read_imu_session(d) for d in protocol.trial_dirs}
n_jumps = {
    d: sum(int(euler_jumps(st.euler_deg).sum()) for st in rec.streams.values())
    for d, rec in recordings.items()
}
trial_dir = max(n_jumps, key=n_jumps.get)
rec = recordings[trial_dir]
cutoff_hz = inspect.signature(imu_to_joints).parameters["cutoff_hz"].default
name = f"SYNTHETIC {trial_dir.relative_to(synth_dir)}"

stages = {
    "raw (as logged)": {},
    "unwrapped": {},
    f"aligned + {cutoff_hz:g} Hz low-pass + unwrapped": {},
}
rows = []
for seg in SEGMENTS:
    st = rec.streams[seg]
    t_raw = st.epoch_s - rec.start_epoch_s
    unwrapped = unwrap_euler_deg(st.euler_deg)
    cleaned = unwrap_euler_deg(
        quat_to_euler_deg(lowpass_orientation(rec.orientation[seg], rec.rate_hz, cutoff_hz))
    )
    for stage, values in zip(
        stages, ((t_raw, st.euler_deg), (t_raw, unwrapped), (rec.time_s, cleaned))
    ):
        stages[stage][seg] = values
    rows.append(
        (
            seg,
            st.path.name,
            len(st.epoch_s),
            f"{t_raw[0]:+.3f}",
            euler_jumps(st.euler_deg).sum(axis=0).tolist(),
            euler_jumps(unwrapped).sum(axis=0).tolist(),
        )
    )
display(
    pd.DataFrame(
        rows,
        columns=[
            "segment",
            "file",
            "rows",
            "start vs common clock (s)",
            "jumps raw [p, r, h]",
            "jumps unwrapped [p, r, h]",
        ],
    )
)
show_figure(
    euler_figure(stages, title=f"{name}: MetaMotion Euler angles, raw -> unwrapped -> cleaned"),
    "euler",
    figures,
)

# %% [markdown]
# The crosses mark sample-to-sample changes above 90° (10 ms): no arm moves that fast, they are
# wraps and branch flips. After unwrapping none are left and the angles are continuous; the
# low-pass removes the sensor noise and the sensors now share one clock (each board starts at a
# different epoch, so the raw curves begin at different times).

# %% [markdown]
# ## 2 The reconstructed arm: mocap path and virtual-IMU path (real UE-ADL trial)
#
# The mocap path (`mocap_to_joints`) estimates shoulder, elbow and wrist centres functionally from
# the marker clusters and uses the hand-cluster centroid as the hand node. For the IMU path we
# strap three simulated MetaMotion boards onto the same real motion (`make_virtual_session`:
# rigid with the marker clusters, realistic noise, heading offsets and drift, mounting errors,
# start delays; the session is SYNTHETIC sensor data of real motion), read the CSVs back and
# reconstruct with `imu_to_joints` (segment lengths and calibration pose from the mocap start
# window). Press *Play*.

# %%
if not REAL:
    print(f"skipped: needs the UE-ADL data; {GET_DATA_HINT}")
else:
    real_path = next((p for p in real_paths if p.stem == REAL_TRIAL), real_paths[0])
    mocap = read_vicon_csv(real_path)
    arm = mocap_to_joints(mocap, adl_info.get(mocap.participant))
    rate = arm.rate_hz
    session = make_virtual_session(
        real_path, out / "virtual_imu" / real_path.stem, np.random.default_rng(SEED)
    )
    vrec = read_imu_session(session, rate_hz=rate)
    imu = imu_to_joints(vrec)
    # The virtual boards start at random delays: put the IMU samples on the motion's clock.
    keep, idx = motion_sample_index(vrec, rate, len(arm.joints))
    t_arm = idx / rate
    mocap_joints, imu_joints = arm.joints[idx], imu.joints[keep]
    error_mm = np.linalg.norm(imu_joints - mocap_joints, axis=-1) * 1000.0
    error_rel_mm = (
        np.linalg.norm(
            (imu_joints - imu_joints[:, :1]) - (mocap_joints - mocap_joints[:, :1]), axis=-1
        )
        * 1000.0
    )

    lengths = arm.info["segment_length_mm"]
    ref = arm.info.get("adlinfo_length_mm", {})
    display(
        Markdown(
            f"**{real_path.name}** ({mocap.participant}, "
            f"{'right' if mocap.hand == 'R' else 'left'} hand"
            f"{', mirrored into the right-arm frame' if arm.mirrored else ''}): "
            f"{len(mocap.frame)} frames at {rate:g} Hz. "
            "Mocap segment lengths (median): "
            + ", ".join(
                f"{s} {lengths[s]:.0f} mm" + (f" (ADLinfo {ref[s]:.0f} mm)" if s in ref else "")
                for s in SEGMENTS
            )
            + "."
        )
    )
    show_figure(
        arm_animation_figure(
            {"mocap": mocap_joints, "virtual IMU (SYNTHETIC sensors)": imu_joints},
            t_arm,
            step=10 if SMOKE else 4,
            title=f"real UE-ADL {real_path.stem}: mocap vs virtual-IMU (SYNTHETIC sensors) "
            "reconstruction",
        ),
        "arm_3d",
        figures,
    )


# %% [markdown]
# Per-joint error of the IMU path against the mocap joints. The IMU path has no trunk sensor and
# holds the shoulder at the origin, so the shoulder "error" is the real shoulder's own motion;
# the shoulder-relative error (both skeletons translated onto the same shoulder) is the part the
# orientations cause.

# %%
if not REAL:
    print(f"skipped: needs the UE-ADL data; {GET_DATA_HINT}")
else:
    show_figure(
        speed_figure(
            {j: (t_arm, error_mm[:, i]) for i, j in enumerate(NODE_NAMES)},
            y_title="error (mm)",
            title=f"real UE-ADL {real_path.stem}: IMU-path joint error vs mocap "
            "(SYNTHETIC sensors)",
        ),
        "joint_error",
        figures,
    )
    summary = virtual_imu_errors([real_path], np.random.default_rng(SEED))
    display(
        pd.DataFrame(
            {
                "median (mm)": np.median(error_mm, axis=0),
                "95th pct (mm)": np.percentile(error_mm, 95, axis=0),
                "shoulder-relative median (mm)": np.median(error_rel_mm, axis=0),
                "virtual_imu_errors median (mm)": [summary["median_mm"][j] for j in NODE_NAMES],
            },
            index=list(NODE_NAMES),
        ).round(1)
    )


# %% [markdown]
# ## 3 The phase split on the hand speed profile
#
# `detect_events` finds movement onset and offset (3 % of the peak hand speed, the UE-ADL
# authors' threshold), the grasp and the release (the slow stretches before lift-off and after
# put-down) and the mouth (middle of the highest stretch). `time_normalise` then resamples
# onset -> grasp to 30 samples and grasp -> release to 120 (the model's 30-frame input and its
# 4 x 30-frame rollout), the return release -> offset to a separate 30. The dots on the top curve
# are where the 180 normalised samples fall in time.

# %%
if not REAL:
    print(f"skipped: needs the UE-ADL data; {GET_DATA_HINT}")
else:
    _, speed = hand_speed(arm.joints, rate)
    events = detect_events(arm.joints, rate, path=real_path)
    durations = phase_durations_s(events, rate)
    show_figure(
        phase_split_figure(
            np.arange(len(speed)) / rate,
            speed,
            events,
            title=f"real UE-ADL {real_path.stem}: events and time normalisation",
        ),
        "phases",
        figures,
    )
    print("events (samples):", events)
    print("reach {:.2f} s, drink {:.2f} s, return {:.2f} s".format(*durations))


# %% [markdown]
# ## 4 Real vs SYNTHETIC
#
# The synthetic motion model is calibrated against the real UE-ADL trials. Here both are run
# through the same event detection and measures (`human_reference_ranges`: 5th, 50th and 95th
# percentiles): real trials as reconstructed by the mocap path, synthetic trials as their ground
# truth joints (what the motion model produces, before any sensor).

# %%
if not REAL:
    print(f"skipped: needs the UE-ADL data; {GET_DATA_HINT}")
else:
    t0 = time.perf_counter()
    real_subset = real_paths[:: max(1, len(real_paths) // 3)][:3] if SMOKE else real_paths
    real_arms, real_failed = [], []
    for p in real_subset:
        try:
            trial = read_vicon_csv(p)
            real_arms.append(mocap_to_joints(trial, adl_info.get(trial.participant)))
        except DataError as exc:
            real_failed.append(f"{p.name}: {exc}")
    if SMOKE:
        synth_trials = [synth.read_truth(d) for d in protocol.trial_dirs]
    else:
        big = synth.generate_protocol(
            out / "synthetic_calibration", seed=SEED + 1, n_participants=5, n_bottles=6, n_demos=2
        )
        synth_trials = [synth.read_truth(d) for d in big.trial_dirs]
    print(
        f"{len(real_arms)} real trials reconstructed ({len(real_failed)} rejected), "
        f"{len(synth_trials)} SYNTHETIC trials; {time.perf_counter() - t0:.1f} s"
    )
    for line in real_failed:
        print("  rejected:", line)

    ranges = {
        "real (UE-ADL)": human_reference_ranges(real_arms),
        "SYNTHETIC": human_reference_ranges([(tr.joints, tr.rate_hz) for tr in synth_trials]),
    }
    shown = {
        "real (UE-ADL)": [(a.info["path"], a.joints, a.rate_hz) for a in real_arms],
        "SYNTHETIC": [(f"trial {i}", tr.joints, tr.rate_hz) for i, tr in enumerate(synth_trials)],
    }
    paths, speeds = {}, {}
    for group, items in shown.items():
        paths[group], speeds[group] = {}, {}
        for label, joints, r in items[:: max(1, len(items) // 12)][:12]:
            m = moving_part(joints, r)
            if m is not None:
                paths[group][Path(label).stem], speeds[group][Path(label).stem] = m
    show_figure(
        hand_paths_figure(paths, title="hand paths, onset -> offset: real UE-ADL vs SYNTHETIC"),
        "hand_paths",
        figures,
    )
    show_figure(
        projections_figure(
            {g: list(p.values()) for g, p in paths.items()},
            title="the same hand paths in the sagittal and frontal planes",
        ),
        "hand_paths_projections",
        figures,
    )
    show_figure(
        speed_profiles_figure(speeds, title="hand speed profiles: real UE-ADL vs SYNTHETIC"),
        "speed_profiles",
        figures,
    )


# %%
if not REAL:
    print(f"skipped: needs the UE-ADL data; {GET_DATA_HINT}")
else:
    metrics = {
        "reach_s": "reach (s)",
        "drink_s": "drink (s)",
        "return_s": "return (s)",
        "total_s": "onset -> offset (s)",
        "peak_speed_m_s": "peak hand speed (m/s)",
        "sparc": "SPARC",
        "curvature_1_m": "median curvature (1/m)",
        "n_speed_peaks": "speed peaks",
    }
    show_figure(
        reference_ranges_figure(
            ranges, metrics, title="calibration ranges (5-50-95 %): real UE-ADL vs SYNTHETIC"
        ),
        "ranges",
        figures,
    )
    table = pd.DataFrame(
        {
            f"{g} {q}": [ranges[g][k][i] for k in metrics]
            for g in ranges
            for i, q in enumerate(("p5", "p50", "p95"))
        },
        index=list(metrics.values()),
    )
    real_r, syn_r = ranges["real (UE-ADL)"], ranges["SYNTHETIC"]
    table["SYNTHETIC p50 within real p5..p95"] = [
        real_r[k][0] <= syn_r[k][1] <= real_r[k][2] for k in metrics
    ]
    display(table.round(3))
    print(
        "trials with events:",
        {g: int(ranges[g]["n_trials"][0]) for g in ranges},
        "rejected by the event detection:",
        {g: int(ranges[g]["n_rejected"][0]) for g in ranges},
    )


# %% [markdown]
# How to read this: each bar spans the 5th to 95th percentile over trials, the dot is the median.
# The last column of the table says, per measure, whether the synthetic median lies inside the
# real trials' 5-95 % range; where it does not, the motion model (`drinklib.synth.motion`) is off
# for that measure. In smoke mode both groups hold only three trials, so the ranges mean little.

# %% [markdown]
# ## 5 Batch preprocessing with a report
#
# `preprocess_directory` runs every recording of a directory through read -> reconstruct ->
# events -> time normalisation, writes the dataset NPZ (only accepted trials) and a JSON report,
# and rejects bad recordings with an error that names the file and the place in it, instead of
# stopping. The input here: a few SYNTHETIC MetaMotion sessions and two deliberately broken
# copies of one of them (a non-number in a data row; a CSV cut off in its last row).

# %%
batch_in = out / "batch_input"
if batch_in.exists():
    shutil.rmtree(batch_in)  # only what this notebook wrote there before
batch = synth.generate_protocol(
    batch_in,
    seed=SEED + 2,
    n_participants=1,
    n_bottles=2 if SMOKE else 6,
    n_demos=1 if SMOKE else 2,
)

src = batch.trial_dirs[0]
broken_session_copy(src, batch_in / "broken" / "bad_value", "upperarm", "bad_value")
broken_session_copy(src, batch_in / "broken" / "truncated", "forearm", "truncated")
report = preprocess_directory("metamotion", batch_in, out / "batch.npz", progress=False)
show_figure(
    report_figure(
        report,
        relative_to=batch_in,
        title=f"batch report: {report['n_accepted']} accepted, "
        f"{report['n_rejected']} rejected (SYNTHETIC sessions, {report['seconds']:.1f} s)",
    ),
    "report",
    figures,
)
for r in report["rejected"]:
    print("REJECTED", r["error"])
ds = load_dataset(out / "batch.npz")
print(
    f"dataset {out / 'batch.npz'}: joints {ds.joints.shape}, "
    f"return_joints {ds.return_joints.shape}, "
    f"synthetic {bool(ds.synthetic.all())}; report {out / 'batch.report.json'}"
)

# %% [markdown]
# ## 6 The joint centres checked against anatomy (real UE-ADL static trials)
#
# Each participant's static calibration trial carries markers the task trials lack: the humeral
# epicondyles (`LEP`, `MEP`) and the wrist styloids (`SPR`, `SPU`). Their midpoints are the
# anatomical elbow and wrist centres. `preprocess_directory` expresses them in the upper-arm and
# forearm cluster frames (cluster pose from the static trial's own cluster markers) and reports
# their distance to the functional centres (`drinklib.reconstruct.anatomy`). Targets: elbow
# ≤ 20 mm, wrist ≤ 15 mm (median over arms). The offset columns say where a difference lies: for
# the elbow the SARA axis tilt and the distance along and off that axis, for the wrist the
# proximodistal, radioulnar and volar parts. With `SMOKE = True` only the participant of
# `REAL_TRIAL` is checked.

# %%
if REAL:
    anat_report = preprocess_directory(
        "ue-adl", real_path.parent if SMOKE else ue_adl, out / "ue_adl_drink.npz", progress=False
    )
    # one row per joint; infer_objects: the transposed columns are typed again, so they round
    display(pd.DataFrame(anat_report["anatomical_summary"]).T.infer_objects().round(1))
    display(
        pd.DataFrame(anat_report["anatomical_check"])
        .drop(columns="static_frames")
        .set_index(["participant", "arm", "joint"])
        .round(1)
    )
    for item in anat_report["anatomical_errors"]:
        print("CHECK SKIPPED", item["error"])

# %% [markdown]
# How to read this: the elbow centre is the SCoRE point of forearm vs upper arm (the forearm
# cluster turns with pronation as well as flexion, which makes that point observable); the
# wrist's functional centre lies volar of the styloid-marker midpoint on every arm, so its miss
# is a systematic offset between the rotation centre and the skin-marker landmarks, not scatter.

# %%
print(f"notebook ran in {time.perf_counter() - t_notebook:.1f} s (SMOKE={SMOKE})")
