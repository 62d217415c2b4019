"""Benchmark: whole-trajectory retargeting vs per-frame pytorch-kinematics PseudoInverseIK.

Input: one 150-frame drinking trajectory: by default SYNTHETIC (drinklib.prep.dataset.toy_dataset,
seed 0), or trial ``--trial`` of a dataset NPZ given with ``--data`` (e.g. preprocessed UE-ADL).
Both methods get the same tool0 targets (landmark-scaled wrist path, bottle orientation):

* drinklib.robot.retarget.retarget: closed-form IK warm start + joint L-BFGS over all frames
  (the time includes scaling, targets and the solve; not the limit retiming);
* pytorch_kinematics.PseudoInverseIK on all 150 targets in one batch, 10 random retries,
  the best retry per frame kept.

Prints medians over ``--repeats`` runs (one thread), position errors and the time ratio, and
the time the clearance machinery adds (issue 21: the default scene's body model against the same
scene with ``user_body`` off, alternating in one process), and the CPU time of the whole retarget
calls (with the limit retiming; CPU clocks are less disturbed by other load than wall time).
Target: retarget with the clearance barrier < 100 ms on one thread on a quiet machine, median
position error < 1 mm.

    .venv/bin/python benchmarks/bench_retarget.py [--repeats 7] [--data DATA.npz --trial 0]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch
from drinklib.prep.dataset import load_dataset, toy_dataset
from drinklib.robot.retarget import retarget, tool0_targets
from drinklib.robot.scene import Scene
from drinklib.robot.ur5e import BASE_FROM_BASE_LINK, UR5e, wrap_to_pi


def pseudo_inverse_ik(robot: UR5e, T_tool0: np.ndarray, seed: int) -> tuple[np.ndarray, float]:
    """Per-frame PseudoInverseIK; returns q (N, 6) and the solve time in s."""
    import pytorch_kinematics as pk

    # PseudoInverseIK works in the chain's root (base_link) frame: undo the base rotation.
    T_bl = np.linalg.inv(BASE_FROM_BASE_LINK) @ T_tool0
    limits = torch.as_tensor(np.stack([robot.lower, robot.upper], axis=1), dtype=robot.dtype)
    torch.manual_seed(seed)
    start = time.perf_counter()
    ik = pk.PseudoInverseIK(
        robot.chain,
        max_iterations=50,
        num_retries=10,
        joint_limits=limits,
        early_stopping_any_converged=True,
        lr=0.2,
    )
    goal = pk.Transform3d(matrix=torch.as_tensor(T_bl, dtype=robot.dtype))
    sol = ik.solve(goal)
    err = sol.err_pos + sol.err_rot
    best = torch.argmin(err, dim=1)
    q = sol.solutions[torch.arange(len(best)), best].detach().numpy()
    return q, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--data", help="dataset NPZ (drinklib preprocess); default synthetic")
    parser.add_argument("--trial", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    robot, scene = UR5e(), Scene()
    if args.data:
        ds = load_dataset(args.data)
        human = ds.joints[args.trial].astype(float)
        label = ("SYNTHETIC " if ds.synthetic[args.trial] else "") + f"trial {ds.file[args.trial]}"
    else:
        human = toy_dataset(np.random.default_rng(0), 1, 1).joints[0].astype(float)
        label = "SYNTHETIC toy trajectory"
    free = dataclasses.replace(scene, user_body=False)  # the baseline: no body model, no barrier
    retarget(human, scene, robot=robot)  # warm-up (torch lazy init)
    times, free_times, ik_times, cpu, free_cpu = [], [], [], [], []
    for k in range(args.repeats):
        c0 = time.process_time()
        free_times.append(retarget(human, free, robot=robot).solve_time_s)
        c1 = time.process_time()
        res = retarget(human, scene, robot=robot)
        cpu.append(time.process_time() - c1)
        free_cpu.append(c1 - c0)
        times.append(res.solve_time_s)
        T = tool0_targets(res.target_xyz, res.target_rot, scene.tcp_offset)
        q_ik, dt = pseudo_inverse_ik(robot, T, seed=k)
        ik_times.append(dt)
    tool = robot.fk_np(q_ik)
    tip = tool[:, :3, 3] + scene.tcp_offset * tool[:, :3, 2]
    ik_err = np.linalg.norm(tip - res.target_xyz, axis=1) * 1e3
    err = res.pos_error_m * 1e3
    step = np.abs(wrap_to_pi(np.diff(res.trajectory.q, axis=0))).max()
    ik_step = np.abs(wrap_to_pi(np.diff(q_ik, axis=0))).max()
    t_rt, t_ik = float(np.median(times)), float(np.median(ik_times))
    print(f"input: {label}")
    print(
        f"retarget (150 frames): median {t_rt * 1e3:.1f} ms over "
        f"{args.repeats}; position error mean {err.mean():.4f} mm, max {err.max():.4f} mm; "
        f"largest joint step {step:.3f} rad"
    )
    print(
        f"PseudoInverseIK per frame (10 retries): median {t_ik * 1e3:.1f} ms; position error "
        f"mean {ik_err.mean():.4f} mm, max {ik_err.max():.4f} mm; largest joint step "
        f"{ik_step:.3f} rad"
    )
    t_free = float(np.median(free_times))
    print(f"ratio PseudoInverseIK / retarget: {t_ik / t_rt:.2f}x")
    print(
        f"clearance (body model, keep-out targets, branch choice, barrier): retarget median "
        f"{t_rt * 1e3:.1f} ms vs {t_free * 1e3:.1f} ms without the body model in the same process: "
        f"+{(t_rt - t_free) * 1e3:.1f} ms, ratio {t_rt / t_free:.2f}x"
    )
    print(
        f"whole retarget call (with the limit retiming), CPU time (robust to other load): median "
        f"{np.median(cpu) * 1e3:.1f} ms with the body model, {np.median(free_cpu) * 1e3:.1f} ms "
        "without"
    )
    print(
        f"targets met: time with the clearance barrier < 100 ms {'yes' if t_rt < 0.1 else 'NO'}, "
        f"median error < 1 mm {'yes' if np.median(err) < 1.0 else 'NO'} "
        f"(max {err.max():.2f} mm: the "
        "barrier's detour)"
    )


if __name__ == "__main__":
    main()
