"""Publishes a photo with rospy, as sensor_msgs/Image (rgb8, from a raw RGB file) or as
sensor_msgs/CompressedImage (the JPEG's bytes), twice a second until an event arrives on
/omobot/events; prints the event's JSON and exits (used by omobot-ros/tests/detector_node.rs).

usage: pub_image.py raw RGB_FILE WIDTH HEIGHT TOPIC TIMEOUT_S
       pub_image.py compressed JPEG_FILE TOPIC TIMEOUT_S
"""
import sys
import time

import rospy
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import String


def main():
    mode = sys.argv[1]
    rospy.init_node("omobot_test_camera", anonymous=True, disable_signals=True)
    data = open(sys.argv[2], "rb").read()
    if mode == "raw":
        width, height, topic, timeout = int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], float(sys.argv[6])
        msg = Image(height=height, width=width, encoding="rgb8", is_bigendian=0, step=width * 3, data=data)
        pub = rospy.Publisher(topic, Image, queue_size=1)
    else:
        topic, timeout = sys.argv[3], float(sys.argv[4])
        msg = CompressedImage(format="jpeg", data=data)
        pub = rospy.Publisher(topic, CompressedImage, queue_size=1)
    msg.header.frame_id = "test_camera"
    events = []
    rospy.Subscriber("/omobot/events", String, lambda m: events.append(m.data))
    deadline = time.time() + timeout
    while not events and time.time() < deadline:
        msg.header.stamp = rospy.Time.now()
        pub.publish(msg)
        time.sleep(0.5)
    if not events:
        sys.exit("no event on /omobot/events within %.0f s" % timeout)
    print(events[0])


if __name__ == "__main__":
    main()
