"""The UR5e side of drinklib: human drinking motion -> checked, exportable robot motion.

One concept per module:

* :mod:`~drinklib.robot.ur5e` -- URDF (airo-models), batched FK / Jacobian (pytorch-kinematics),
  closed-form IK; defines the **robot base frame** (UR controller ``Base``).
* :mod:`~drinklib.robot.scene` -- table, 2-by-3 bottle grid, mouth and stand-off (JSON).
* :mod:`~drinklib.robot.retarget` -- landmark linear scaling + whole-trajectory IK.
* :mod:`~drinklib.robot.timing` -- time parameterisation, limit retiming, the streamed servo /
  movej set-points, trapezoidal profile.
* :mod:`~drinklib.robot.ik_baselines` -- joint-space IK interpolation and task-space line.
* :mod:`~drinklib.robot.safety` -- the checks that gate every export (the scene before solving,
  the frames and exactly what is streamed).
* :mod:`~drinklib.robot.export` -- CSV, URScript and a re-checking ur_rtde player, as one set.
* :mod:`~drinklib.robot.meshcat_view` -- loopback meshcat viewer and static HTML.
"""
