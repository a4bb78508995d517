"""ROS 1 bag writing with EuRoC's topics and types (rosbags package, no ROS needed):
/cam0/image_raw sensor_msgs/Image mono8, /imu0 sensor_msgs/Imu, /groundtruth
geometry_msgs/PoseStamped (body pose in the world)."""
import os

import numpy as np
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore

IMAGE_TOPIC = "/cam0/image_raw"
IMU_TOPIC = "/imu0"
GT_TOPIC = "/groundtruth"


class BagWriter:
    def __init__(self, path, imu_opts=None, cam_topics=(IMAGE_TOPIC,), with_groundtruth=True):
        if os.path.exists(path):
            os.remove(path)
        self.ts = get_typestore(Stores.ROS1_NOETIC)
        T = self.ts.types
        self.Image, self.Imu = T["sensor_msgs/msg/Image"], T["sensor_msgs/msg/Imu"]
        self.Header, self.Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
        self.Vec3, self.Quat = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
        self.Point, self.Pose = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Pose"]
        self.PoseStamped = T["geometry_msgs/msg/PoseStamped"]
        self.writer = Writer(path)
        # uncompressed like the real EuRoC bags (images barely compress; lz4 only costs time)
        self.writer.open()
        self.conn = {}
        for topic in cam_topics:
            self.conn[topic] = self.writer.add_connection(topic, self.Image.__msgtype__, typestore=self.ts)
        self.conn[IMU_TOPIC] = self.writer.add_connection(IMU_TOPIC, self.Imu.__msgtype__, typestore=self.ts)
        if with_groundtruth:
            self.conn[GT_TOPIC] = self.writer.add_connection(GT_TOPIC, self.PoseStamped.__msgtype__,
                                                             typestore=self.ts)
        rate = imu_opts.rate_hz if imu_opts else 200.0
        g = (imu_opts.gyro_noise if imu_opts else 1.6968e-4) ** 2 * rate
        a = (imu_opts.accel_noise if imu_opts else 2.0e-3) ** 2 * rate
        self.gyro_cov = np.diag([g, g, g]).ravel()
        self.accel_cov = np.diag([a, a, a]).ravel()
        self.seq = {}
        self.count = {}

    def _header(self, stamp_ns, frame_id, topic):
        seq = self.seq.get(topic, 0)
        self.seq[topic] = seq + 1
        return self.Header(seq=seq, stamp=self.Time(sec=int(stamp_ns // 1_000_000_000),
                                                     nanosec=int(stamp_ns % 1_000_000_000)),
                           frame_id=frame_id)

    def _write(self, topic, stamp_ns, msg):
        data = self.ts.serialize_ros1(msg, msg.__msgtype__)
        self.writer.write(self.conn[topic], int(stamp_ns), data)
        self.count[topic] = self.count.get(topic, 0) + 1

    def image(self, stamp_ns, img, topic=IMAGE_TOPIC, frame_id="cam0"):
        img = np.ascontiguousarray(img, np.uint8)
        msg = self.Image(header=self._header(stamp_ns, frame_id, topic), height=img.shape[0],
                         width=img.shape[1], encoding="mono8", is_bigendian=0, step=img.shape[1],
                         data=img.ravel())
        self._write(topic, stamp_ns, msg)

    def imu(self, stamp_ns, gyro, accel):
        msg = self.Imu(header=self._header(stamp_ns, "imu0", IMU_TOPIC),
                       orientation=self.Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                       orientation_covariance=np.array([-1.0] + [0.0] * 8),  # not provided
                       angular_velocity=self.Vec3(x=float(gyro[0]), y=float(gyro[1]), z=float(gyro[2])),
                       angular_velocity_covariance=self.gyro_cov,
                       linear_acceleration=self.Vec3(x=float(accel[0]), y=float(accel[1]), z=float(accel[2])),
                       linear_acceleration_covariance=self.accel_cov)
        self._write(IMU_TOPIC, stamp_ns, msg)

    def groundtruth(self, stamp_ns, p, q):
        msg = self.PoseStamped(header=self._header(stamp_ns, "world", GT_TOPIC),
                               pose=self.Pose(position=self.Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                                              orientation=self.Quat(w=float(q[0]), x=float(q[1]),
                                                                    y=float(q[2]), z=float(q[3]))))
        self._write(GT_TOPIC, stamp_ns, msg)

    def close(self):
        self.writer.close()


class TimeOrderedBag:
    """Feeds IMU and ground-truth messages into the bag in time order between images (rosbag
    play and most readers expect a time-sorted bag)."""

    def __init__(self, bag, imu_stamps, gyro, accel, gt_stamps=None, gt_p=None, gt_q=None):
        self.bag = bag
        self.imu = (imu_stamps, gyro, accel)
        self.gt = (gt_stamps, gt_p, gt_q)
        self.i_imu = 0
        self.i_gt = 0

    def flush_until(self, stamp_ns):
        st, g, a = self.imu
        while self.i_imu < len(st) and st[self.i_imu] <= stamp_ns:
            self.bag.imu(st[self.i_imu], g[self.i_imu], a[self.i_imu])
            self.i_imu += 1
        gs, gp, gq = self.gt
        if gs is not None:
            while self.i_gt < len(gs) and gs[self.i_gt] <= stamp_ns:
                self.bag.groundtruth(gs[self.i_gt], gp[self.i_gt], gq[self.i_gt])
                self.i_gt += 1

    def image(self, stamp_ns, img, topic=IMAGE_TOPIC, frame_id="cam0"):
        self.flush_until(stamp_ns)
        self.bag.image(stamp_ns, img, topic, frame_id)

    def finish(self):
        self.flush_until(np.iinfo(np.int64).max)
        self.bag.close()
