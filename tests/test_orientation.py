"""MetaMotion Euler convention, continuity, unwrapping and the rotation low-pass."""

import numpy as np
from drinklib.orientation import (
    angle_between_deg,
    euler_deg_to_quat,
    lowpass_orientation,
    quat_continuous,
    quat_to_euler_deg,
    slerp_resample,
    unwrap_euler_deg,
)
from scipy.spatial.transform import Rotation


def test_convention_is_intrinsic_zyx_heading_roll_pitch():
    q = euler_deg_to_quat(np.array([[30.0, 20.0, 100.0]]))
    expected = (
        Rotation.from_euler("z", 100, degrees=True)
        * Rotation.from_euler("y", 20, degrees=True)
        * Rotation.from_euler("x", 30, degrees=True)
    )
    assert angle_between_deg(q, expected.as_quat()[None])[0] < 1e-9


def test_round_trip_within_device_ranges(rng):
    e = np.column_stack(
        [rng.uniform(-179.9, 179.9, 500), rng.uniform(-89, 89, 500), rng.uniform(0, 359.9, 500)]
    )
    back = quat_to_euler_deg(euler_deg_to_quat(e))
    np.testing.assert_allclose(back, e, atol=1e-8)
    assert back[:, 2].min() >= 0 and back[:, 2].max() < 360
    assert np.abs(back[:, 1]).max() <= 90


def test_wrap_at_180_and_0_360():
    e = np.array([[179.5, 0.0, 359.5], [-179.5, 0.0, 0.5]])
    q = euler_deg_to_quat(e)
    # 1 deg apart, not 359 deg apart
    assert abs(angle_between_deg(q[:1], q[1:])[0] - np.hypot(1.0, 1.0)) < 0.01
    u = unwrap_euler_deg(e)
    np.testing.assert_allclose(u[1] - u[0], [1.0, 0.0, 1.0], atol=1e-9)


def test_unwrap_long_heading_spin():
    heading = np.mod(np.linspace(0, 1000, 400), 360)
    e = np.column_stack([np.full(400, 10.0), np.full(400, 5.0), heading])
    u = unwrap_euler_deg(e)
    np.testing.assert_allclose(u[:, 2], np.linspace(0, 1000, 400), atol=1e-8)


def test_gimbal_lock_roll_through_90():
    roll = np.linspace(60, 120, 121)  # passes exactly through 90
    rots = (
        Rotation.from_euler("z", 40, degrees=True)
        * Rotation.from_euler("y", roll[:, None], degrees=True)
        * Rotation.from_euler("x", 25, degrees=True)
    )
    logged = quat_to_euler_deg(rots.as_quat())
    assert np.abs(logged[:, 1]).max() <= 90  # the device folds roll back ...
    assert np.ptp(logged[:, 0]) > 170  # ... and pitch leaps by 180
    u = unwrap_euler_deg(logged)
    np.testing.assert_allclose(u[:, 1], roll, atol=1e-6)
    np.testing.assert_allclose(u[:, 0], 25.0, atol=1e-6)
    np.testing.assert_allclose(u[:, 2], 40.0, atol=1e-6)
    same = angle_between_deg(euler_deg_to_quat(u), rots.as_quat())
    assert same.max() < 1e-6


def test_quat_continuity():
    q = Rotation.from_euler("z", np.linspace(0, 350, 50)[:, None], degrees=True).as_quat()
    q[::3] *= -1
    c = quat_continuous(q)
    assert np.all(np.sum(c[1:] * c[:-1], axis=1) > 0)
    assert angle_between_deg(c, q).max() < 1e-9


def test_lowpass_removes_noise_keeps_slow_rotation(rng):
    rate, n = 100.0, 1000
    t = np.arange(n) / rate
    truth = Rotation.from_euler(
        "ZYX",
        np.column_stack(
            [120 * np.sin(2 * np.pi * 0.3 * t), 40 * np.sin(2 * np.pi * 0.5 * t), 150 * t / t[-1]]
        ),
        degrees=True,
    )
    noise = Rotation.from_rotvec(rng.normal(0, np.radians(2.0), (n, 3)))
    noisy = (truth * noise).as_quat()
    noisy[rng.random(n) < 0.5] *= -1  # sign flips must not matter
    filt = lowpass_orientation(noisy, rate, 2.0)
    clean = lowpass_orientation(truth.as_quat(), rate, 2.0)
    err_noisy = angle_between_deg(noisy, truth.as_quat())
    err_filt = angle_between_deg(filt, truth.as_quat())
    inner = slice(50, -50)
    assert np.median(err_noisy[inner]) > 2.5
    assert np.median(err_filt[inner]) < 0.9
    assert angle_between_deg(clean, truth.as_quat())[100:-100].max() < 0.3
    assert np.allclose(np.linalg.norm(filt, axis=1), 1.0)


def test_slerp_resample_midpoint():
    q = Rotation.from_euler("z", [[0], [90]], degrees=True).as_quat()
    mid = slerp_resample(np.array([0.0, 1.0]), q, np.array([0.5]))
    assert abs(np.degrees(Rotation.from_quat(mid).as_euler("ZYX")[0, 0]) - 45) < 1e-9
