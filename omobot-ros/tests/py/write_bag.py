"""Writes a bag with python3-rosbag: a 4 m × 4 m walled room (/map), a robot standing at its
centre (/odom, /tf) whose LiDAR (0.108 m ahead of the centre) sees the walls (/scan, ray-cast
here), and one photo as sensor_msgs/Image (rgb8) and as CompressedImage (JPEG)
(used by omobot-ros/tests/replay.rs).

usage: write_bag.py OUT.bag RGB_FILE WIDTH HEIGHT JPEG_FILE SCANS
"""
import math
import sys

import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import CompressedImage, Image, LaserScan
from tf2_msgs.msg import TFMessage

RES, CELLS = 0.05, 80
ROBOT = (2.0, 2.0)
LIDAR = (ROBOT[0] + 0.108, ROBOT[1])
BEAMS = 360


def room():
    g = OccupancyGrid()
    g.header.frame_id = "map"
    g.info.resolution, g.info.width, g.info.height = RES, CELLS, CELLS
    g.info.origin.orientation.w = 1.0
    data = []
    for j in range(CELLS):
        for i in range(CELLS):
            data.append(100 if i in (0, CELLS - 1) or j in (0, CELLS - 1) else 0)
    g.data = data
    return g


def ray(a):
    lo, hi = RES, CELLS * RES - RES  # the walls' inner faces
    dx, dy = math.cos(a), math.sin(a)
    ts = []
    if dx > 1e-9:
        ts.append((hi - LIDAR[0]) / dx)
    if dx < -1e-9:
        ts.append((lo - LIDAR[0]) / dx)
    if dy > 1e-9:
        ts.append((hi - LIDAR[1]) / dy)
    if dy < -1e-9:
        ts.append((lo - LIDAR[1]) / dy)
    return min(ts)


def main():
    out, rgb, w, h, jpeg, scans = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], int(sys.argv[6])
    t0 = rospy.Time(1700000000)
    with rosbag.Bag(out, "w") as bag:
        bag.write("/map", room(), t0)
        for k in range(scans):
            t = t0 + rospy.Duration(0.1 * (k + 1))
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id, odom.child_frame_id = t, "odom", "base_link"
            odom.pose.pose.orientation.w = 1.0
            bag.write("/odom", odom, t)
            tf = TransformStamped()
            tf.header.stamp, tf.header.frame_id, tf.child_frame_id = t, "odom", "base_link"
            tf.transform.rotation.w = 1.0
            bag.write("/tf", TFMessage(transforms=[tf]), t)
            s = LaserScan()
            s.header.stamp, s.header.frame_id = t, "laser"
            s.angle_min, s.angle_increment = -math.pi, 2 * math.pi / BEAMS
            s.angle_max = s.angle_min + s.angle_increment * (BEAMS - 1)
            s.range_min, s.range_max = 0.02, 12.0
            s.ranges = [ray(s.angle_min + b * s.angle_increment) for b in range(BEAMS)]
            bag.write("/scan", s, t)
        t = t0 + rospy.Duration(0.1 * (scans + 1))
        img = Image(height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * 3, data=open(rgb, "rb").read())
        img.header.stamp, img.header.frame_id = t, "camera"
        bag.write("/camera/image_raw", img, t)
        c = CompressedImage(format="jpeg", data=open(jpeg, "rb").read())
        c.header.stamp, c.header.frame_id = t, "camera"
        bag.write("/camera/image_raw/compressed", c, t + rospy.Duration(0.05))


if __name__ == "__main__":
    main()
