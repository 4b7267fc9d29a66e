"""Metrics to CSV (always) and TensorBoard (optional, with tensorboardX installed)."""

import csv
import os

from mcplanner import sharding


class MetricsLogger:
    """Appends one row per logged step to `path`. On resume, rows past `resume_step` are dropped, so the CSV
    matches the checkpoint it continues from."""

    def __init__(self, path, resume_step=None, tensorboard_dir=None):
        self.path = path
        self._fields = None
        if resume_step is not None and os.path.exists(path):
            with open(path, newline='') as f:
                rows = [r for r in csv.DictReader(f) if int(r['step']) <= resume_step]
            if rows:
                self._fields = list(rows[0].keys())
            tmp = path + '.partial'
            with open(tmp, 'w', newline='') as f:
                if self._fields:
                    w = csv.DictWriter(f, fieldnames=self._fields)
                    w.writeheader()
                    w.writerows(rows)
            os.replace(tmp, path)
        elif os.path.exists(path):
            os.remove(path)
        self._tb = None
        if tensorboard_dir:
            try:
                from tensorboardX import SummaryWriter
            except ImportError as e:
                from mcplanner.errors import UserError

                raise UserError('--tensorboard needs the tensorboardX package: pip install tensorboardX') from e
            self._tb = SummaryWriter(tensorboard_dir)

    def log(self, step, metrics):
        row = {'step': int(step), **{k: float(v) for k, v in sorted(metrics.items())}}
        if self._fields is not None and not set(row) <= set(self._fields):
            self._extend_header(row)
        if self._fields is None:
            self._fields = list(row.keys())
            with open(self.path, 'w', newline='') as f:
                csv.DictWriter(f, fieldnames=self._fields).writeheader()
        with open(self.path, 'a', newline='') as f:
            csv.DictWriter(f, fieldnames=self._fields, extrasaction='ignore', restval='').writerow(row)
        if self._tb is not None:
            for k, v in row.items():
                if k != 'step':
                    self._tb.add_scalar(k, v, step)

    def _extend_header(self, row):
        """A column that appears later (a resumed run logging a new metric): rewrite the file with it, atomically."""
        rows = read_csv(self.path) if os.path.exists(self.path) else []
        self._fields = self._fields + [k for k in row if k not in self._fields]
        tmp = self.path + '.partial'
        with open(tmp, 'w', newline='') as f:
            w = csv.DictWriter(f, fieldnames=self._fields, restval='')
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.path)


class NullLogger:
    """What processes other than the main one log to: nothing (one process writes the run's files)."""

    def log(self, step, metrics):
        pass


def process_logger(path, resume_step=None, tensorboard_dir=None):
    """A MetricsLogger on the main process, a NullLogger on the others: with several hosts only process 0
    truncates, extends and appends the CSV."""
    if not sharding.is_main_process():
        return NullLogger()
    return MetricsLogger(path, resume_step, tensorboard_dir)


def read_csv(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f))
