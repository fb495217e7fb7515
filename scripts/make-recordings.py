#!/usr/bin/env python3
"""Test recordings made with other people's tools: ROS 2 bags (MCAP) with the
official `mcap` and `mcap-ros2-support` writers, motion capture (C3D) with the
`c3d` package.

  make-recordings.py demos DIR       the files that ship in sim-harness/demos:
                                     teach.mcap (the joint-space ball-in-cup demo as
                                     /joint_states, the Cartesian one as /cup_pose and
                                     /cup_tf) and cup.c3d (four rim markers and the
                                     ball at 250 Hz, one marker missing for 40 ms)
  make-recordings.py seeds DIR       small valid files the mutation test starts from
                                     (recordings/tests/seeds)
  make-recordings.py cases DIR       more cases (other compressions, integer storage
                                     with analog channels, reordered joints, a gap
                                     that is too long) and DIR/expected.json with the
                                     values the official readers read back
  make-recordings.py check-bag FILE.mcap TOPIC FILE.csv
                                     decodes a bag the trainer wrote with the official
                                     reader and compares it with the CSV reproduction

The inputs are the bundled CSV demonstrations; everything is deterministic.
Run it in a virtualenv with `mcap mcap-ros2-support c3d zstandard lz4` (the test
command makes one under target/).
"""

import csv
import json
import math
import pathlib
import sys

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
import c3d

ROOT = pathlib.Path(__file__).resolve().parent.parent
DEMOS = ROOT / "sim-harness" / "demos"
EPOCH_NS = 1_700_000_000 * 10**9  # a plausible wall-clock start for the stamps
LOG_LATENCY_NS = 1_300_000  # the bag's receive time lags the header stamp

SEP = "=" * 80 + "\n"
TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
JOINT_STATE = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n" + SEP + HEADER + SEP + TIME
)
POINT = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
QUATERNION = "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
VECTOR3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
POSE_STAMPED = (
    "std_msgs/Header header\ngeometry_msgs/Pose pose\n" + SEP + HEADER + SEP + TIME + SEP
    + "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
    + SEP + POINT + SEP + QUATERNION
)
TRANSFORM_STAMPED = (
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"
    + SEP + HEADER + SEP + TIME + SEP
    + "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
    + SEP + VECTOR3 + SEP + QUATERNION
)


def read_csv(name):
    with open(DEMOS / name, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, data = rows[0], [[float(c) for c in r] for r in rows[1:]]
    return {h: [r[i] for r in data] for i, h in enumerate(header)}


def stamp(t):
    ns = EPOCH_NS + round(t * 1e9)
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}, ns


