"""The paper's controller comparison (Sec. "Controller Stack Comparison") in simulation.

Tracking: the TCP follows a square in the xy-plane with a sinusoid in z, commanded as absolute
poses at 10 Hz; we report the mean absolute error per axis between the commanded pose (the
10 Hz sample the controller is tracking) and the TCP, and also against the continuous
trajectory. Contact: the TCP moves in -z toward a rigid plate with full-scale actions
(10 mm per 10 Hz step, composed with the measured pose); once the *estimated* external force
exceeds 10 N — checked at 10 Hz only, as in the paper — the command holds the measured pose.
We report the peak ground-truth contact force. Both experiments are also swept over the speed
(tracking speed, approach step) to show how the orderings depend on it. Usage::

    pakt-bench-controllers --out results/controllers
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np

from pakt_env.backends.mujoco_plant import ENV_CONAFFINITY, ENV_CONTYPE, MujocoPanda
from pakt_env.control.stack import ControlStack
from pakt_env.io import atomic_save_figure, atomic_write_json, atomic_write_text
from pakt_env.robot import RobotParams

CONTROLLERS = ("pakt", "c2", "c3", "c4", "c5")
LABELS = {"pakt": "C1 (PAKT)", "c2": "C2", "c3": "C3", "c4": "C4", "c5": "C5 (HIL-SERL)"}
PAPER = {  # paper table "Average tracking error and contact force": [x, y, z] mm, peak N
    "pakt": ([16.8, 14.1, 9.6], 22.5),
    "c2": ([16.6, 14.1, 9.6], 33.9),
    "c3": ([24.8, 22.5, 16.2], 46.5),
    "c4": ([24.8, 22.4, 16.0], 45.0),
    "c5": ([100.5, 37.2, 16.8], 28.2),
}


@dataclass(frozen=True)
class TrackingSpec:
    """Square of side ``side`` [m] centred on the start pose, traversed at ``speed`` [m/s],
    with ``z = amplitude sin(2 pi t / period)`` [m, s]; starts at a corner after ``settle`` s."""

    side: float = 0.2
    speed: float = 0.06
    amplitude: float = 0.02
    period: float = 2.0
    settle: float = 2.0

    @property
    def duration(self) -> float:
        return 4 * self.side / self.speed

    def position(self, t: float, center: np.ndarray) -> np.ndarray:
        """Commanded TCP position at time ``t`` [s] from the start of the square."""
        s = np.clip(t, 0.0, self.duration) * self.speed
        h = self.side / 2
        corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]])
        edge = min(int(s // self.side), 3)
        frac = (s - edge * self.side) / self.side
        xy = corners[edge] + frac * (corners[edge + 1] - corners[edge])
        z = self.amplitude * np.sin(2 * np.pi * t / self.period) if t > 0 else 0.0
        return center + np.array([xy[0], xy[1], z])


@dataclass(frozen=True)
class ContactSpec:
    """Plate ``gap`` [m] below the start TCP; approach step [m per 10 Hz step]; stop threshold
    [N] on the estimated force; ``hold`` [s] after the stop; plate contact ``solref``;
    physics ``timestep`` [s]."""

    gap: float = 0.05
    approach_step: float = 0.01
    threshold: float = 10.0
    hold: float = 2.0
    solref: tuple[float, float] = (0.002, 1.0)
    timestep: float = 5e-4


def run_tracking(controller: str, spec: TrackingSpec, robot: RobotParams, task: str) -> dict:
    plant = MujocoPanda(robot)
    stack = ControlStack(controller, task, robot=robot)
    stack.reset(plant.read_state())
    p_home, R_home = plant.tcp_pose()
    ticks = robot.ticks_per_action
    # Move to the first corner and settle (not scored).
    stack.command_pose(spec.position(0.0, p_home), R_home)
    for _ in range(int(round(spec.settle / robot.policy_dt)) * ticks):
        plant.write_torque(stack.tick(plant.read_state()))
        plant.tick()
    n_steps = int(round(spec.duration / robot.policy_dt))
    times, err_cmd, err_traj = [], [], []
    for k in range(n_steps):
        t0 = k * robot.policy_dt
        command = spec.position(t0, p_home)
        stack.command_pose(command, R_home)
        for i in range(ticks):
            plant.write_torque(stack.tick(plant.read_state()))
            plant.tick()
            t = t0 + (i + 1) * robot.control_dt
            p = plant.tcp_pose()[0]
            times.append(t)
            err_cmd.append(command - p)
            err_traj.append(spec.position(t, p_home) - p)
    err_cmd, err_traj = np.array(err_cmd), np.array(err_traj)
    return {
        "time": np.array(times),
        "error": err_cmd,
        "mean_abs_error_mm": (np.abs(err_cmd).mean(axis=0) * 1e3).tolist(),
        "mean_abs_error_vs_continuous_mm": (np.abs(err_traj).mean(axis=0) * 1e3).tolist(),
        "max_abs_error_mm": (np.abs(err_cmd).max(axis=0) * 1e3).tolist(),
    }


def _plate_scene(z_top: float, x: float, solref):
    def scene(spec: mujoco.MjSpec) -> None:
        spec.worldbody.add_geom(
            name="plate", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.15, 0.15, 0.01],
            pos=[x, 0.0, z_top - 0.01], contype=ENV_CONTYPE, conaffinity=ENV_CONAFFINITY,
            solref=list(solref),
        )
    return scene


def run_contact(controller: str, spec: ContactSpec, robot: RobotParams, task: str) -> dict:
    probe = MujocoPanda(robot)
    p_home, _ = probe.tcp_pose()
    # The fingertips are the lowest point of the hand; the plate sits `gap` below them.
    z_top = p_home[2] - spec.gap
    plant = MujocoPanda(robot, timestep=spec.timestep, scene=_plate_scene(z_top, p_home[0], spec.solref))
    stack = ControlStack(controller, task, robot=robot)
    stack.reset(plant.read_state())
    ticks = robot.ticks_per_action
    times, force_true, force_est = [], [], []
    stopped_at = None
    n_steps = int(round((spec.gap / spec.approach_step * 3 + spec.hold) / robot.policy_dt))
    for k in range(n_steps):
        p, R = plant.tcp_pose()
        if stopped_at is None and np.linalg.norm(stack.wrench_estimate[:3]) > spec.threshold:
            stopped_at = k * robot.policy_dt
        if stopped_at is None:
            stack.command_pose(p + np.array([0.0, 0.0, -spec.approach_step]), R)
        else:
            stack.command_pose(p, R)  # zero action: hold the measured pose
        for _ in range(ticks):
            plant.write_torque(stack.tick(plant.read_state()))
            plant.tick()
            times.append(plant.data.time)
            force_true.append(plant.contact_wrench()[2])
            force_est.append(stack.wrench_estimate[2])
        if stopped_at is not None and k * robot.policy_dt > stopped_at + spec.hold:
            break
    force_true = np.array(force_true)
    return {
        "time": np.array(times),
        "force": force_true,
        "force_estimate": np.array(force_est),
        "peak_force_N": float(force_true.max()),
        "final_force_N": float(force_true[-1]),
        "stop_time_s": stopped_at,
    }


def _lowpass(x: np.ndarray, cutoff_hz: float, rate_hz: float) -> np.ndarray:
    from scipy.signal import butter, filtfilt

    b, a = butter(2, cutoff_hz / (0.5 * rate_hz))
    return filtfilt(b, a, x, axis=0)


def _plots(out, tracking: dict, contact: dict, rate_hz: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(18, 4))
    for c, res in tracking.items():
        err = _lowpass(res["error"] * 1e3, 7.0, rate_hz)
        for i, ax in enumerate(axes[:3]):
            ax.plot(res["time"], err[:, i], label=LABELS[c], lw=1)
    for i, ax in enumerate(axes[:3]):
        ax.set(title=f"tracking error {'xyz'[i]} (7 Hz low-pass)", xlabel="t [s]", ylabel="[mm]")
    for c, res in contact.items():
        axes[3].plot(res["time"], res["force"], label=LABELS[c], lw=1)
    axes[3].set(title="contact force (ground truth)", xlabel="t [s]", ylabel="F_z [N]")
    axes[3].legend()
    fig.tight_layout()
    atomic_save_figure(fig, out / "controller_comparison.png", dpi=110)
    plt.close(fig)


def markdown_table(summary: dict) -> str:
    lines = [
        "| Controller | tracking error x, y, z [mm] (sim) | paper | peak contact force [N] (sim) | paper |",
        "|---|---|---|---|---|",
    ]
    for c, row in summary.items():
        err = ", ".join(f"{v:.1f}" for v in row["mean_abs_error_mm"])
        paper_err, paper_f = PAPER[c]
        lines.append(
            f"| {LABELS[c]} | [{err}] | {paper_err} | {row['peak_force_N']:.1f} | {paper_f} |"
        )
    return "\n".join(lines) + "\n"


TRACKING_SPEEDS = (0.03, 0.06, 0.10)  # [m/s] along the square's edges
APPROACH_STEPS = (0.002, 0.005, 0.01)  # [m per 10 Hz step] = 0.02, 0.05, 0.1 m/s


def sweep_table(sweep: dict, key: str, fmt) -> str:
    values = next(iter(sweep.values())).keys()
    lines = ["| Controller | " + " | ".join(values) + " |", "|---" * (len(values) + 1) + "|"]
    for c, row in sweep.items():
        lines.append(f"| {LABELS[c]} | " + " | ".join(fmt(row[v][key]) for v in values) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/controllers", help="output folder")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS)
    parser.add_argument("--task", default="peg", help="task whose reference limits C1 uses")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--no-sweep", action="store_true", help="skip the speed sweeps")
    args = parser.parse_args(argv)
    out = Path(args.out)
    robot = RobotParams.load()
    tspec, cspec = TrackingSpec(), ContactSpec()
    tracking, contact, summary = {}, {}, {}
    for c in args.controllers:
        t0 = time.perf_counter()
        tracking[c] = run_tracking(c, tspec, robot, args.task)
        contact[c] = run_contact(c, cspec, robot, args.task)
        summary[c] = {
            k: v for k, v in {**tracking[c], **contact[c]}.items() if not isinstance(v, np.ndarray)
        }
        print(f"{LABELS[c]:14s} tracking {np.round(summary[c]['mean_abs_error_mm'], 1)} mm, "
              f"peak force {summary[c]['peak_force_N']:.1f} N ({time.perf_counter() - t0:.0f} s)")
    tracking_sweep, contact_sweep = {}, {}
    if not args.no_sweep:
        for c in args.controllers:
            tracking_sweep[c] = {
                f"{v:.2f} m/s": {"mean_abs_error_mm": run_tracking(
                    c, TrackingSpec(speed=v), robot, args.task)["mean_abs_error_mm"]}
                for v in TRACKING_SPEEDS
            }
            contact_sweep[c] = {
                f"{s / robot.policy_dt:.2f} m/s": {"peak_force_N": run_contact(
                    c, ContactSpec(approach_step=s), robot, args.task)["peak_force_N"]}
                for s in APPROACH_STEPS
            }
    report = {
        "tracking_spec": asdict(tspec),
        "contact_spec": asdict(cspec),
        "reference_limits_task": args.task,
        "results": summary,
        "paper": {c: {"mean_abs_error_mm": PAPER[c][0], "peak_force_N": PAPER[c][1]} for c in summary},
        "tracking_speed_sweep": tracking_sweep,
        "contact_speed_sweep": contact_sweep,
    }
    atomic_write_json(out / "controller_comparison.json", report)
    table = markdown_table(summary)
    if tracking_sweep:
        table += "\nMean absolute tracking error [mm] (x, y, z) by edge speed:\n\n" + sweep_table(
            tracking_sweep, "mean_abs_error_mm", lambda e: ", ".join(f"{x:.1f}" for x in e))
        table += "\nPeak contact force [N] by approach speed:\n\n" + sweep_table(
            contact_sweep, "peak_force_N", lambda f: f"{f:.1f}")
    atomic_write_text(out / "controller_comparison.md", table)
    print(table)
    if not args.no_plots:
        _plots(out, tracking, contact, robot.control_rate_hz)
    return report


if __name__ == "__main__":
    main()
