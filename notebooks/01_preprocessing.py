# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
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
# * a **SYNTHETIC** trial of the paper's protocol (`drinklib.synth.protocol`: known ground truth, written
#   as MetaMotion CSVs by a realistic sensor model) for the IMU signals;
# * a **real** human drinking trial of the UE-ADL database (Vicon markers) for the arm, both
#   through the mocap path and through virtual IMUs strapped onto the same real motion.
#
# All logic lives in `drinklib`; this notebook only calls and plots (`drinklib.viz.arm_plots`,
# `drinklib.viz.plots`). Frames: body frame, metres (x forward, y left, z up, origin at the
# shoulder); angles in degrees only where the MetaMotion files log them so.
# With `SMOKE = True` every step runs on a handful of trials.

# %% tags=["parameters"]
SMOKE = False
OUTPUT_DIR = "../outputs/notebook01"
UE_ADL = None          # UE-ADL root; None: $DRINKLIB_SHARED/data/ue-adl, else ../../shared/data/ue-adl
REAL_TRIAL = "ADL001DR1"
SEED = 0
EXPORT_PNG = False     # also write the figures as PNG (kaleido) into OUTPUT_DIR/figures

# %%
import inspect
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import Markdown, display

from drinklib.synth import protocol as synth
from drinklib.viz.arm_plots import (arm_animation_figure, euler_figure, euler_jumps, hand_paths_figure,
                                phase_split_figure, reference_ranges_figure, report_figure,
                                speed_profiles_figure)
from drinklib.conventions import NODE_NAMES, SEGMENTS
from drinklib.prep.dataset import load_dataset
from drinklib.errors import DataError
from drinklib.fileio import atomic_write
from drinklib.io.metamotion import read_imu_session
from drinklib.io.ue_adl import find_drinking_trials, read_adl_info, read_vicon_csv
from drinklib.analysis.metrics import human_reference_ranges
from drinklib.orientation import lowpass_orientation, quat_to_euler_deg, unwrap_euler_deg
from drinklib.prep.pipeline import preprocess_directory
from drinklib.viz.plots import speed_figure
from drinklib.reconstruct.imu import imu_to_joints
from drinklib.reconstruct.mocap import mocap_to_joints
from drinklib.prep.segmentation import detect_events, hand_speed, phase_durations_s
from drinklib.reconstruct.virtual_imu import make_virtual_session, virtual_imu_errors

t_notebook = time.perf_counter()
out = Path(OUTPUT_DIR)
out.mkdir(parents=True, exist_ok=True)
figures = out / "figures"
if UE_ADL is None:
    shared = Path(os.environ.get("DRINKLIB_SHARED", Path.cwd().parent.parent / "shared"))
    UE_ADL = shared / "data" / "ue-adl"
ue_adl = Path(UE_ADL)
if not (ue_adl / "ADLinfo.xlsx").exists():
    raise FileNotFoundError(f"UE-ADL data not found at {ue_adl}; set DRINKLIB_SHARED or UE_ADL")
adl_info = read_adl_info(ue_adl / "ADLinfo.xlsx")
real_paths = find_drinking_trials(ue_adl)
print(f"UE-ADL: {len(real_paths)} drinking trials of {len({p.parent.name for p in real_paths})} participants "
      f"under {ue_adl}")


def show(fig, name):
    """Display a figure and, with EXPORT_PNG, save it as figures/<name>.png."""
    if EXPORT_PNG:
        figures.mkdir(parents=True, exist_ok=True)
        fig.write_image(figures / f"{name}.png", width=1200, height=fig.layout.height or 600)
    fig.show()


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
n_jumps = {d: sum(int(euler_jumps(st.euler_deg).sum()) for st in rec.streams.values())
           for d, rec in recordings.items()}
trial_dir = max(n_jumps, key=n_jumps.get)
rec = recordings[trial_dir]
cutoff_hz = inspect.signature(imu_to_joints).parameters["cutoff_hz"].default
name = f"SYNTHETIC {trial_dir.relative_to(synth_dir)}"

stages = {"raw (as logged)": {}, "unwrapped": {}, f"aligned + {cutoff_hz:g} Hz low-pass + unwrapped": {}}
rows = []
for seg in SEGMENTS:
    st = rec.streams[seg]
    t_raw = st.epoch_s - rec.start_epoch_s
    unwrapped = unwrap_euler_deg(st.euler_deg)
    cleaned = unwrap_euler_deg(quat_to_euler_deg(lowpass_orientation(rec.orientation[seg], rec.rate_hz, cutoff_hz)))
    for stage, values in zip(stages, ((t_raw, st.euler_deg), (t_raw, unwrapped), (rec.time_s, cleaned))):
        stages[stage][seg] = values
    rows.append((seg, st.path.name, len(st.epoch_s), f"{t_raw[0]:+.3f}",
                 euler_jumps(st.euler_deg).sum(axis=0).tolist(), euler_jumps(unwrapped).sum(axis=0).tolist()))
