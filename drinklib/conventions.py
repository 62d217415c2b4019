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

SEGMENT_LENGTH_RANGE_M = {"upperarm": (0.1, 0.6), "forearm": (0.1, 0.6), "hand": (0.02, 0.3)}
"""Plausible adult segment lengths (m, ``hand`` = wrist -> hand node); a value outside is a unit
mix-up (millimetres labelled metres) or a bad reconstruction, refused with a DataError."""

RATE_HZ = 100.0
N_REACH = 30
N_DRINK = 120
N_SAMPLES = N_REACH + N_DRINK
GRASP_FRAME = N_REACH - 1
"""Frame of the time-normalised trial at the grasp: the last reach frame, where the drink starts."""
N_RETURN = 30
MODEL_INPUT_FRAMES = 30
MODEL_OUTPUT_FRAMES = 30
ROLLOUT_STEPS = N_DRINK // MODEL_OUTPUT_FRAMES

STATIC_WINDOW_S = 0.5
"""Length of the quiet start of a trial used for body-frame definition and IMU calibration."""

EVENT_NAMES = ("onset", "grasp", "mouth", "release", "offset")
"""Per-trial events, stored as sample indices at the source rate (see segmentation)."""

COMB_EVENT_NAMES = ("onset", "head", "top", "neck", "offset")
"""The same five slots for the combing-hair task (:mod:`drinklib.prep.comb_events`): the reach
ends with the hand at the head, the main movement is the stroke over the top of the head down to
the neck, then the return."""

TASK_EVENT_NAMES = {"drink": EVENT_NAMES, "comb": COMB_EVENT_NAMES}
"""Task -> its event names. Every task fills the same contract: event 0 -> 1 is the reach
(``N_REACH`` samples), 1 -> 3 the main movement (``N_DRINK``), 3 -> 4 the return (``N_RETURN``);
event 2 marks the middle of the main movement."""

DISCRIMINATOR_BAR = 0.75
"""Balanced accuracy of the participant-grouped human-vs-generated discriminator at or under which
generated motions count as human-like (the project's bar; 0.5 = indistinguishable)."""

ACCURACY_BAR = 0.75
"""MPJPE ratio, generator over the best non-learned baseline on unseen participants, at or under
which a learned generator earns its place (the bar of issues 9 and 10)."""
