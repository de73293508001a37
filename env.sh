# Source me:  . ./env.sh
# Puts the workspace's virtual environment and install/ space on the current shell, so the
# `airspring` command and the node executables (install/<pkg>/lib/<pkg>/) work by hand.
# On a stock ROS 2 Jazzy install use `source /opt/ros/jazzy/setup.bash && source install/setup.bash`
# instead; nothing in src/ depends on this file.

_airspring_ws="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_airspring_venv="${_airspring_ws}/.venv"

if [ ! -x "${_airspring_venv}/bin/python" ]; then
  echo "env.sh: ${_airspring_venv} is missing; run 'make' in ${_airspring_ws} first" >&2
  return 1 2>/dev/null || exit 1
fi

export VIRTUAL_ENV="${_airspring_venv}"
case ":${PATH}:" in
  *":${_airspring_venv}/bin:"*) ;;
  *) export PATH="${_airspring_venv}/bin:${PATH}" ;;
esac
# ament_index and CMake must see the venv itself (the ROS wheels install their share/ there).
case ":${AMENT_PREFIX_PATH:-}:" in
  *":${_airspring_venv}:"*) ;;
  *) export AMENT_PREFIX_PATH="${_airspring_venv}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
  *":${_airspring_venv}:"*) ;;
  *) export CMAKE_PREFIX_PATH="${_airspring_venv}${CMAKE_PREFIX_PATH:+:${CMAKE_PREFIX_PATH}}" ;;
esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"

if [ -f "${_airspring_ws}/install/setup.sh" ]; then
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="${_airspring_ws}/install" . "${_airspring_ws}/install/setup.sh"
  case ":${PATH}:" in
    *":${_airspring_ws}/install/airspring_integrator/lib/airspring_integrator:"*) ;;
    *) export PATH="${_airspring_ws}/install/airspring_integrator/lib/airspring_integrator:${PATH}" ;;
  esac
fi
unset _airspring_ws _airspring_venv
