"""What a person runs: the bottle-slider app, the paper's figures and the notebooks' set-up.

* :mod:`~drinklib.app.bottle_app` -- state and orchestration of the slider app (landmarks ->
  landmark generator -> UR5e retargeting -> safety verdict); no browser needed.
* :mod:`~drinklib.app.bottle_view` -- its ipywidgets / plotly view.
* :mod:`~drinklib.app.figures` -- ``drinklib figures``: every figure of the README from one
  command.
* :mod:`~drinklib.app.workflows` -- the notebooks' set-up (dataset choice, cached runs, tiny
  configs).
"""
