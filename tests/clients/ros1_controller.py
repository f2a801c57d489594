"""A stand-in for the PR2's controllers, run by Debian's Python with rospy against a real roscore:

    /usr/bin/python3 tests/clients/ros1_controller.py REQUEST_JSON POSITIONS_JSON PULL_DELAY_S SCENARIO

It publishes the arm's joint states (the joints of the PR2's right arm at POSITIONS) and the gripper controller's
state (a steady effort), sends REQUEST to `/handover_robot/request` once the node listens, records the trajectory,
pose and gripper command it receives and the node's status lines, and prints them as one JSON line. SCENARIO:

- `pull`: PULL_DELAY_S after the trajectory's end, the person's pull (20 N more on the gripper); it prints after
  the gripper command and the node's report of it;
- `keep`: first only malformed joint states (a name more than positions) for a second, then REQUEST; after the
  node's refusal, well-formed states and REQUEST again, and no pull; it prints after the node keeps the object.

It gives up after 90 s.
"""

import json
import sys
import threading
import time

import genpy.dynamic
import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

MSG = "clients/msg/"
HEADER = "=" * 80 + "\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"  # a dependency, as in bags
JOINTS = ["r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint", "r_elbow_flex_joint",
          "r_forearm_roll_joint", "r_wrist_flex_joint", "r_wrist_roll_joint"]  # fmt: skip


def main(request, positions, pull_delay_s, scenario):
    pr2 = {}
    for name in ("Pr2GripperCommand", "JointControllerState"):
        with open(MSG + name + ".msg") as file:
            pr2.update(genpy.dynamic.generate_dynamic("pr2_controllers_msgs/" + name, file.read() + "\n" + HEADER))
    rospy.init_node("pr2_stand_in")
    seen = {"status": [], "pull_at": None, "malformed_published": 0}
    done = threading.Event()

    def on_trajectory(message):
        seen["trajectory"] = {"joint_names": list(message.joint_names), "received_at": time.monotonic(),
                              "points": [{"positions": list(p.positions), "time_from_start": p.time_from_start.to_sec()}
                                         for p in message.points]}  # fmt: skip

    def on_gripper(message):
        seen["gripper"] = {"position": message.position, "max_effort": message.max_effort, "at": time.monotonic()}
        done.set()

    def on_pose(message):
        seen["pose"] = {"frame_id": message.header.frame_id, "x": message.pose.position.x}

    rospy.Subscriber("/r_arm_controller/command", JointTrajectory, on_trajectory)
    rospy.Subscriber("/r_gripper_controller/command", pr2["pr2_controllers_msgs/Pr2GripperCommand"], on_gripper)
    rospy.Subscriber("/handover_pose", PoseStamped, on_pose)
    status = rospy.Subscriber("/handover_robot/status", String, lambda m: seen["status"].append(json.loads(m.data)))
    states = rospy.Publisher("/joint_states", JointState, queue_size=1)
    gripper_state = rospy.Publisher("/r_gripper_controller/state", pr2["pr2_controllers_msgs/JointControllerState"],
                                    queue_size=1)  # fmt: skip
    requests = rospy.Publisher("/handover_robot/request", String, queue_size=1, latch=True)
    deadline = time.monotonic() + 90
    # The node's request subscriber and its status publisher both connected, so that its first report reaches us.
    while (requests.get_num_connections() == 0 or status.get_num_connections() == 0) and time.monotonic() < deadline:
        time.sleep(0.05)
    sent, refused_at = 0, None

    def events():
        return [s["event"] for s in seen["status"]]

    def finished():
        return "kept" in events() if scenario == "keep" else done.is_set()

    while not finished() and time.monotonic() < deadline and not rospy.is_shutdown():
        now = time.monotonic()
        if refused_at is None and "failed" in events():
            refused_at = now
        malformed = scenario == "keep" and refused_at is None
        names = ["torso_lift_joint", *JOINTS, *(["r_gripper_joint"] if malformed else [])]
        states.publish(JointState(name=names, position=[0.2, *positions]))
        seen["malformed_published"] += malformed
        trajectory = seen.get("trajectory")
        end = trajectory and trajectory["received_at"] + trajectory["points"][-1]["time_from_start"]
        pulled = scenario == "pull" and bool(end) and now > end + pull_delay_s
        if pulled and seen["pull_at"] is None:
            seen["pull_at"] = now
        gripper_state.publish(pr2["pr2_controllers_msgs/JointControllerState"](command=-30.0 + (20.0 if pulled else 0)))
        listening = seen["status"] or now > deadline - 85  # the node's "ready" may come before we listen
        first = sent == 0 and listening and (scenario == "pull" or seen["malformed_published"] >= 20)
        again = sent == 1 and refused_at is not None and now > refused_at + 1.0  # the node has a good state by then
        if first or again:
            requests.publish(String(data=request))
            sent += 1
        time.sleep(0.05)
    settle = time.monotonic() + 10  # the node reports the release after sending it: wait for that line too
    while done.is_set() and "released" not in events() and time.monotonic() < settle:
        time.sleep(0.05)
    print(json.dumps(seen), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], json.loads(sys.argv[2]), float(sys.argv[3]), sys.argv[4])
