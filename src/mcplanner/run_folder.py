"""The layout of a run folder (runs/DATASET/CONFIG-seedS/): every name that training, evaluation and planning
read or write there, in one place.

    checkpoints/         Orbax: GCTM params, EMA, optimizer, step, RNG (and the critic when trained alongside)
    critic/              Orbax: the critic's own training phase
    inverse/             Orbax: the inverse-dynamics model of a state-only baseline (its own phase)
    config.json          the resolved config the run trained with (its planner and routing plan with it)
    metrics.csv          training metrics; critic_metrics.csv, inverse_metrics.csv for the own phases
    train_clock.json     training minutes up to the latest checkpoint (a killed call's count too)
    train_summary_N.json one per finished training call
    routing/             the routing layer's files, drawn from the training data on first use
                         (planners/routing/run_files.py)
    eval/                the default output of `mcplanner eval` and `mcplanner run`
    main_job.json        `mcplanner run`'s minutes per stage and its success
"""

import os

CHECKPOINTS = 'checkpoints'
CRITIC = 'critic'
CONFIG = 'config.json'
METRICS = 'metrics.csv'
CRITIC_METRICS = 'critic_metrics.csv'
INVERSE = 'inverse'
INVERSE_METRICS = 'inverse_metrics.csv'
CLOCK = 'train_clock.json'
EVAL = 'eval'
MAIN_JOB = 'main_job.json'
ROUTING = 'routing'


def path(workdir, *names):
    return os.path.join(workdir, *names)


def has_checkpoints(workdir):
    folder = path(workdir, CHECKPOINTS)
    return os.path.isdir(folder) and bool(os.listdir(folder))
