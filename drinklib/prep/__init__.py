"""Preparation stage: reconstructed joints -> segmented, time-normalised trials -> the dataset NPZ.

* :mod:`~drinklib.prep.segmentation` -- movement onset/offset, grasp / mouth / release events (the
  one mouth-event definition: :func:`~drinklib.prep.segmentation.mouth_frame`), 30 + 120 (+ 30)
  samples.
* :mod:`~drinklib.prep.comb_events` -- the combing-hair task's events (``--task comb``).
* :mod:`~drinklib.prep.dataset` -- the NPZ contract (save / load / validate) and the splits.
* :mod:`~drinklib.prep.trial` -- one accepted trial (events, time normalisation) or rejection.
* :mod:`~drinklib.prep.mocap_batch` -- marker trials: joint centres pooled per arm, static check.
* :mod:`~drinklib.prep.pipeline` -- ``drinklib preprocess``: a folder of recordings -> dataset +
  report.
"""
