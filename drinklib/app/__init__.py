"""What a person runs: the bottle-slider app, the paper's figures and the notebooks' set-up.

* :mod:`~drinklib.app.bottle_app` -- state and orchestration of the slider app (landmarks ->
  landmark generator -> UR5e retargeting -> safety verdict); no browser needed.
* :mod:`~drinklib.app.bottle_view` -- its ipywidgets / plotly view; ``bottle_inputs`` (checked
  typed values, the CLI's default bottle), ``bottle_traces`` (in-place trace updates) and
  ``bottle_widgets`` (one shared plotly widget bundle) serve it.
* :mod:`~drinklib.app.figures` -- ``drinklib figures``: every figure of the README from one
  command; :mod:`~drinklib.app.figure_specs` holds their table (stem, caption, builder) and inputs.
* :mod:`~drinklib.app.workflows` -- the notebooks' set-up (dataset choice, cached runs, tiny
  configs).
"""
