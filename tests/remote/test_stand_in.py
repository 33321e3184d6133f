"""A simulated cell for the rehearsal: a server whose simulated person pushes the robot inside the
server's physics while the client's dead-man switch holds guide mode, and the client-side
stand-in person (operator.stand_in) that works the switches and the SpaceMouse from the cell's
truth. Lockstep servers in a thread, bound to 127.0.0.1, stopped at teardown."""


import numpy as np
import pytest

pytest.importorskip("zmq")

from pakt_env.envs import PaktEnv  # noqa: E402
from pakt_env.operators import Person  # noqa: E402
from pakt_env.operators.session import OperatorSession  # noqa: E402
from pakt_env.remote.server import ControlServer  # noqa: E402


def test_the_servers_simulated_person_pushes_the_robot_only_while_the_dead_man_switch_is_held(serve):
    """The push is in the server's physics: the client injects nothing; the stack's observer
    measures it and the admittance moves the robot toward the task's path (first its hover point
    above the hole), and the guided steps come back as interventions with their stored action."""
    results = {}
    for person in (False, True):
        server = serve(simulated_person=person)
        env = PaktEnv(task="peg", obs_mode="state", server=server.address)
        assert env.link.server_info["simulated_person"] is person
        env.reset(seed=0)
        start = env.state.tcp_p.copy()
        for _ in range(3):  # released: the hand is off, the policy's zero action holds the pose
            env.step(np.zeros(6))
        released = np.linalg.norm(env.state.tcp_p - start)
        env.set_guiding(True)
        guided = [env.step(np.zeros(6))[4] for _ in range(10)]
        env.set_guiding(False)
        moved = env.state.tcp_p.copy()
        for _ in range(3):
            env.step(np.zeros(6))
        results[person] = (released, start, moved, guided, np.linalg.norm(env.state.tcp_p - moved))
        env.close()
    released, start, moved, guided, after = results[True]
    task = PaktEnv(task="peg", obs_mode="state").task
    from pakt_env.operators.simulated import InsertionPath

    hover = InsertionPath(task).hover_p
    assert released < 2e-4  # before the press: no push
    assert np.linalg.norm(moved - start) > 2e-3  # pushed millimetres in a second
    assert np.linalg.norm(moved - hover) < np.linalg.norm(start - hover)  # toward the path
    assert all(info["intervention"] for info in guided) and np.abs(guided[-1]["intervene_action"]).max() > 0
    assert after < 2e-3  # let go: the robot stops where the person left it
    # Without the simulated person the same presses move nothing.
    assert np.linalg.norm(results[False][2] - results[False][1]) < 2e-4


def test_a_stand_in_guiding_by_hand_needs_a_server_that_pushes(serve):
    env = PaktEnv(task="peg", obs_mode="state", server=serve().address)
    with pytest.raises(ValueError, match="start pakt-control-server with --simulated-person"):
        OperatorSession(env, "person", seed=0, model=Person.load({"stand_in": True}))
    env.close()
    with pytest.raises(ValueError, match="--simulated-person needs a simulated backend"):
        ControlServer("tcp://127.0.0.1:*", backend="fr3", realtime=True, simulated_person=True)


@pytest.mark.parametrize("interface", ["hand", "spacemouse"])
def test_a_stand_in_records_demonstrations_on_a_simulated_cell(serve, interface):
    """The stand-in holds the switch (or drives the SpaceMouse) through each demonstration and
    the robot reaches the goal; success is the env's reward, here the server's truth."""
    from pakt_rl.data.demos import record_demos

    server = serve(simulated_person=interface == "hand")
    env = PaktEnv(task="peg", obs_mode="state", server=server.address)
    person = Person.load({"stand_in": True, "interface": interface})
    demos = record_demos(env, "person", 1, seed=0, operator_model=person)
    env.close()
    assert len(demos["episodes"]) == 1 and demos["episodes"][0]["success"]
    assert demos["transitions"]["intervention"].all()
    assert demos["transitions"]["terminated"][-1]  # ended by success
    assert np.abs(demos["transitions"]["action"].numpy()).max() > 0.1


def test_a_stand_in_on_a_spacemouse_takes_over_by_the_supervisors_rule_from_the_truth(serve):
    """While training, the stand-in takes over when the supervisor's rule says so (here: a
    policy that drives away from the path leaves the corridor) and hands back once back on it."""
    server = serve()
    env = PaktEnv(task="peg", obs_mode="state", server=server.address)
    session = OperatorSession(env, "person", seed=0, model=Person.load({"stand_in": True, "interface": "spacemouse"}))
    session.reset(seed=0)
    away = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # up, away from the hole
    log = [session.step(away)[4] for _ in range(40)]
    env.close()
    takeovers = [i for i, info in enumerate(log) if info["takeover"]]
    assert takeovers, "the stand-in never took over"
    first = takeovers[0]
    assert not any(info["intervention"] for info in log[:first])  # the policy acted until then
    assert log[first]["intervention"] and log[first]["executed_action"][2] < 0  # and pushed back down
