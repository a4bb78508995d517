"""scripts/euroc_to_bag ASL_DIR OUT.bag: a EuRoC ASL folder as a ROS 1 bag with the simulator's
(= EuRoC's) topics: /cam0/image_raw (and /cam1/image_raw if present) mono8, /imu0, and
/groundtruth if mav0/state_groundtruth_estimate0 exists."""
import argparse
import sys

import cv2
import numpy as np

from .bag import GT_TOPIC, BagWriter, TimeOrderedBag
from .errors import InputError
from .asl import read_asl


def convert(asl_dir, out_bag, progress=True):
    asl = read_asl(asl_dir)
    cams = [c for c in ("cam0", "cam1") if c in asl]
    gt = asl.get("groundtruth")
    bag = BagWriter(out_bag, cam_topics=[f"/{c}/image_raw" for c in cams], with_groundtruth=gt is not None)
    imu = asl["imu0"]
    tob = TimeOrderedBag(bag, imu["stamps"], imu["gyro"], imu["accel"],
                         gt["stamps"] if gt else None, gt["p"] if gt else None, gt["q"] if gt else None)
    frames = sorted((int(s), c, f) for c in cams for s, f in zip(asl[c]["stamps"], asl[c]["files"]))
    try:
        from tqdm import tqdm
        it = tqdm(frames, unit="img", disable=not progress, file=sys.stderr)
    except ImportError:  # pragma: no cover
        it = frames
    for stamp, cam, path in it:
        img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise InputError(path, None, "cannot read image (listed in data.csv)")
        tob.image(stamp, img, f"/{cam}/image_raw", cam)
    tob.finish()
    return {"images": {c: len(asl[c]["stamps"]) for c in cams}, "imu": len(imu["stamps"]),
            "groundtruth": len(gt["stamps"]) if gt else 0, "counts": dict(bag.count)}


def main(argv=None):
    p = argparse.ArgumentParser(prog="euroc_to_bag", description="Convert a EuRoC ASL folder (DIR "
                                "holding mav0/) into a ROS 1 bag with /cam0/image_raw, /imu0 "
                                f"and {GT_TOPIC}.")
    p.add_argument("asl_dir", help="EuRoC ASL folder (the one containing mav0/)")
    p.add_argument("out_bag", help="output .bag path")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        s = convert(a.asl_dir, a.out_bag, not a.no_progress)
    except InputError as e:
        print(f"euroc_to_bag: error: {e}", file=sys.stderr)
        return 2
    for topic, n in sorted(s["counts"].items()):
        print(f"{topic:20s} {n} messages")
    print(f"wrote {a.out_bag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
