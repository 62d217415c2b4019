"""Shared constants: node order, phase lengths, sampling rate, segment names.

Frames
------
Body frame (all joint arrays unless a docstring says otherwise): right-handed, metres,
origin at the acting shoulder's joint centre averaged over the first ``STATIC_WINDOW_S`` of the
trial, x forward (the direction the participant faces), y to the participant's left, z up.
Left-hand trials are mirrored (y -> -y) into this right-arm frame and flagged ``mirrored``.

Quaternions are scalar-last ``(x, y, z, w)`` arrays, as ``scipy.spatial.transform.Rotation``
uses; a segment orientation ``q`` maps segment-frame vectors into the parent (world/body) frame.

Time normalisation (see :mod:`drinklib.prep.segmentation`)
------------------------------------------------------
One trial -> ``N_SAMPLES = N_REACH + N_DRINK = 150`` samples: samples 0..29 are the reach
(movement onset -> grasp, both included), samples 30..149 the drink (after grasp -> release,
release included: to the mouth, tilt, back to the table). The return (after release -> movement
offset) is kept apart as ``N_RETURN = 30`` samples.
"""

NODE_NAMES = ("shoulder", "elbow", "wrist", "hand")
N_NODES = len(NODE_NAMES)

SEGMENTS = ("upperarm", "forearm", "hand")
"""IMU-carrying segments, proximal to distal; segment i spans nodes i -> i + 1."""

RATE_HZ = 100.0
N_REACH = 30
N_DRINK = 120
N_SAMPLES = N_REACH + N_DRINK
N_RETURN = 30
MODEL_INPUT_FRAMES = 30
MODEL_OUTPUT_FRAMES = 30
ROLLOUT_STEPS = N_DRINK // MODEL_OUTPUT_FRAMES

STATIC_WINDOW_S = 0.5
"""Length of the quiet start of a trial used for body-frame definition and IMU calibration."""

EVENT_NAMES = ("onset", "grasp", "mouth", "release", "offset")
"""Per-trial events, stored as sample indices at the source rate (see segmentation)."""
