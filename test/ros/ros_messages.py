"""Message builders shared by the rostest nodes that publish synthetic sensor data: a textured still
scene at the EuRoC resolution, still IMU samples, and images with any encoding, size or buffer."""
import random

import rospy
from sensor_msgs.msg import Image, Imu

W, H = 752, 480
BYTES_PER_PIXEL = {"mono8": 1, "bgr8": 3, "rgb8": 3, "mono16": 2, "16UC1": 2, "32FC1": 4, "bgra8": 4}


def textured_image(seed=3, block=24):
    """Random gray blocks: corners everywhere, identical in every frame (a still scene)."""
    rnd = random.Random(seed)
    cols = [[rnd.randint(20, 235) for _ in range(W // block + 1)] for _ in range(H // block + 1)]
    rows = []
    for y in range(H):
        r = cols[y // block]
        rows.append(bytes(r[x // block] for x in range(W)))
    return b"".join(rows)


def imu_msg(t, gyro=None, accel=None, nan=False, rnd=random):
    """A still IMU sample at t (s) with small noise; gyro / accel (3-tuples) override the values."""
    m = Imu()
    m.header.stamp = rospy.Time.from_sec(max(t, 0.0))
    m.header.frame_id = "imu"
    g = gyro or (rnd.gauss(0, 0.002), rnd.gauss(0, 0.002), float("nan") if nan else rnd.gauss(0, 0.002))
    a = accel or (rnd.gauss(0, 0.02), rnd.gauss(0, 0.02), 9.81 + rnd.gauss(0, 0.02))
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = g
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = a
    return m


def image_msg(t, still, encoding="mono8", width=W, height=H, data=None, step=None):
    """An image at t (s): the still scene by default; any encoding, size, step or buffer."""
    m = Image()
    m.header.stamp = rospy.Time.from_sec(max(t, 0.0))
    m.header.frame_id = "cam0"
    m.width, m.height, m.encoding = width, height, encoding
    bpp = BYTES_PER_PIXEL.get(encoding, 1)
    m.step = step if step is not None else width * bpp
    m.data = data if data is not None else (still if (width, height, bpp) == (W, H, 1) else
                                            bytes(width * height * bpp))
    return m
