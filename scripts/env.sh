# Source me: `source scripts/env.sh` gives a shell where `ros2 run` works.
#
# It activates the project venv (ROS 2 Jazzy from PyPI wheels), adds the venv as an ament
# prefix, sources the colcon overlay ros2_ws/install, and -- only where no real `ros2` is on
# PATH -- puts the project's small ros2 command (scripts/bin/ros2) on PATH.
# It does not build anything: run `scripts/setup.sh` (or `make test`) first.
_deprover_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
_deprover_venv="${DEPROVER_VENV:-$_deprover_root/.venv}"
if [ ! -f "$_deprover_venv/bin/activate" ] || [ ! -f "$_deprover_root/ros2_ws/install/setup.bash" ]; then
  echo "deprover env: not set up yet; run: $_deprover_root/scripts/setup.sh" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_deprover_venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$_deprover_venv:"*) ;;
  *) export AMENT_PREFIX_PATH="$_deprover_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
# colcon's setup scripts read unset variables; relax nounset while sourcing them.
_deprover_had_u=0; case $- in *u*) _deprover_had_u=1; set +u ;; esac
# shellcheck disable=SC1091
source "$_deprover_root/ros2_ws/install/setup.bash"
[ "$_deprover_had_u" = 1 ] && set -u
export DEPROVER_ROOT="$_deprover_root"
# Fast DDS: keep discovery on this machine unless the user said otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if ! command -v ros2 >/dev/null 2>&1 || [ "$(command -v ros2)" = "$_deprover_root/scripts/bin/ros2" ]; then
  case ":$PATH:" in
    *":$_deprover_root/scripts/bin:"*) ;;
    *) export PATH="$_deprover_root/scripts/bin:$PATH" ;;
  esac
fi
unset _deprover_root _deprover_venv _deprover_had_u
