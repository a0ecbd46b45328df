"""ROS 1 bindings: message conversions and node classes. The only subpackage importing rospy."""
