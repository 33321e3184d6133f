"""A person at a real cell, played here by scripted switches and an injected push: the dead-man
switch in training sessions and demonstrations, the success key labelling classifier frames."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.operators import InterventionRule, PersonSwitches, ScriptedSwitch
from pakt_env.operators.session import OperatorSession
from pakt_env.wrappers import GuideMode


def test_a_persons_session_intervenes_exactly_while_the_dead_man_switch_is_held():
    env = PaktEnv(task="peg", obs_mode="state")
    held = {"now": False}
    session = OperatorSession(env, "person", seed=0, dead_man=ScriptedSwitch(lambda: held["now"]))
    session.reset(seed=0)
    session.take_over()  # the person decides, not the caller
    assert not env.guiding
    push = GuideMode(env)
    pattern = [False, True, True, False, True, False]
    log = []
    for pressed in pattern:
        held["now"] = pressed
        push.set_wrench([10.0, 0.0, 0.0, 0.0, 0.0, 0.0] if pressed else np.zeros(6))
        _, _, _, _, info = session.step(np.zeros(6))
        log.append((info["intervention"], info["takeover"], info["executed_action"]))
    assert [i for i, _, _ in log] == pattern
    assert [t for _, t, _ in log] == [False, True, False, False, True, False]  # two presses, two events
    assert all(np.abs(a).max() > 0 for i, _, a in log if i) and all(not a.any() for i, _, a in log if not i)
    with pytest.raises(ValueError, match="a person decides when to intervene"):
        OperatorSession(env, "person", seed=0, rule=InterventionRule.load(), dead_man=ScriptedSwitch(lambda: False))
    env.close()


def test_a_person_records_demonstrations_accepted_by_the_envs_reward():
    """Success is the env's reward (here a stand-in classifier: the fifth step of an episode);
    guided steps are stored as the realized guided action, the others as holding (zero)."""
    from pakt_rl.data.demos import record_demos

    steps = {"n": 0}

    def classifier(obs):
        steps["n"] += 1
        return steps["n"] % 5 == 0

    env = PaktEnv(task="peg", obs_mode="state", reward_fn=classifier)
    held = ScriptedSwitch(lambda: steps["n"] % 5 in (1, 2))  # the 2nd and 3rd step of each episode
    push = GuideMode(env)
    push.set_wrench([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    demos = record_demos(env, "person", 2, seed=0, dead_man=held)
    env.close()
    assert [e["length"] for e in demos["episodes"]] == [5, 5] and demos["meta"]["operator"] == "person"
    actions = demos["transitions"]["action"].numpy().reshape(2, 5, 6)
    moved = np.abs(actions).max(axis=-1) > 0
    assert (moved == [False, True, True, False, False]).all()


def test_the_success_key_labels_frames_and_episodes_restart_at_their_length():
    from pakt_rl.data.classifier_frames import collect_labelled_frames, never_success
    from pakt_rl.seeds import run_seed

    env = PaktEnv(task="peg", obs_mode="pixels", image_size=16, task_params={"episode_length": 4},
                  reward_fn=never_success)
    resets = []
    reset = env.reset
    env.reset = lambda **kw: (resets.append(kw.get("seed")), reset(**kw))[1]
    ticks = {"n": 0}

    def key():
        ticks["n"] += 1
        return ticks["n"] % 3 == 0

    data = collect_labelled_frames(env, ScriptedSwitch(lambda: False), ScriptedSwitch(key), n_pos=3, n_neg=4, seed=7)
    env.close()
    assert data["images"].shape == (7, 2, 16, 16, 3) and data["images"].any()
    assert data["label"].tolist() == [False, False, True, False, False, True, True]  # negatives stop at 4
    assert data["kind"].tolist() == [0 if x else -1 for x in data["label"]]
    assert resets == [run_seed(7, "classifier", k) for k in range(3)]  # 9 steps in episodes of 4: three episodes
    with pytest.raises(TimeoutError, match="0 of 1 positives and 2 of 2 negatives labelled in 5 steps"):
        collect_labelled_frames(PaktEnv(task="peg", obs_mode="pixels", image_size=16), ScriptedSwitch(lambda: False),
                                ScriptedSwitch(lambda: False), n_pos=1, n_neg=2, max_steps=5)


def test_unset_switch_devices_are_named():
    with pytest.raises(ValueError, match="operator.switches.dead_man.device is not set"):
        PersonSwitches.load().open("dead_man")
    with pytest.raises(ValueError, match="unknown key operator.switches.pedal"):
        PersonSwitches.load({"pedal": {"device": "/dev/x", "key": "KEY_A"}})


def test_a_person_on_a_spacemouse_takes_over_while_the_cap_is_deflected():
    """HIL-SERL's interface for B and H on a cell: a non-zero reading takes over and is the
    stored action; the cap at rest hands back to the policy."""
    from pakt_env.operators import Person, ScriptedDevice

    env = PaktEnv(task="peg", obs_mode="state")
    reading = {"now": np.zeros(6)}
    person = Person.load({"interface": "spacemouse"})
    session = OperatorSession(env, "person", seed=0, model=person, device=ScriptedDevice(lambda: reading["now"]))
    session.reset(seed=0)
    policy = np.full(6, 0.1)
    push = np.array([0.0, 0.6, 0.0, 0.0, 0.0, 0.0])
    pattern = [False, True, True, False, True, False]
    log = []
    for deflected in pattern:
        reading["now"] = push if deflected else np.zeros(6)
        _, _, _, _, info = session.step(policy)
        log.append((info["intervention"], info["takeover"], info["executed_action"].copy()))
    env.close()
    assert [i for i, _, _ in log] == pattern
    assert [t for _, t, _ in log] == [False, True, False, False, True, False]  # two deflections, two events
    for intervened, _, action in log:
        np.testing.assert_allclose(action, push if intervened else policy, rtol=0, atol=1e-7)
    with pytest.raises(ValueError, match="unknown operator.interface 'joystick'; valid: hand, spacemouse, keyboard"):
        Person.load({"interface": "joystick"})
    with pytest.raises(ValueError, match="operator.keyboard.device is not set"):
        Person.load({"interface": "keyboard"}).open_device()


def test_a_person_records_demonstrations_with_a_spacemouse_the_cap_at_rest_holding():
    from pakt_env.operators import Person, ScriptedDevice
    from pakt_rl.data.demos import record_demos

    steps = {"n": 0}

    def classifier(obs):
        steps["n"] += 1
        return steps["n"] % 4 == 0

    env = PaktEnv(task="peg", obs_mode="state", reward_fn=classifier)
    device = ScriptedDevice(lambda: [0.0, 0.0, -0.5, 0.0, 0.0, 0.0] if steps["n"] % 4 in (1, 2) else np.zeros(6))
    demos = record_demos(env, "person", 2, seed=0, operator_model=Person.load({"interface": "spacemouse"}),
                         device=device)
    env.close()
    actions = demos["transitions"]["action"].numpy().reshape(2, 4, 6)
    assert demos["transitions"]["intervention"].all()  # every demonstration step is the person's
    assert (np.abs(actions).max(-1) > 0).tolist() == [[False, True, True, False]] * 2
    assert np.allclose(actions[:, 1:3, 2], -0.5)


class RecordedHid:
    """A HID device's report stream, replayed: what pyspacemouse's DeviceSpec reads."""

    def __init__(self, reports):
        self.reports = list(reports)

    def read(self, size):
        return self.reports.pop(0) if self.reports else []


def _report(channel: int, values) -> list[int]:
    """A SpaceNavigator HID report: the channel, then three little-endian int16."""
    out = [channel]
    for v in values:
        out += list(int(v).to_bytes(2, "little", signed=True))
    return out


def test_the_spacemouse_reader_decodes_hid_reports_into_tcp_frame_deflections():
    """pyspacemouse's SpaceNavigator decoding behind PySpaceMouseDevice, on a synthetic report
    stream (translation, then rotation, then the cap released): the deflection is the spec's
    int16 / axis_scale with its per-axis signs, mapped by axis_signs, after the deadzone."""
    import copy

    pyspacemouse = pytest.importorskip("pyspacemouse")
    from pakt_env.operators import PySpaceMouseDevice
    from pakt_env.operators.devices import apply_deadzone

    spec = copy.deepcopy(pyspacemouse.pyspacemouse.device_specs["SpaceNavigator"])
    counts = {"x": 175, "y": -70, "z": 10, "pitch": 0, "roll": 105, "yaw": -210}
    spec.device = RecordedHid([_report(1, [counts["x"], counts["y"], counts["z"]]),
                               _report(2, [counts["pitch"], counts["roll"], counts["yaw"]]),
                               _report(1, [0, 0, 0]), _report(2, [0, 0, 0])])
    signs = (1, -1, 1, 1, 1, -1)
    reader = PySpaceMouseDevice(deadzone=0.05, axis_signs=signs, device=spec)
    reader.read()  # the translation report
    rotated = reader.read()  # and the rotation report: the full state
    axes = ("x", "y", "z", "roll", "pitch", "yaw")
    raw = np.array([spec.mappings[a].scale * counts[a] / spec.axis_scale for a in axes]) * signs
    np.testing.assert_allclose(rotated, apply_deadzone(raw, 0.05), rtol=0, atol=1e-12)
    assert rotated[0] > 0 and rotated[2] == 0.0  # z: 10 / 350 is inside the deadzone
    reader.read()
    assert not reader.read().any()  # released: zero, the policy acts again


def test_a_spacemouse_person_without_the_extra_or_the_device_is_named(monkeypatch, tmp_path):
    import subprocess
    import sys

    from pakt_env.operators import Person
    from pakt_env.operators.devices import DeviceUnavailable

    person = Person.load({"interface": "spacemouse"})
    with monkeypatch.context() as patch:
        patch.setitem(sys.modules, "pyspacemouse", None)
        with pytest.raises(DeviceUnavailable, match=r'pip install "pakt\[spacemouse\]"'):
            person.open_device()
    # Installed, on a machine without hidapi or without a SpaceMouse: named, in one line from the CLI.
    out = subprocess.run([sys.executable, "-c", "import sys; from pakt_rl.cli import record_demos_main as m; "
                          "sys.argv[0] = 'pakt-record-demos'; m()", "+task=peg", "operator=person",
                          "operator.interface=spacemouse", "num_demos=1", f"hydra.run.dir={tmp_path}"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2, out.stderr[-2000:]
    assert "pakt-record-demos: error:" in out.stderr and "SpaceMouse" in out.stderr
    assert "Traceback" not in out.stderr
