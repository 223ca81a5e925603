"""Subscribes with rospy to omobot's /omobot/events, prints "ready" once subscribed, then
collects the events (std_msgs/String, JSON) until a round_end arrives (or the timeout) and
prints them as one JSON list (used by omobot-ros/tests/mission_node.rs)."""
import json
import sys
import threading

import rospy
from std_msgs.msg import String


def main():
    timeout = float(sys.argv[1]) if len(sys.argv) > 1 else 120.0
    rospy.init_node("omobot_collect_events", anonymous=True, disable_signals=True)
    events = []
    done = threading.Event()

    def received(msg):
        event = json.loads(msg.data)
        events.append(event)
        if event["event"] == "round_end":
            done.set()

    rospy.Subscriber("/omobot/events", String, received, queue_size=1000)
    print("ready", flush=True)
    done.wait(timeout)
    print(json.dumps(events), flush=True)


if __name__ == "__main__":
    main()
