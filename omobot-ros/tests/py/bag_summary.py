"""Reads a bag with python3-rosbag and prints, per topic, its type, message count and a few
decoded fields, as one JSON object (used by the omobot-ros tests)."""
import json
import math
import sys

import rosbag


def main():
    out = {}
    with rosbag.Bag(sys.argv[1]) as bag:
        info = bag.get_type_and_topic_info()
        for topic, t in info.topics.items():
            out[topic] = {"type": t.msg_type, "count": t.message_count, "decoded": 0}
        for topic, msg, stamp in bag.read_messages():
            entry = out[topic]
            entry["decoded"] += 1
            if msg._type == "sensor_msgs/LaserScan" and "ranges" not in entry:
                entry["ranges"] = [r if math.isfinite(r) else None for r in msg.ranges]
                entry["frame"] = msg.header.frame_id
            if msg._type == "nav_msgs/OccupancyGrid":
                entry["width"], entry["height"] = msg.info.width, msg.info.height
            if msg._type == "sensor_msgs/Image" and "width" not in entry:
                entry["width"], entry["height"], entry["encoding"] = msg.width, msg.height, msg.encoding
                entry["bytes"] = len(msg.data)
            if msg._type == "std_msgs/String":
                entry.setdefault("events", []).append(json.loads(msg.data)["event"])
    print(json.dumps(out))


if __name__ == "__main__":
    main()
