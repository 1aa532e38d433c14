# Source this to use the workspace by hand: venv plus the colcon install overlay.
_iwm_top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$_iwm_top/.venv/bin/activate"
# colcon's setup scripts read unset variables; relax nounset while sourcing them.
_iwm_nounset=$(set +o | grep nounset); set +u
# shellcheck disable=SC1091
source "$_iwm_top/ros2_ws/install/local_setup.bash"
eval "$_iwm_nounset"; unset _iwm_nounset _iwm_top
