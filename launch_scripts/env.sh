# Source this file (bash) to work in friction_walk's environment: the .venv python first on PATH,
# the catkin workspace (messages, this package on ROS_PACKAGE_PATH), and a ROS master on
# localhost unless ROS_MASTER_URI / ROS_HOSTNAME are already set.
_fw_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ ! -x "$_fw_root/.venv/bin/python" ] || [ ! -f "$_fw_root/.catkin_ws/devel/setup.bash" ]; then
  echo "friction_walk: not set up yet; run 'make setup' in $_fw_root" >&2
  return 1 2>/dev/null || exit 1
fi
_fw_nounset=${-//[^u]/}; set +u
# catkin's setup.bash parses "$@": source it from a function so it sees no arguments
_fw_source_catkin() { source "$_fw_root/.catkin_ws/devel/setup.bash"; }
_fw_source_catkin
unset -f _fw_source_catkin
[ -n "$_fw_nounset" ] && set -u
export VIRTUAL_ENV="$_fw_root/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
export ROS_MASTER_URI="${ROS_MASTER_URI:-http://localhost:11311}"
export ROS_HOSTNAME="${ROS_HOSTNAME:-localhost}"
export FRICTION_WALK_ROOT="$_fw_root"
unset _fw_root _fw_nounset
