# Sourced by the scripts: paths and the environment the package runs in.
# shellcheck shell=bash

HULL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
HULL_BUILD="${HULL_BUILD:-$HULL_ROOT/build}"
# ROS tools are Debian's Python scripts: a user Python first on PATH lacks catkin_pkg.
export PATH="/usr/bin:$PATH"
export ROS_HOME="${ROS_HOME:-$HULL_BUILD/ros_home}"
# Relative topic names and rosout would otherwise look for a master at start-up.
if [[ -z ${ROSCONSOLE_FORMAT:-} ]]; then
  export ROSCONSOLE_FORMAT='[${severity}] [${time}] [${node}]: ${message}'
fi

hull_source_devel() {
  if [[ ! -f "$HULL_BUILD/devel/setup.bash" ]]; then
    echo "hull_modelling is not built yet: run scripts/setup" >&2
    return 1
  fi
  # setup.bash reads unset variables; relax nounset while sourcing it.
  local had_u=0
  [[ $- == *u* ]] && had_u=1 && set +u
  # shellcheck disable=SC1091
  source "$HULL_BUILD/devel/setup.bash"
  [[ $had_u == 1 ]] && set -u
  return 0
}
