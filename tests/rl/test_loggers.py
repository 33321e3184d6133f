"""logger=: a run's rows reach the chosen TorchRL logger with progress.csv's values, TensorBoard
drops what a killed run logged after the checkpoint it resumes from, and a logger whose extra
is missing is named before anything runs."""

import csv
import os

import pytest

from pakt_env.errors import ConfigError
from pakt_rl.config import check_logger
from pakt_rl.training.trainer import RunLog

ROWS = [{"env_step": 10, "episode": 1, "success": 0, "critic_loss": 0.5},
        {"env_step": 20, "episode": 2, "success": 1, "critic_loss": 0.25, "eval_success_rate": 0.75},
        {"env_step": 30, "episode": 3, "success": 1, "critic_loss": 0.125}]


def _log(out, kind, rows, resumed_at=None):
    out.mkdir(parents=True, exist_ok=True)
    log = RunLog(out, resumed_at, False, "peg/pakt/kinesthetic", 100, kind)
    for row in rows:
        log.update({k: v for k, v in row.items() if k != "env_step"}, evaluation="eval_success_rate" in row)
        log.flush({"env_step": row["env_step"]})
    log.close()


def _tensorboard(out) -> dict:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(out / "tensorboard")).Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in events.Tags()["scalars"]}


def test_tensorboard_gets_the_rows_and_a_resume_drops_what_came_after_the_checkpoint(tmp_path):
    _log(tmp_path, "tensorboard", ROWS)
    assert _tensorboard(tmp_path)["train/critic_loss"] == [(10, 0.5), (20, 0.25), (30, 0.125)]
    assert _tensorboard(tmp_path)["eval/eval_success_rate"] == [(20, 0.75)]
    _log(tmp_path, "tensorboard", [{"env_step": 30, "episode": 3, "success": 0, "critic_loss": 2.0}], resumed_at=20)
    assert _tensorboard(tmp_path)["train/critic_loss"] == [(10, 0.5), (20, 0.25), (30, 2.0)]
    steps = [int(r["env_step"]) for r in csv.DictReader((tmp_path / "progress.csv").open())]
    assert steps == [10, 20, 30]  # progress.csv, always written, holds the same one history


def test_csv_and_mlflow_get_the_rows_and_none_logs_only_progress_csv(tmp_path, monkeypatch):
    _log(tmp_path / "csv", "csv", ROWS)
    lines = (tmp_path / "csv" / "csv_logs" / "scalars" / "train" / "critic_loss.csv").read_text().split()
    assert [tuple(float(x) for x in line.split(",")) for line in lines] == [(10, 0.5), (20, 0.25), (30, 0.125)]
    pytest.importorskip("mlflow")
    from mlflow.tracking import MlflowClient

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    _log(tmp_path / "mlflow", "mlflow", ROWS)
    client = MlflowClient((tmp_path / "mlflow" / "mlruns").resolve().as_uri())
    (run,) = client.search_runs([e.experiment_id for e in client.search_experiments()])
    history = client.get_metric_history(run.info.run_id, "train/critic_loss")
    assert sorted((m.step, m.value) for m in history) == [(10, 0.5), (20, 0.25), (30, 0.125)]
    _log(tmp_path / "none", "none", ROWS)
    assert sorted(os.listdir(tmp_path / "none")) == ["progress.csv"]


def test_wandb_offline_keeps_the_run_on_this_machine(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    _log(tmp_path, "wandb", ROWS)
    runs = list((tmp_path / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and any(f.suffix == ".wandb" and f.stat().st_size > 0 for f in runs[0].iterdir())


def test_an_unknown_logger_or_one_whose_extra_is_missing_is_refused_by_name(monkeypatch):
    with pytest.raises(ConfigError, match="unknown logger 'tensorbord'; valid: tensorboard, csv"):
        check_logger("tensorbord")
    monkeypatch.setattr("pakt_env.extras.find_spec", lambda name: None)
    with pytest.raises(ConfigError, match=r"logger=wandb needs the 'wandb' extra .* pip install 'pakt\[wandb\]'"):
        check_logger("wandb")