display(pd.DataFrame(rows, columns=["segment", "file", "rows", "start vs common clock (s)",
                                    "jumps raw [p, r, h]", "jumps unwrapped [p, r, h]"]))
show(euler_figure(stages, title=f"{name}: MetaMotion Euler angles, raw -> unwrapped -> cleaned"), "euler")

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
real_path = next((p for p in real_paths if p.stem == REAL_TRIAL), real_paths[0])
mocap = read_vicon_csv(real_path)
arm = mocap_to_joints(mocap, adl_info.get(mocap.participant))
rate = arm.rate_hz
session = make_virtual_session(real_path, out / "virtual_imu" / real_path.stem, np.random.default_rng(SEED))
vrec = read_imu_session(session, rate_hz=rate)
imu = imu_to_joints(vrec)
# The virtual boards start at random delays: put the IMU samples on the motion's clock.
offset_s = vrec.metadata.extra["sensor_model"]["recording_start_in_motion_time_s"]
idx = np.round((vrec.time_s + offset_s) * rate).astype(int)
keep = (idx >= 0) & (idx < len(arm.joints))
t_arm = idx[keep] / rate
mocap_joints, imu_joints = arm.joints[idx[keep]], imu.joints[keep]
error_mm = np.linalg.norm(imu_joints - mocap_joints, axis=-1) * 1000.0
error_rel_mm = np.linalg.norm((imu_joints - imu_joints[:, :1]) - (mocap_joints - mocap_joints[:, :1]), axis=-1) * 1000.0

lengths = arm.info["segment_length_mm"]
ref = arm.info.get("adlinfo_length_mm", {})
display(Markdown(
    f"**{real_path.name}** ({mocap.participant}, {'right' if mocap.hand == 'R' else 'left'} hand"
    f"{', mirrored into the right-arm frame' if arm.mirrored else ''}): {len(mocap.frame)} frames at {rate:g} Hz. "
    "Mocap segment lengths (median): " + ", ".join(
        f"{s} {lengths[s]:.0f} mm" + (f" (ADLinfo {ref[s]:.0f} mm)" if s in ref else "") for s in SEGMENTS) + "."))
show(arm_animation_figure({"mocap": mocap_joints, "virtual IMU (SYNTHETIC sensors)": imu_joints}, t_arm,
                          step=10 if SMOKE else 4,
                          title=f"real UE-ADL {real_path.stem}: mocap vs virtual-IMU (SYNTHETIC sensors) "
                                "reconstruction"), "arm_3d")

# %% [markdown]
# Per-joint error of the IMU path against the mocap joints. The IMU path has no trunk sensor and
# holds the shoulder at the origin, so the shoulder "error" is the real shoulder's own motion;
# the shoulder-relative error (both skeletons translated onto the same shoulder) is the part the
# orientations cause.

# %%
show(speed_figure({j: (t_arm, error_mm[:, i]) for i, j in enumerate(NODE_NAMES)}, y_title="error (mm)",
                  title=f"real UE-ADL {real_path.stem}: IMU-path joint error vs mocap (SYNTHETIC sensors)"),
     "joint_error")
summary = virtual_imu_errors([real_path], np.random.default_rng(SEED))
display(pd.DataFrame({
    "median (mm)": np.median(error_mm, axis=0), "95th pct (mm)": np.percentile(error_mm, 95, axis=0),
    "shoulder-relative median (mm)": np.median(error_rel_mm, axis=0),
    "virtual_imu_errors median (mm)": [summary["median_mm"][j] for j in NODE_NAMES]}, index=list(NODE_NAMES)).round(1))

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
_, speed = hand_speed(arm.joints, rate)
events = detect_events(arm.joints, rate, path=real_path)
durations = phase_durations_s(events, rate)
show(phase_split_figure(np.arange(len(speed)) / rate, speed, events,
                        title=f"real UE-ADL {real_path.stem}: events and time normalisation"), "phases")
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
def moving(joints, rate_hz):
    """Hand path and speed from onset to offset (None where no drinking events are found)."""
    try:
        ev = detect_events(joints, rate_hz)
    except DataError:
        return None
    _, v = hand_speed(joints, rate_hz)
    sl = slice(ev.onset, ev.offset + 1)
    return joints[sl, 3], (np.arange(sl.stop - sl.start) / rate_hz, v[sl])


