"""The standard simulation_interfaces services (what tools written for Gazebo or Isaac Sim call),
where that package is installed: every normal Jazzy install can have it; the PyPI wheels do not,
so this path is not exercised by the tests here."""

from __future__ import annotations

from ..runtime import Reset


def make_simulation_interfaces(node, group) -> bool:
    """Create reset_simulation, step_simulation and get_simulation_state on `node` (an
    IceMeltNode); False where simulation_interfaces is not installed."""
    try:
        from simulation_interfaces.srv import GetSimulationState, ResetSimulation, StepSimulation
    except ImportError:
        return False
    async def reset(q, r):
        return _sim_result(r, *(await node.request(Reset())))

    async def step(q, r):
        return _sim_result(r, *(await node.request(node.step_command(q.steps))))

    node.create_service(ResetSimulation, "reset_simulation", reset, callback_group=group)
    node.create_service(StepSimulation, "step_simulation", step, callback_group=group)

    def get_state(q, r):
        from simulation_interfaces.msg import SimulationState

        r.state.state = SimulationState.PAUSED if node.runner.paused else SimulationState.PLAYING
        return _sim_result(r, True, "")

    node.create_service(GetSimulationState, "get_simulation_state", get_state, callback_group=group)
    return True


def _sim_result(res, ok: bool, message: str):
    """Fill a simulation_interfaces response: a Result field (result, error_message) in current
    releases, success/status_message in early ones."""
    if hasattr(res, "result"):
        from simulation_interfaces.msg import Result

        res.result.result = Result.OK if ok else Result.OPERATION_FAILED
        res.result.error_message = "" if ok else message
    else:
        res.success, res.status_message = ok, message
    return res
