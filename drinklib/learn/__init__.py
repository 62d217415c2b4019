"""Learning stage: the generators, their training, their baselines and their evaluation.

* :mod:`~drinklib.learn.model` -- STS-GCN (autoregressive and one-shot), template residual, DCT basis.
* :mod:`~drinklib.learn.simlpe` -- the siMLPe-style peer (Guo et al. 2023).
* :mod:`~drinklib.learn.run` -- ``TrainConfig``, the typed run record, loading a run.
* :mod:`~drinklib.learn.train` -- the training loop (``drinklib train``).
* :mod:`~drinklib.learn.baselines` -- templates, k-NN, DMP, ProMP and other non-learned generators.
* :mod:`~drinklib.learn.generate` -- ``drinklib generate`` for any dataset NPZ.
* :mod:`~drinklib.learn.evaluate` / :mod:`~drinklib.learn.crossval` -- one run on unseen trials;
  participant-grouped cross-validation over seeds with statistics (``drinklib crossval``).
* :mod:`~drinklib.learn.landmarks` / :mod:`~drinklib.learn.landmark_train` -- the whole motion from
  the start, bottle and mouth landmarks (``drinklib train --condition landmarks``).
"""