t0 = time.perf_counter()
real_subset = real_paths[::max(1, len(real_paths) // 3)][:3] if SMOKE else real_paths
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
    big = synth.generate_protocol(out / "synthetic_calibration", seed=SEED + 1, n_participants=5, n_bottles=6, n_demos=2)
    synth_trials = [synth.read_truth(d) for d in big.trial_dirs]
print(f"{len(real_arms)} real trials reconstructed ({len(real_failed)} rejected), "
      f"{len(synth_trials)} SYNTHETIC trials; {time.perf_counter() - t0:.1f} s")
for line in real_failed:
    print("  rejected:", line)

ranges = {"real (UE-ADL)": human_reference_ranges(real_arms),
          "SYNTHETIC": human_reference_ranges([(tr.joints, tr.rate_hz) for tr in synth_trials])}
shown = {"real (UE-ADL)": [(a.info["path"], a.joints, a.rate_hz) for a in real_arms],
         "SYNTHETIC": [(f"trial {i}", tr.joints, tr.rate_hz) for i, tr in enumerate(synth_trials)]}
paths, speeds = {}, {}
for group, items in shown.items():
    paths[group], speeds[group] = {}, {}
    for label, joints, r in items[::max(1, len(items) // 12)][:12]:
        m = moving(joints, r)
        if m is not None:
            paths[group][Path(label).stem], speeds[group][Path(label).stem] = m
show(hand_paths_figure(paths, title="hand paths, onset -> offset: real UE-ADL vs SYNTHETIC"), "hand_paths")
show(speed_profiles_figure(speeds, title="hand speed profiles: real UE-ADL vs SYNTHETIC"), "speed_profiles")

# %%
metrics = {"reach_s": "reach (s)", "drink_s": "drink (s)", "return_s": "return (s)", "total_s": "onset -> offset (s)",
           "peak_speed_m_s": "peak hand speed (m/s)", "sparc": "SPARC", "curvature_1_m": "median curvature (1/m)",
           "n_speed_peaks": "speed peaks"}
show(reference_ranges_figure(ranges, metrics, title="calibration ranges (5-50-95 %): real UE-ADL vs SYNTHETIC"),
     "ranges")
table = pd.DataFrame({f"{g} {q}": [ranges[g][k][i] for k in metrics] for g in ranges
                      for i, q in enumerate(("p5", "p50", "p95"))}, index=list(metrics.values()))
real_r, syn_r = ranges["real (UE-ADL)"], ranges["SYNTHETIC"]
table["SYNTHETIC p50 within real p5..p95"] = [real_r[k][0] <= syn_r[k][1] <= real_r[k][2] for k in metrics]
display(table.round(3))
print("trials with events:", {g: int(ranges[g]["n_trials"][0]) for g in ranges},
      "rejected by the event detection:", {g: int(ranges[g]["n_rejected"][0]) for g in ranges})

# %% [markdown]
# How to read this: each bar spans the 5th to 95th percentile over trials, the dot is the median.
# The last column of the table says, per measure, whether the synthetic median lies inside the
# real trials' 5-95 % range; where it does not, the motion model (`drinklib.synth.protocol`) is off for
# that measure. In smoke mode both groups hold only three trials, so the ranges mean little.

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
    shutil.rmtree(batch_in)   # only what this notebook wrote there before
batch = synth.generate_protocol(batch_in, seed=SEED + 2, n_participants=1,
                                n_bottles=2 if SMOKE else 6, n_demos=1 if SMOKE else 2)


def broken_copy(src, dst, sensor, breaker):
    """Copy a trial directory and rewrite one sensor's CSV through ``breaker(text) -> text``."""
    for f in sorted(src.iterdir()):
        data = f.read_bytes()
        if f.suffix == ".csv" and f.name.startswith(sensor):
            data = breaker(data.decode("utf-8")).encode("utf-8")
        with atomic_write(dst / f.name, "wb") as g:
            g.write(data)


def bad_value(text, row=120):
    lines = text.split("\n")
    cells = lines[row - 1].split(",")
    cells[4] = "n/a"           # the roll column
    lines[row - 1] = ",".join(cells)
    return "\n".join(lines)


def truncated(text):
    return text.rstrip("\n")[:-12]


src = batch.trial_dirs[0]
broken_copy(src, batch_in / "broken" / "bad_value", "upperarm", bad_value)
broken_copy(src, batch_in / "broken" / "truncated", "forearm", truncated)
report = preprocess_directory("metamotion", batch_in, out / "batch.npz", progress=False)
show(report_figure(report, relative_to=batch_in, title=f"batch report: {report['n_accepted']} accepted, "
                   f"{report['n_rejected']} rejected (SYNTHETIC sessions, {report['seconds']:.1f} s)"), "report")
for r in report["rejected"]:
    print("REJECTED", r["error"])
ds = load_dataset(out / "batch.npz")
print(f"dataset {out / 'batch.npz'}: joints {ds.joints.shape}, return_joints {ds.return_joints.shape}, "
      f"synthetic {bool(ds.synthetic.all())}; report {out / 'batch.report.json'}")

# %%
print(f"notebook ran in {time.perf_counter() - t_notebook:.1f} s (SMOKE={SMOKE})")
