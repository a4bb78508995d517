"""Copies a EuRoC-topic bag with faults mixed into otherwise good data, the way real recordings go
wrong, so that a run can show that the good data still gets through:

  IMU (/imu0)   duplicated messages with NaN acceleration (half before, half after the good one),
                one stamp far in the future, one in the past, a duplicated stamp, a gap (samples removed)
  images        a truncated one, a zero-size one, one with a wrong encoding (16UC1), and two whose
                record times are swapped (header stamps then go out of record order)

Every original IMU message stays in the bag except those removed for the gap (the faults are
added copies), so "good IMU samples" = the original count minus the gap; the numbers are written
to <out>.faults.json beside the bag and printed.

Usage: scripts/inject_faults --input IN.bag --out OUT.bag [--seed N] [--start S] [--nan-duplicates N]
                             [--future-s S] [--past-s S] [--gap-s S]
"""
import argparse
import json
import math
import os
import random
import sys

import numpy as np
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

from .errors import InputError

IMAGE_TOPIC = "/cam0/image_raw"
IMU_TOPIC = "/imu0"


def parse_args(argv):
    p = argparse.ArgumentParser(prog="inject_faults", description=__doc__.split("\n\n")[0])
    p.add_argument("--input", required=True, help="bag with /cam0/image_raw and /imu0")
    p.add_argument("--out", required=True, help="faulted bag to write")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start", type=float, default=6.0,
                   help="faults go after this many seconds of data (default 6: after a still start)")
    p.add_argument("--nan-duplicates", type=int, default=128)
    p.add_argument("--future-s", type=float, default=1000.0)
    p.add_argument("--past-s", type=float, default=2.0)
    p.add_argument("--gap-s", type=float, default=0.3)
    return p.parse_args(argv)


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def with_stamp(ts, msg, t_ns):
    Time = ts.types["builtin_interfaces/msg/Time"]
    h = msg.header
    msg.header = type(h)(seq=h.seq, stamp=Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000)),
                         frame_id=h.frame_id)
    return msg


def read_bag(path, ts):
    try:
        with Reader(path) as r:
            conns = {c.topic: c for c in r.connections}
            if IMU_TOPIC not in conns or IMAGE_TOPIC not in conns:
                raise InputError(f"{path}: needs {IMU_TOPIC} and {IMAGE_TOPIC}")
            others = [(c, t, raw) for c, t, raw in r.messages() if c.topic not in (IMU_TOPIC, IMAGE_TOPIC)]
            imu = [(t, ts.deserialize_ros1(raw, conns[IMU_TOPIC].msgtype))
                   for _, t, raw in r.messages(connections=[conns[IMU_TOPIC]])]
            img = [(t, ts.deserialize_ros1(raw, conns[IMAGE_TOPIC].msgtype))
                   for _, t, raw in r.messages(connections=[conns[IMAGE_TOPIC]])]
            return conns, imu, img, others
    except InputError:
        raise
    except Exception as e:  # rosbags raises its own types for a corrupt bag
        raise InputError(f"{path}: cannot read bag ({e})")


