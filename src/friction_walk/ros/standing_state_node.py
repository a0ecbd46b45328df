"""A node that publishes the robot's standing posture on /joint_states.

It loads the model from /robot_description, so a description that does not parse, or is not this
project's humanoid, is reported at start-up with the reason.
"""

from __future__ import annotations

import rospy
from sensor_msgs.msg import JointState

from friction_walk.config import load_robot_config
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.posture import standing_configuration
from friction_walk.model.robot import RobotModel
from friction_walk.ros.params import ParameterError, get_param, run_node


class StandingStateNode:
    """Publishes the standing joint angles at ``~rate`` [Hz] (default 50)."""

    def __init__(self) -> None:
        rate = get_param("~rate", 50.0, lambda r: 0.0 < r <= 1000.0, "in (0, 1000] Hz")
        description = rospy.get_param("/robot_description", None)
        if not isinstance(description, str) or not description.strip():
            msg = "parameter /robot_description is not set: load the URDF first (launch_scripts/robot_description.launch)"
            raise ParameterError(msg)
        self.robot = RobotModel(urdf_xml=description)
        q = standing_configuration(LegIK(self.robot), load_robot_config().standing)
        self.msg = JointState(name=list(self.robot.joint_names), position=list(q[7:]),
                              velocity=[0.0] * len(self.robot.joint_names))
        self.pub = rospy.Publisher("/joint_states", JointState, queue_size=10)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate), self._publish)
        rospy.loginfo("standing_state: publishing %d joints of %s at %.1f Hz",
                      len(self.robot.joint_names), self.robot.model.name, rate)

    def _publish(self, _event: rospy.timer.TimerEvent) -> None:
        self.msg.header.stamp = rospy.Time.now()
        self.pub.publish(self.msg)


def main() -> None:
    run_node("standing_state", StandingStateNode)
