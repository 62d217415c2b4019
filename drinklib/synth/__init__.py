"""Synthetic data stage: the paper's protocol, synthesised (everything here is SYNTHETIC).

* :mod:`~drinklib.synth.participants` -- anthropometrics, movement style, desk and bottle grid.
* :mod:`~drinklib.synth.motion` -- the motion model of one drinking demonstration, with truth.
* :mod:`~drinklib.synth.protocol` -- the whole protocol written as MetaMotion CSVs + truth.
"""