def write_bag(path, compression, reorder=False, rows=None):
    joint = read_csv("ball-in-cup-joint.csv")
    cart = read_csv("ball-in-cup.csv")
    names = [f"j{i}" for i in range(1, 8)]
    with open(path, "wb") as f:
        w = Ros2Writer(f, compression=compression)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        ps = w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED)
        ts = w.register_msgdef("geometry_msgs/msg/TransformStamped", TRANSFORM_STAMPED)
        for i, t in enumerate(joint["t"][:rows]):
            header, ns = stamp(t)
            order = names[::-1] if reorder and i % 2 else names
            msg = {
                "header": {"stamp": header, "frame_id": ""},
                "name": order,
                "position": [joint[n][i] for n in order],
                "velocity": [],
                "effort": [],
            }
            w.write_message("/joint_states", js, msg, ns + LOG_LATENCY_NS, ns, i)
        for i, t in enumerate(cart["t"][:rows]):
            header, ns = stamp(t)
            xyz = {k: cart[f"cup_{k}"][i] for k in "xyz"}
            pose = {
                "header": {"stamp": header, "frame_id": "world"},
                "pose": {"position": xyz, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            }
            w.write_message("/cup_pose", ps, pose, ns + LOG_LATENCY_NS, ns, i)
            tf = {
                "header": {"stamp": header, "frame_id": "world"},
                "child_frame_id": "cup",
                "transform": {"translation": xyz, "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            }
            w.write_message("/cup_tf", ts, tf, ns + LOG_LATENCY_NS, ns, i)
        w.finish()


def bag_expected(path, topic):
    """What the official reader decodes from `path` on `topic`."""
    times, channels, first = [], {}, None
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=[topic]):
            ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            first = ns if first is None else first
            times.append((ns - first) / 1e9)
            if hasattr(msg, "name"):
                for n, p in zip(msg.name, msg.position):
                    channels.setdefault(n, []).append(p)
            else:
                v = msg.pose.position if hasattr(msg, "pose") else msg.transform.translation
                for k in "xyz":
                    channels.setdefault(k, []).append(getattr(v, k))
    return {"kind": "bag", "topic": topic, "time": times, "channels": channels}


RIM = {"cup_rim_1": (40.0, 0.0), "cup_rim_2": (0.0, 40.0), "cup_rim_3": (-40.0, 0.0), "cup_rim_4": (0.0, -40.0)}
LABELS = list(RIM) + ["ball"]


def write_c3d(path, scale, gap, analog_channels=0, frames=None):
    """Markers from the Cartesian demo at 250 Hz in mm; `gap` = (label, first index, frames)."""
    cart = read_csv("ball-in-cup.csv")
    rows = range(0, 2 * frames if frames else len(cart["t"]), 2)
    analog_rate = 1000.0 if analog_channels else 0.0
    w = c3d.Writer(point_rate=250.0, analog_rate=analog_rate, point_scale=scale)
    w.set_point_labels(LABELS)
    if analog_channels:
        w.set_analog_labels([f"force_{k}" for k in range(analog_channels)])
    samples_per_frame = int(analog_rate / 250.0)
    for frame, i in enumerate(rows):
        cup = [1000.0 * cart[f"cup_{k}"][i] for k in "xyz"]
        ball = [cup[k] + 1000.0 * cart[f"ext_ball_{a}"][i] for k, a in enumerate("xyz")]
        points = np.zeros((len(LABELS), 5), dtype=np.float32)
        for m, (dx, dy) in enumerate(RIM.values()):
            points[m, :3] = [cup[0] + dx, cup[1] + dy, cup[2]]
        points[len(RIM), :3] = ball
        points[:, 3] = 0.5  # residual, mm
        points[:, 4] = 3  # cameras 1 and 2 saw it
        label, first, frames = gap
        if first <= frame < first + frames:
            points[LABELS.index(label), 3] = -1.0
        analog = np.full((analog_channels, samples_per_frame), 0.25 * frame, dtype=np.float32)
        w.add_frames([(points, analog)])
    with open(path, "wb") as f:
        w.write(f)


def c3d_expected(path, markers):
    """The mean of `markers` as the official reader gives them, dropouts
    interpolated linearly, in metres."""
    with open(path, "rb") as f:
        r = c3d.Reader(f)
        rate, first_frame = float(r.point_rate), int(r.first_frame)
        labels = [l.strip() for l in r.point_labels]
        frames = [p.copy() for _, p, _ in r.read_frames()]
    pts = np.array(frames)  # frames x points x 5
    idx = [labels.index(m) for m in markers]
    mean, gaps = np.zeros((len(frames), 3)), []
    for k, m in zip(idx, markers):
        xyz = pts[:, k, :3].astype(float)
        valid = pts[:, k, 3] >= 0
        i = 0
        while i < len(frames):
            if valid[i]:
                i += 1
                continue
            s = i
            while i < len(frames) and not valid[i]:
                i += 1
            gaps.append([m, first_frame + s, i - s])
            for j in range(s, i):
                w_ = (j - s + 1) / (i - s + 1)
                xyz[j] = xyz[s - 1] + w_ * (xyz[i] - xyz[s - 1])
        mean += xyz
    mean = mean / len(markers) / 1000.0
    return {
        "kind": "c3d",
        "markers": markers,
        "time": [i / rate for i in range(len(frames))],
        "channels": {a: mean[:, k].tolist() for k, a in enumerate("xyz")},
        "gaps": gaps,
    }


def demos(out):
    out.mkdir(parents=True, exist_ok=True)
    write_bag(out / "teach.mcap", CompressionType.ZSTD)
    write_c3d(out / "cup.c3d", -1.0, ("cup_rim_2", 100, 10))


def seeds(out):
    """Small valid files for the readers' mutation test (recordings/tests/fuzz.rs)."""
    out.mkdir(parents=True, exist_ok=True)
    write_bag(out / "tiny.mcap", CompressionType.ZSTD, rows=6)
    write_bag(out / "tiny-plain.mcap", CompressionType.NONE, reorder=True, rows=6)
    write_c3d(out / "tiny.c3d", -1.0, ("cup_rim_2", 3, 2), frames=8)
    write_c3d(out / "tiny-int.c3d", 0.05, ("cup_rim_1", 2, 1), analog_channels=1, frames=8)


def cases(out):
    out.mkdir(parents=True, exist_ok=True)
    demos(out)
    write_bag(out / "teach-lz4.mcap", CompressionType.LZ4, reorder=True)
    write_bag(out / "teach-plain.mcap", CompressionType.NONE)
    write_c3d(out / "cup-int.c3d", 0.05, ("cup_rim_4", 37, 12), analog_channels=2)
    write_c3d(out / "cup-long-gap.c3d", -1.0, ("cup_rim_3", 200, 13))
    cup = ["cup_rim_1", "cup_rim_2", "cup_rim_3", "cup_rim_4"]
    expected = {
        "teach.mcap /joint_states": bag_expected(out / "teach.mcap", "/joint_states"),
        "teach.mcap /cup_pose": bag_expected(out / "teach.mcap", "/cup_pose"),
        "teach-lz4.mcap /joint_states": bag_expected(out / "teach-lz4.mcap", "/joint_states"),
        "teach-plain.mcap /cup_tf": bag_expected(out / "teach-plain.mcap", "/cup_tf"),
        "cup.c3d": c3d_expected(out / "cup.c3d", cup),
        "cup-int.c3d": c3d_expected(out / "cup-int.c3d", cup),
        "cup-int.c3d ball": c3d_expected(out / "cup-int.c3d", ["ball"]),
        # 13 frames at 250 Hz = 52 ms: over the limit.
        "cup-long-gap.c3d": {"kind": "c3d-error", "markers": cup, "marker": "cup_rim_3", "first": 201, "last": 213},
    }
    (out / "expected.json").write_text(json.dumps(expected))
    print(f"wrote {len(expected)} cases to {out}")


def check_bag(path, topic, csv_path):
    with open(csv_path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, data = rows[0], [[float(c) for c in r] for r in rows[1:]]
    got = bag_expected(path, topic)
    if len(got["time"]) != len(data):
        sys.exit(f"{path}: {len(got['time'])} messages, the CSV has {len(data)} rows")
    names = [h for h in header[1:] if not h.endswith((".vel", ".acc"))]
    keys = list(got["channels"])
    if keys != names and keys != ["x", "y", "z"]:
        sys.exit(f"{path}: channels {keys}, the CSV has {names}")
    worst = 0.0
    for i, row in enumerate(data):
        worst = max(worst, abs(got["time"][i] - (row[0] - data[0][0])))
        for c, name in enumerate(names):
            worst = max(worst, abs(got["channels"][keys[c]][i] - row[header.index(name)]))
    if worst > 1e-6:
        sys.exit(f"{path}: differs from {csv_path} by {worst}")
    print(f"{path}: {len(data)} {topic} messages decoded by the official reader match {csv_path}")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "demos":
        demos(pathlib.Path(sys.argv[2]))
    elif len(sys.argv) == 3 and sys.argv[1] == "seeds":
        seeds(pathlib.Path(sys.argv[2]))
    elif len(sys.argv) == 3 and sys.argv[1] == "cases":
        cases(pathlib.Path(sys.argv[2]))
    elif len(sys.argv) == 5 and sys.argv[1] == "check-bag":
        check_bag(sys.argv[2], sys.argv[3], sys.argv[4])
    else:
        sys.exit(__doc__)
