"""Figure builders (plotly, one matplotlib PNG); they draw, the numbers come from elsewhere.

* :mod:`~drinklib.viz.plots` -- the shared builders under one name, from
  :mod:`~drinklib.viz.style` (colours, 3D layout), :mod:`~drinklib.viz.views3d` (arm, paths,
  UR5e in 3D), :mod:`~drinklib.viz.projections` (side projections), :mod:`~drinklib.viz.charts`
  (speed, joints, spreads, tables) and :mod:`~drinklib.viz.export` (PNG / SVG / HTML writing).
* :mod:`~drinklib.viz.animation` -- the reconstructed arm as a 3D animation.
* :mod:`~drinklib.viz.arm_plots` -- preprocessing views: raw IMU angles, the arm in 3D, phases.
* :mod:`~drinklib.viz.evaluation_plots` -- generated vs true paths, training curves.
* :mod:`~drinklib.viz.analysis_plots` -- Fig. 3, latent and adjacency plots.
* :mod:`~drinklib.viz.tables` -- Markdown tables.
"""
