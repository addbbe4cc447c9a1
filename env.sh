# The project's environment, for a bash shell: `source env.sh`.
# The venv's Python with the ROS 2 wheels, the venv as the ROS prefix (the
# wheels put their share/ there), the DDS middleware, the colcon overlay,
# and the nodes and tools of both packages on PATH by name (chain_drive_node,
# engine_sim, vehicle_sim, chain-bag, chain-topic, chain-model, ...), as
# `ros2 run` would find them.  The Makefile's targets run in it too.
if ! (return 0 2>/dev/null); then
  echo "env.sh: source it (source env.sh), do not run it" >&2
  exit 2
fi
CHAIN_DRIVE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -f "$CHAIN_DRIVE_ROOT/.venv/bin/activate" ] || [ ! -f "$CHAIN_DRIVE_ROOT/ros_ws/install/setup.bash" ]; then
  echo "env.sh: the workspace is not built yet: run 'make build' in $CHAIN_DRIVE_ROOT first" >&2
  return 1
fi
source "$CHAIN_DRIVE_ROOT/.venv/bin/activate"
export AMENT_PREFIX_PATH="$CHAIN_DRIVE_ROOT/.venv"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
source "$CHAIN_DRIVE_ROOT/ros_ws/install/setup.bash"
for _chain_drive_lib in "$CHAIN_DRIVE_ROOT/ros_ws/install/motorcycle_sim/lib/motorcycle_sim" \
                        "$CHAIN_DRIVE_ROOT/ros_ws/install/chain_drive/lib/chain_drive"; do
  case ":$PATH:" in
    *":$_chain_drive_lib:"*) ;;
    *) PATH="$_chain_drive_lib:$PATH" ;;
  esac
done
unset _chain_drive_lib
export PATH CHAIN_DRIVE_ROOT
