"""A plan as ROS 2 messages in one rosbag2 (MCAP storage), written and read without a ROS
install (rosbags, a pure-Python library).

Per arm two topics:

* `/<arm>/joint_trajectory`: one `trajectory_msgs/msg/JointTrajectory` with the arm's joint
  names as in its URDF and one point per knot of its planned trajectory (positions,
  velocities, accelerations, `time_from_start`). Between two knots the plan is one cubic
  piece; ros2_control's joint_trajectory_controller interpolates points given positions,
  velocities and accelerations with a quintic, which through the same ends is that cubic: the
  controller follows the plan exactly, not an approximation of it. `header.stamp` is zero
  ("start on arrival"); to start several arms together, set every arm's stamp to one time a
  little in the future before sending.
* `/<arm>/joint_states`: `sensor_msgs/msg/JointState` at `rate_hz` (positions, velocities),
  stamped on the plan's clock, for replay and plotting (Foxglove, `ros2 bag play`).

Message times are nanoseconds on the plan's clock from 0.
"""
from __future__ import annotations

import os
import shutil

import numpy as np

from core.model.errors import CoreError
from core.model.plan import Plan

STORE = "ros2_humble"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
STATES = "sensor_msgs/msg/JointState"


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores(STORE))


def _seconds(ts, kind: str, t: float):
    """A builtin_interfaces `kind` ('Time' or 'Duration') of t seconds, to the nanosecond."""
    ns = int(round(t * 1e9))
    return ts.types[f"builtin_interfaces/msg/{kind}"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def write_bag(path: str, plan: Plan, rate_hz: float = 100.0) -> str:
    """Write the rosbag2 directory `path` (replaced if it exists); returns the MCAP file's path."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = _typestore()
    T = ts.types
    if os.path.isdir(path):
        shutil.rmtree(path)
    header = T["std_msgs/msg/Header"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as bag:
        for arm, tr in zip(plan.scene.arms, plan.trajectories):
            names = list(arm.model.joint_names)
            points = [T["trajectory_msgs/msg/JointTrajectoryPoint"](
                positions=tr.positions[k].astype(float), velocities=tr.velocities[k].astype(float),
                accelerations=tr.accelerations[k].astype(float), effort=np.zeros(0),
                time_from_start=_seconds(ts, "Duration", float(tr.times[k]))) for k in range(len(tr.times))]
            msg = T[TRAJECTORY](header=header(stamp=_seconds(ts, "Time", 0.0), frame_id=""), joint_names=names,
                                points=points)
            conn = bag.add_connection(f"/{arm.name}/joint_trajectory", TRAJECTORY, typestore=ts)
            bag.write(conn, 0, ts.serialize_cdr(msg, TRAJECTORY))
            conn = bag.add_connection(f"/{arm.name}/joint_states", STATES, typestore=ts)
            times = np.arange(0.0, plan.end_time + 0.5 / rate_hz, 1.0 / rate_hz)
            q, v = tr.at(times), tr.velocity_at(times)
            for t, qk, vk in zip(times, q, v):
                state = T[STATES](header=header(stamp=_seconds(ts, "Time", float(t)), frame_id=""), name=names,
                                  position=qk.astype(float), velocity=vk.astype(float), effort=np.zeros(0))
                bag.write(conn, int(round(t * 1e9)), ts.serialize_cdr(state, STATES))
    found = [f for f in os.listdir(path) if f.endswith(".mcap")]
    if not found:
        raise CoreError(f"{path}: the rosbag2 writer left no .mcap file")
    return os.path.join(path, found[0])


def read_trajectories(path: str) -> dict[str, dict]:
    """Per arm, from a bag `write_bag` wrote: joint names, and (K,) times and (K, n)
    positions, velocities and accelerations of its JointTrajectory's points."""
    from rosbags.rosbag2 import Reader

    ts = _typestore()
    out = {}
    try:
        with Reader(path) as bag:
            for conn, _t, raw in bag.messages():
                if conn.msgtype != TRAJECTORY:
                    continue
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                arm = conn.topic.strip("/").split("/")[0]
                out[arm] = {
                    "joint_names": list(msg.joint_names),
                    "times": np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]),
                    "positions": np.array([p.positions for p in msg.points]),
                    "velocities": np.array([p.velocities for p in msg.points]),
                    "accelerations": np.array([p.accelerations for p in msg.points]),
                }
    except Exception as exc:  # the library's own errors for a file that is not a bag
        raise CoreError(f"cannot read the rosbag2 at {path}: {exc}") from exc
    return out
