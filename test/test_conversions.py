"""Message conversions (ice_melt_sim/ros/conversions.py), without a node."""

import sys
import types

import numpy as np
import pytest

pytest.importorskip("rclpy")
from ice_melt_sim.ros import conversions as cv  # noqa: E402


def test_cloud_round_trip_and_rigid_filter():
    rng = np.random.default_rng(1)
    n = 1000
    parts = {"position": rng.random((n, 3)).astype(np.float32), "temperature_k": rng.random(n).astype(np.float32),
             "phase": rng.integers(0, 3, n).astype(np.int32), "body_id": rng.integers(-1, 4, n).astype(np.int32)}
    packer = cv.CloudPacker()
    msg = packer.pack(parts, 12.345, "world", include_rigid=False)
    keep = parts["phase"] != 2
    pts = cv.cloud_to_numpy(msg)
    assert msg.width == keep.sum() and msg.row_step == 24 * msg.width and msg.point_step == 24
    assert np.array_equal(pts["y"], parts["position"][keep, 1]) and np.array_equal(pts["body_id"], parts["body_id"][keep])
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 345_000_000
    full = cv.cloud_to_numpy(packer.pack(parts, 0.0, "world", include_rigid=True))
    assert len(full) == n and np.array_equal(full["phase"], parts["phase"])


def test_tf_conversion_with_tf2_msgs_where_installed(monkeypatch):
    # The PyPI wheels have no tf2_msgs, so the /tf path is tested with a stand-in TFMessage (a
    # plain container with `transforms`, which is all the conversion uses); on a normal Jazzy
    # install the real one is imported instead.
    try:
        import tf2_msgs.msg  # noqa: F401  (only whether it exists)
    except ImportError:
        fake = types.ModuleType("tf2_msgs.msg")

        class TFMessage:
            def __init__(self):
                self.transforms = []

        fake.TFMessage = TFMessage
        pkg = types.ModuleType("tf2_msgs")
        pkg.msg = fake
        monkeypatch.setitem(sys.modules, "tf2_msgs", pkg)
        monkeypatch.setitem(sys.modules, "tf2_msgs.msg", fake)
    from ice_melt_sim.solver.frame import BodyState

    z3 = np.zeros(3)
    bodies = [BodyState(id=7, mass_kg=1.0, center_of_mass_m=np.array([1.0, 2.0, 3.0]),
                        orientation_xyzw=np.array([0, 0, 0, 1.0]), linear_velocity_m_s=z3, angular_velocity_rad_s=z3,
                        angular_momentum_kg_m2_s=z3, particle_count=1, pinned=False)]
    tf = cv.tf_msg(bodies, 1.5, "world")
    (t,) = tf.transforms
    assert t.child_frame_id == "ice_body_7" and t.header.frame_id == "world"
    assert (t.transform.translation.x, t.transform.translation.z) == (1.0, 3.0) and t.transform.rotation.w == 1.0


def test_source_message_round_trip():
    from ice_melt_sim.scene.schema import HeatSource

    src = HeatSource(name="h", shape="rectangle", size_m=(0.1, 0.2), temperature_k=700.0,
                     pose={"position_m": (1, 2, 3), "orientation_xyzw": (0, 0, 1, 0)})
    back = HeatSource.model_validate(cv.source_from_msg(cv.source_to_msg(src)))
    assert back == src


def test_melt_stats_carry_the_drained_water_both_ways():
    # the drained water's books (drains.py) go out on melt_stats and come back from a recording, so
    # that a subscriber's energy books close: total_energy_j - its start = energy_in_total_j
    from ice_melt_sim.solver.stats import Stats

    s = Stats(time_s=1.5, step=90, n_ice=10, n_water=20, n_rigid=30, ice_mass_kg=0.01, water_mass_kg=0.02,
              total_energy_j=100.0, energy_in_air_j=1.0, energy_in_sources_j=2.0, energy_in_fixed_j=3.0,
              energy_in_emitters_j=4.0, radiation_emitted_j=5.0, radiation_lost_j=0.5, radiation_blocked_j=0.25,
              kinetic_energy_water_j=0.1, n_bodies=1, melt_rate_kg_s=0.001, wall_ms_per_step=12.0,
              ice_label_mass_kg=0.011, water_label_mass_kg=0.019, n_drained=7, drained_mass_kg=0.007,
              energy_in_drains_j=-2500.0)
    m = cv.stats_msg(s, 1.5, "world", 293.15)
    assert (m.n_drained, m.drained_mass_kg, m.energy_in_drains_j) == (7, 0.007, -2500.0)
    back = cv.stats_from_msg(m)
    assert (back.n_drained, back.drained_mass_kg, back.energy_in_drains_j) == (7, 0.007, -2500.0)
    assert back.energy_in_total_j == pytest.approx(1.0 + 2.0 + 3.0 + 4.0 - 2500.0)
