"""Where a run's scalars go besides ``progress.csv`` (which every run writes: the studies read
it): one of TorchRL's experiment loggers (``torchrl.record.loggers``), chosen by ``logger=`` in
``conf/train.yaml``. ``tensorboard`` (the default) writes ``<run>/tensorboard`` and, on resume,
drops the events a killed run wrote after its checkpoint; ``csv`` writes ``<run>/csv_logs``;
``wandb`` (the ``wandb`` extra; ``WANDB_MODE=offline`` keeps it on this machine, under
``<run>/wandb``) and ``mlflow`` (the ``mlflow`` extra; ``MLFLOW_TRACKING_URI``, else a file
store in ``<run>/mlruns``) log to those services; ``none`` logs nowhere else."""

from __future__ import annotations

import os
from pathlib import Path

from torchrl.record.loggers import TensorboardLogger

from pakt_rl.config import check_logger


def make_logger(kind: str, out: Path, name: str, resumed_at: int | None = None):
    """The run's TorchRL logger (None for ``none``); ``name``: the experiment's name in the
    service; ``resumed_at``: the checkpoint's env step of a resumed run."""
    check_logger(kind)
    if kind == "none":
        return None
    if kind == "tensorboard":
        # The checkpoint's own step was logged before the checkpoint: purge from the step after it.
        return _ResumableTensorboard(exp_name="tensorboard", log_dir=str(out),
                                     purge_step=None if resumed_at is None else resumed_at + 1)
    if kind == "csv":
        from torchrl.record.loggers import CSVLogger

        return CSVLogger(exp_name="csv_logs", log_dir=str(out))
    if kind == "wandb":
        from torchrl.record.loggers import WandbLogger

        return WandbLogger(exp_name=name, save_dir=str(out), project="pakt",
                           offline=os.environ.get("WANDB_MODE") == "offline")
    from torchrl.record.loggers import MLFlowLogger

    uri = os.environ.get("MLFLOW_TRACKING_URI")
    if uri is None:  # a file store in the run (MLflow 3 asks for this opt-in: it would rather have a database)
        os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
        uri = (out / "mlruns").resolve().as_uri()
    return MLFlowLogger(exp_name=name, tracking_uri=uri)


class _ResumableTensorboard(TensorboardLogger):
    """TorchRL's TensorBoard logger whose writer drops the events from step ``purge_step`` on
    (those a killed run wrote after the checkpoint this run resumes from)."""

    def __init__(self, exp_name: str, log_dir: str, purge_step: int | None):
        self.purge_step = purge_step
        super().__init__(exp_name=exp_name, log_dir=log_dir)

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(log_dir=os.path.join(self.log_dir, self.exp_name), purge_step=self.purge_step)
