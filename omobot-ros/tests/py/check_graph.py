"""Subscribes with rospy to omobot's /map (latched), /odom and /tf and prints what it received
as one JSON object (used by omobot-ros/tests/sim_node.rs)."""
import json
import sys

import rospy
from nav_msgs.msg import OccupancyGrid, Odometry
from tf2_msgs.msg import TFMessage


def main():
    rospy.init_node("omobot_check_graph", anonymous=True, disable_signals=True)
    timeout = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    grid = rospy.wait_for_message("/map", OccupancyGrid, timeout=timeout)
    odom = rospy.wait_for_message("/odom", Odometry, timeout=timeout)
    tf = rospy.wait_for_message("/tf", TFMessage, timeout=timeout)
    print(json.dumps({
        "map": {"width": grid.info.width, "height": grid.info.height, "resolution": grid.info.resolution,
                "frame": grid.header.frame_id, "occupied": sum(1 for v in grid.data if v == 100),
                "free": sum(1 for v in grid.data if v == 0)},
        "odom": {"frame": odom.header.frame_id, "child": odom.child_frame_id,
                 "x": odom.pose.pose.position.x, "qw": odom.pose.pose.orientation.w},
        "tf": [[t.header.frame_id, t.child_frame_id] for t in tf.transforms],
    }))


if __name__ == "__main__":
    main()
