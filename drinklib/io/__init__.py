"""File formats drinklib reads and writes: MetaMotion IMU CSVs (:mod:`drinklib.io.metamotion`; the
export format and writer: :mod:`drinklib.io.metamotion_export`; a trial's session.json and clock
alignment: :mod:`drinklib.io.metamotion_session`), the UE-ADL Vicon database
(:mod:`drinklib.io.ue_adl`; its participant sheet: :mod:`drinklib.io.adl_info`), C3D marker files
(:mod:`drinklib.io.c3d`) and the plain ``t,x,y,z`` path CSV (:mod:`drinklib.io.trajectory_csv`)."""