def inject(imu, img, rng, a):
    """Returns (imu records, image records, summary); records are (record_time_ns, msg, kind)."""
    t0 = imu[0][0]
    start_ns = t0 + int(a.start * 1e9)
    moving = [i for i, (t, _) in enumerate(imu) if t >= start_ns]
    if len(moving) < 1000:
        raise InputError("the bag is too short after --start for the faults")
    # The gap: consecutive samples removed after the first third of the moving part.
    gap_n = int(round(a.gap_s * 200.0))
    g0 = moving[len(moving) // 3]
    removed = set(range(g0, g0 + gap_n))
    picks = rng.sample([i for i in moving if i not in removed and i + 1 not in removed], a.nan_duplicates + 3)
    nan_picks, (future_i, past_i, dup_i) = picks[:a.nan_duplicates], picks[a.nan_duplicates:]
    out = []
    for i, (t, m) in enumerate(imu):
        if i in removed:
            continue
        if i in nan_picks and len(out) % 2 == 0:
            out.append((t, nan_copy(m), "nan"))
            out.append((t, m, "good"))
        elif i in nan_picks:
            out.append((t, m, "good"))
            out.append((t, nan_copy(m), "nan"))
        else:
            out.append((t, m, "good"))
        if i == dup_i:
            out.append((t, m, "duplicate"))
        if i == future_i:
            out.append((t, ("shift", m, int(a.future_s * 1e9)), "future"))
        if i == past_i:
            out.append((t, ("shift", m, -int(a.past_s * 1e9)), "past"))
    moving_img = [k for k, (t, _) in enumerate(img) if t >= start_ns]
    k_trunc, k_zero, k_enc, k_swap = rng.sample(moving_img[:-1], 4)
    images = []
    for k, (t, m) in enumerate(img):
        kind = {k_trunc: "truncated", k_zero: "zero-size", k_enc: "wrong-encoding"}.get(k, "good")
        rec_t = t
        if k == k_swap:
            rec_t, kind = img[k + 1][0], "swapped"
        elif k == k_swap + 1:
            rec_t, kind = img[k_swap][0], "swapped"
        images.append((rec_t, m, kind))
    summary = {
        "imu_original": len(imu), "imu_removed_for_gap": gap_n, "imu_good": len(imu) - gap_n,
        "imu_gap_start_s": (imu[g0][0] - t0) * 1e-9, "nan_duplicates": a.nan_duplicates,
        "imu_future_stamp_s": a.future_s, "imu_past_stamp_s": a.past_s, "imu_duplicated_stamp": 1,
        "images": len(img), "images_bad": 3, "images_swapped": 2,
    }
    return out, images, summary


def nan_copy(m):
    c = type(m)(**{f: getattr(m, f) for f in m.__dataclass_fields__})
    la = m.linear_acceleration
    c.linear_acceleration = type(la)(x=math.nan, y=la.y, z=math.nan)
    return c


def damage(ts, m, kind):
    """The image message for a faulted kind (a new message; the original is not touched)."""
    fields = {f: getattr(m, f) for f in m.__dataclass_fields__}
    if kind == "truncated":
        fields["data"] = np.ascontiguousarray(m.data[: len(m.data) // 2])
    elif kind == "zero-size":
        fields.update(width=0, height=0, step=0, data=np.zeros(0, np.uint8))
    elif kind == "wrong-encoding":
        fields.update(encoding="16UC1", step=m.width * 2, data=np.zeros(m.width * m.height * 2, np.uint8))
    return type(m)(**fields)


def write_bag(path, ts, conns, imu_recs, img_recs, others):
    try:
        if os.path.exists(path):
            os.remove(path)
    except OSError as e:
        raise InputError(f"{path}: cannot replace ({e})")
    w = Writer(path)
    w.open()
    cid = {}
    for topic, c in conns.items():
        cid[topic] = w.add_connection(topic, c.msgtype, typestore=ts)
    records = []
    for t, m, kind in imu_recs:
        if isinstance(m, tuple):
            _, orig, shift = m
            c = type(orig)(**{f: getattr(orig, f) for f in orig.__dataclass_fields__})
            m = with_stamp(ts, c, stamp_ns(orig) + shift)
        records.append((t, 0, IMU_TOPIC, ts.serialize_ros1(m, conns[IMU_TOPIC].msgtype)))
    for t, m, kind in img_recs:
        if kind in ("truncated", "zero-size", "wrong-encoding"):
            m = damage(ts, m, kind)
        records.append((t, 1, IMAGE_TOPIC, ts.serialize_ros1(m, conns[IMAGE_TOPIC].msgtype)))
    records += [(t, 2, c.topic, raw) for c, t, raw in others]
    records.sort(key=lambda r: (r[0], r[1]))  # stable: a NaN copy stays before / after its good one
    for t, _, topic, raw in records:
        w.write(cid[topic], t, raw)
    w.close()


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        ts = get_typestore(Stores.ROS1_NOETIC)
        conns, imu, img, others = read_bag(a.input, ts)
        imu_recs, img_recs, summary = inject(imu, img, random.Random(a.seed), a)
        write_bag(a.out, ts, conns, imu_recs, img_recs, others)
    except InputError as e:
        print(f"inject_faults: {e}", file=sys.stderr)
        return 2
    with open(a.out + ".faults.json", "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
